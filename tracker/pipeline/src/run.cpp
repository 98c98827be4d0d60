#include "semsuper/pipeline/run.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <future>
#include <map>
#include <stdexcept>

#include "run_state.h"

namespace semsuper::pipeline {

double correspondence_share(const tracker::FrameResult& r, const tracker::TrackerParams& p) {
  // ICP sampled the model before this frame's fusion, strided to max_correspondences rows.
  const double before = static_cast<double>(r.surfels) + static_cast<double>(r.surfels_deleted) -
                        static_cast<double>(r.surfels_added);
  if (!(before > 0) || r.status == tracker::FrameStatus::initialised) return std::nan("");
  const double stride = std::max(1.0, std::ceil(before / p.solver.max_correspondences));
  return std::min(1.0, r.correspondences / std::ceil(before / stride));
}

Run::Run(engine::Context& context, const FrameSource& src, const tracker::TrackerParams& params,
         TrackingControl control)
    : src_(src),
      params_(params),
      control_(std::move(control)),
      tracker_(context, src.camera, src.classes, params),
      state_(std::make_unique<State>()) {
  auto& s = *state_;
  s.gt = src.ground_truth;
  s.user = src.points.has_value();
  s.followed = s.user ? &*src.points : s.gt ? &*s.gt : nullptr;
  if (s.followed) s.follower.emplace(*s.followed, s.user);
  if (control_.cycle && !s.user && src.count > 0) {
    if (s.gt && !src.synth_tracks)
      if (const auto q = io::first_visible(*s.gt); !q.empty()) {
        s.cycle_points = io::query_tracks(q, src.frame_id(0));
        s.cycle_from = "the ground truth's first visible positions";
      }
    if (!s.cycle_points) {
      const auto& c = src.camera;
      s.cycle_points = grid_points(c.width, c.height, control_.cycle_grid, src.frame_id(0));
      s.cycle_from =
          "a " + std::to_string(control_.cycle_grid) + "x" +
          std::to_string(s.cycle_points->point_count / std::max(1u, control_.cycle_grid)) +
          " grid at frame " + std::to_string(src.frame_id(0));
    }
    s.cycle_own.emplace(*s.cycle_points, true);
  }
  s.cycler = !control_.cycle ? nullptr
             : s.user        ? &*s.follower
             : s.cycle_own   ? &*s.cycle_own
                             : nullptr;
  s.cycle_tracks = s.user ? &*src.points : s.cycle_points ? &*s.cycle_points : nullptr;
  s.run.frames_total = src.count;
}

Run::~Run() = default;

const TrackFollower* Run::follower() const {
  return state_->follower ? &*state_->follower : nullptr;
}
std::size_t Run::frames_done() const {
  return state_->run.frame_ids.size();
}
std::size_t Run::progress_total(std::size_t count) const {
  return state_->cycler && count > 0 ? 2 * count - 1 : count;
}

// One frame through the tracker. `forward`: the first pass (control.before_track runs; the
// backward pass of --cycle excludes by the segmentation and mask alone, the tool filter having
// seen every frame once).
tracker::FrameResult Run::track_one(const io::Frame& f, bool forward) {
  Exclusion ex;
  if (forward && control_.tool) {  // the tool first: its silhouette may be the tissue's mask
    control_.tool->frame(f);
    if (params_.exclude_tool)
      tool::exclude_tool(*control_.tool, f, control_.tool_mask, ex.pixels, ex.classes);
  }
  if (forward && control_.before_track) control_.before_track(f, ex);
  if (!state_->told_no_segmentation && f.labels.empty() && f.probabilities.empty() &&
      params_.semantic.any()) {
    // Said once: a semantic method without semantics runs as its non-semantic twin.
    std::fprintf(stderr,
                 "semsuper: no segmentation: the frames have no semantics/ and no "
                 "--segmentation-model was given, so the semantic terms are off (the method "
                 "runs as SuPer + flow) and tool pixels are tissue unless kinematics/ give the "
                 "tool's silhouette; supply semantics/<frame>.png|.npy or a network trained by "
                 "`semsuper segment train` (docs/segmentation.md)\n");
    state_->told_no_segmentation = true;
  }
  return tracker_.track(view_of(f), ex);
}

void Run::skip(const std::string& reason, bool quiet) {
  auto& run = state_->run;
  const std::size_t i = run.frame_ids.size();
  const std::int64_t id = src_.frame_id ? src_.frame_id(i) : -1;
  // One unreadable frame must not cost a long recording: report it and go on (or stop).
  run.frames.emplace_back();
  run.frame_ids.push_back(id);
  run.unreadable.push_back(reason);
  if (!quiet)
    std::fprintf(stderr, "semsuper: frame %lld unreadable, skipped: %s\n",
                 static_cast<long long>(id), reason.c_str());
}

// One frame: track it, bind and predict the points followed, fill the frame's report.
const FrameHookData& Run::step(const io::Frame& f) {
  auto& s = *state_;
  auto& run = s.run;
  const std::size_t i = run.frame_ids.size();
  const std::int64_t id = src_.frame_id ? src_.frame_id(i) : f.id;
  const tracker::Tracker& tr = tracker_.tracker();
  if (s.gt && src_.synth_tracks) {  // synthetic ground truth arrives with its frame
    const auto& t = (*src_.synth_tracks)[i];
    for (std::size_t p = 0; p < s.gt->point_count; ++p) s.gt->at(i, p) = t[p];
  }
  run.frames.push_back(track_one(f, true));
  for (const auto& [stage, ms] : f.stage_ms) run.frames.back().wall_ms[stage] = ms;
  run.frame_ids.push_back(id);
  run.unreadable.emplace_back();

  try {
    const BindFrame bf = tracker_.bind_frame();
    if (s.follower) s.follower->update(tr, *s.followed, id, s.user ? &bf : nullptr);
    if (s.cycle_own) s.cycle_own->update(tr, *s.cycle_points, id, &bf);
  } catch (...) {  // a frame's predictions half written
    if (s.follower) s.follower->drop_partial_frame();
    if (s.cycle_own) s.cycle_own->drop_partial_frame();
    throw;
  }
  if (s.user && s.follower->unbound().size() > s.told_unbound) {
    // The user's points that did not bind, said once, as they fail: ids by reason.
    std::map<std::string, std::string> by_reason;
    for (std::size_t k = s.told_unbound; k < s.follower->unbound().size(); ++k) {
      const auto& u = s.follower->unbound()[k];
      auto& ids = by_reason[u.reason];
      ids += (ids.empty() ? "" : ", ") + std::to_string(u.point);
    }
    std::string line;
    for (const auto& [reason, ids] : by_reason)
      line += (line.empty() ? "" : "; ") + ids + " (" + reason + ")";
    std::fprintf(stderr, "semsuper: points not bound at frame %lld, not followed: %s\n",
                 static_cast<long long>(id), line.c_str());
  }
  if (s.follower) s.told_unbound = s.follower->unbound().size();

  FrameHookData& h = s.report;
  h = FrameHookData{};
  h.index = i;
  h.id = id;
  h.frame = &f;
  h.tracker = &tr;
  h.result = &run.frames.back();
  const io::Tracks* pred = s.follower ? &s.follower->predicted() : nullptr;
  if (pred && !pred->frame_ids.empty() && pred->frame_ids.back() == h.id) {
    const std::size_t row = pred->frame_ids.size() - 1;
    if (s.user) {  // no truth: the predictions alone
      for (std::size_t p = 0; p < pred->point_count; ++p) h.predicted.push_back(pred->at(row, p));
    } else {
      const auto gf = static_cast<std::size_t>(s.gt->frame_index(h.id));
      for (std::size_t p = 0; p < s.gt->point_count; ++p) {
        h.truth.push_back(s.gt->at(gf, p));
        h.predicted.push_back(pred->at(row, p));
      }
    }
  }
  return h;
}

TrackingRun Run::finish(RunEnd end, const std::string& reason,
                        const std::function<void(std::size_t, std::size_t)>& progress) {
  auto& s = *state_;
  TrackingRun run = std::move(s.run);
  s.run = TrackingRun{};
  run.end = end;
  run.end_reason = reason;
  if (!src_.load) run.frames_total = run.frame_ids.size();  // frames as they came (live)
  const tracker::Tracker& tr = tracker_.tracker();
  const bool user = s.user;
  const auto& gt = s.gt;
  run.params_used = tr.params();
  run.warnings = tracker_.warnings();
  try {
    run.final_surfels = tr.snapshot();
  } catch (const std::exception&) {
    if (run.end != RunEnd::failed) throw;  // after a failure the model may be gone with it
  }
  if (user) {
    run.predicted = s.follower->predicted();
    run.user_points = true;
    run.unbound = s.follower->unbound();
    // Points whose query frame was never tracked (unreadable, or the run stopped before it).
    for (const auto& q : io::first_visible(*src_.points)) {
      const auto p = static_cast<std::size_t>(src_.points->point_index(q.point));
      const bool failed = std::any_of(run.unbound.begin(), run.unbound.end(),
                                      [&](const UnboundPoint& u) { return u.index == p; });
      if (run.predicted->bound_surfel[p] < 0 && !failed)
        run.unbound.push_back({p, q.point, *q.frame, q.x, q.y,
                               "its frame " + std::to_string(*q.frame) +
                                   " was not tracked (unreadable, or the run stopped before it)"});
    }
  }
  if (s.cycler) cycle(run, progress);
  const auto& follower = s.follower;
  if (gt && !user) {
    const io::Tracks& pred = follower->predicted();
    const io::Tracks& still = follower->no_motion();
    run.error = reprojection_error(*gt, pred);
    run.no_motion_error = reprojection_error(*gt, still);
    const auto near = near_boundary_points(*gt, kNearBoundaryPx);
    if (!near.empty()) {
      run.near_boundary_error = reprojection_error(*gt, pred, &near);
      run.near_boundary_no_motion_error = reprojection_error(*gt, still, &near);
    }
    std::vector<std::size_t> counts;
    const auto t = per_frame_reprojection_error(*gt, pred, &counts);
    const auto n = per_frame_reprojection_error(*gt, still);
    for (std::size_t f = 0; f < t.size(); ++f)
      if (counts[f]) run.per_frame_error.push_back({gt->frame_ids[f], t[f], n[f], counts[f]});
    run.accuracy = eval::track_accuracy(*gt, pred);
    run.predicted = pred;
    run.no_motion = still;
  }
  std::map<std::string, std::vector<double>> wall, gpu, kernel;
  std::vector<double> total, host, device, dispatches, surfels;
  for (std::size_t i = 0; i < run.frames.size(); ++i) {
    // Initialising frames are not tracking frames; unreadable ones were not timed.
    if (!run.unreadable[i].empty() || run.frames[i].status == tracker::FrameStatus::initialised)
      continue;
    const auto& f = run.frames[i];
    for (const auto& [k, v] : f.wall_ms) wall[k].push_back(v);
    for (const auto& [k, v] : f.kernel_gpu_ms) kernel[k].push_back(v);
    double gpu_sum = 0;
    for (const auto& [k, v] : f.gpu_ms) {
      gpu[k].push_back(v);
      gpu_sum += v;
    }
    total.push_back(f.wall_ms.at("total"));
    device.push_back(gpu_sum);
    // The device is idle while the host works (every submission is waited for), so the frame's
    // wall time less its timestamps is the host's share: what a faster GPU would not shorten.
    host.push_back(f.wall_ms.at("total") - gpu_sum);
    dispatches.push_back(f.dispatches);
    surfels.push_back(static_cast<double>(f.surfels));
  }
  for (auto& [k, v] : wall) run.median_wall_ms[k] = median(v);
  for (auto& [k, v] : gpu) run.median_gpu_ms[k] = median(v);
  for (auto& [k, v] : kernel) run.median_kernel_ms[k] = median(v);
  // No tracked frame has no time per frame (NaN, written as null), not 0 ms.
  run.median_frame_ms = total.empty() ? std::nan("") : median(total);
  run.median_host_ms = host.empty() ? std::nan("") : median(host);
  run.median_device_ms = device.empty() ? std::nan("") : median(device);
  run.median_dispatches = dispatches.empty() ? std::nan("") : median(dispatches);
  run.median_surfels = surfels.empty() ? std::nan("") : median(surfels);
  return run;
}

TrackingRun run_tracking(engine::Context& context, const FrameSource& src,
                         const tracker::TrackerParams& params,
                         const std::function<void(std::size_t, std::size_t)>& progress,
                         const FrameHook& hook, const TrackingControl& control) {
  Run r(context, src, params, control);
  const std::size_t total = r.progress_total(src.count);
  // A frame read, or why it could not be.
  struct Loaded {
    std::optional<io::Frame> frame;
    std::string error;
  };
  const auto load = [&src](std::size_t i) {
    Loaded l;
    try {
      l.frame = src.load(i);
    } catch (const std::exception& e) {
      l.error = e.what();
    }
    return l;
  };
  // With prefetch, frame i + 1 is read while frame i is tracked: one read at a time, in order,
  // so a source's loads see what they saw before (a synthetic scene renders frame by frame).
  const bool prefetch = control.prefetch.value_or(context.info().type != "cpu");
  std::future<Loaded> next;
  if (prefetch && src.count > 0) next = std::async(std::launch::async, load, 0);
  const auto end = [&](RunEnd how, const std::string& reason) {
    if (next.valid()) next.wait();  // the frame read ahead is not needed; nothing reads beside
    return r.finish(how, reason);
  };
  for (std::size_t i = 0; i < src.count; ++i) {
    Loaded l = next.valid() ? next.get() : load(i);
    if (prefetch && i + 1 < src.count) next = std::async(std::launch::async, load, i + 1);
    if (!l.frame) {
      r.skip(l.error, control.strict);  // strict: the caller's error line says it
      if (control.strict) return end(RunEnd::partial, l.error);
    } else {
      try {
        const auto& report = r.step(*l.frame);
        if (hook) hook(report);
      } catch (const std::exception& e) {  // the frames done are kept, the run ends
        return end(RunEnd::failed, e.what());
      }
    }
    if (progress) progress(i + 1, total);
    if (control.stop && control.stop()) return end(RunEnd::interrupted, {});
  }
  return r.finish(RunEnd::complete, {}, progress);
}

const char* run_end_name(RunEnd end) {
  switch (end) {
    case RunEnd::complete:
      return "complete";
    case RunEnd::partial:
      return "partial";
    case RunEnd::interrupted:
      return "interrupted";
    case RunEnd::failed:
      return "failed";
  }
  return "?";
}

void throw_if_failed(const TrackingRun& run) {
  if (run.end != RunEnd::complete)
    throw std::runtime_error(std::string("tracking ") + run_end_name(run.end) + ": " +
                             run.end_reason);
}

std::string frame_status(const tracker::FrameResult& f) {
  if (f.status == tracker::FrameStatus::initialised && f.surfels == 0) return "empty_model";
  return tracker::status_name(f.status);
}

std::string frame_status(const TrackingRun& run, std::size_t i) {
  if (!run.unreadable[i].empty()) return "unreadable";
  return frame_status(run.frames[i]);
}

bool tracked_anything(const TrackingRun& run) {
  for (std::size_t i = 0; i < run.frames.size(); ++i)
    if (frame_status(run, i) == "tracked") return true;
  return run.frames_total == 1 && run.frames.size() == 1 && frame_status(run, 0) == "initialised";
}

}  // namespace semsuper::pipeline
