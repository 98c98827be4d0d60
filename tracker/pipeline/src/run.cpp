#include "semsuper/pipeline/run.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <stdexcept>

#include "semsuper/pipeline/convert.h"

namespace semsuper::pipeline {

namespace {
double median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v.size() % 2 ? v[v.size() / 2] : 0.5 * (v[v.size() / 2 - 1] + v[v.size() / 2]);
}
}  // namespace

double correspondence_share(const tracker::FrameResult& r, const tracker::TrackerParams& p) {
  // ICP sampled the model before this frame's fusion, strided to max_correspondences rows.
  const double before = static_cast<double>(r.surfels) + static_cast<double>(r.surfels_deleted) -
                        static_cast<double>(r.surfels_added);
  if (!(before > 0) || r.status == tracker::FrameStatus::initialised) return std::nan("");
  const double stride = std::max(1.0, std::ceil(before / p.solver.max_correspondences));
  return std::min(1.0, r.correspondences / std::ceil(before / stride));
}

FrameView view_of(const io::Frame& f) {
  return {f.depth_m, f.rgb.pixels, f.labels, f.probabilities, f.mask, f.class_count};
}

FrameTracker::FrameTracker(engine::Context& context, const io::CameraInfo& camera,
                           const io::ClassTable& classes, const tracker::TrackerParams& params)
    : camera_(camera),
      table_classes_(static_cast<std::uint32_t>(classes.size())),
      tracker_(std::make_unique<tracker::Tracker>(context, intrinsics_of(camera), params)),
      given_(params) {
  tracker_->exclude_classes(tool_classes(classes));
}

void FrameTracker::warn(const std::string& line) {
  std::fprintf(stderr, "semsuper: warning: %s\n", line.c_str());
  warnings_.push_back(line);
}

// Depth in millimetres read as metres (a 10 cm scene at "100 m") tracks without complaint: the
// automatic scene scale takes it for a scene 1000 times larger. Checked on the first frame with
// depth against the range as given (scaled when scene_scale is set).
void FrameTracker::check_depth(const tracker::TrackerParams& given) {
  std::vector<float> valid;
  valid.reserve(depth_.size() / 4 + 1);
  for (std::size_t i = 0; i < depth_.size(); i += 4)
    if (std::isfinite(depth_[i]) && depth_[i] > 0) valid.push_back(depth_[i]);
  if (valid.empty()) return;
  depth_checked_ = true;
  std::nth_element(valid.begin(), valid.begin() + static_cast<std::ptrdiff_t>(valid.size() / 2),
                   valid.end());
  const double median = valid[valid.size() / 2];
  const double s = given.scene_scale > 0 ? given.scene_scale : 1.0;
  const double lo = given.min_depth_m * s, hi = given.max_depth_m * s;
  char line[400];
  if (median > 10 * hi)
    std::snprintf(line, sizeof line,
                  "the depth's median is %.4g m, over 10x max_depth_m (%.3g m): depth in "
                  "millimetres read as metres? (depth PNGs are millimetres, EXR and .npy metres; "
                  "camera.json's depth_scale_m scales them)",
                  median, hi);
  else if (median < lo / 10)
    std::snprintf(line, sizeof line,
                  "the depth's median is %.4g m, under a tenth of min_depth_m (%.3g m): depth in "
                  "another unit than metres? (camera.json's depth_scale_m scales it)",
                  median, lo);
  else
    return;
  warn(line);
}

// A parameter far out of scale (solver.icp_weight=1e30) makes steps that throw the model across
// the image, and every frame still says tracked: the mean motion of the graph nodes' projections
// over a frame beyond the image's diagonal is not tissue motion.
void FrameTracker::check_motion(const std::vector<glm::vec3>& before) {
  const auto& after = tracker_->graph().positions;
  const std::size_t n = std::min(before.size(), after.size());
  double sum = 0;
  std::size_t count = 0;
  const auto project = [&](const glm::vec3& p) {
    return glm::dvec2(camera_.fx * p.x / p.z + camera_.cx, camera_.fy * p.y / p.z + camera_.cy);
  };
  for (std::size_t j = 0; j < n; ++j) {
    if (!(before[j].z > 0) || !(after[j].z > 0)) continue;  // behind the camera, or NaN
    const double d = glm::length(project(after[j]) - project(before[j]));
    if (!std::isfinite(d)) continue;
    sum += d;
    ++count;
  }
  if (count == 0) return;
  const double mean = sum / static_cast<double>(count);
  const double diagonal =
      std::hypot(static_cast<double>(camera_.width), static_cast<double>(camera_.height));
  if (!(mean > diagonal)) return;
  motion_warned_ = true;
  char line[400];
  std::snprintf(line, sizeof line,
                "frame %zu of the tracker moved the model's projection by %.4g px on average, "
                "more than the image's diagonal (%.0f px): no tissue moves so far in one frame, "
                "so a parameter is far out of scale (the solver's weights, e.g. "
                "solver.icp_weight?); the frames' statuses cannot be trusted",
                tracker_->frame_count() - 1, mean, diagonal);
  warn(line);
}

tracker::FrameResult FrameTracker::track(const FrameView& f, const Exclusion& extra) {
  const std::size_t pixels = std::size_t{camera_.width} * camera_.height;
  if (f.depth_m.empty())
    depth_.assign(pixels, 0.0f);
  else
    depth_.assign(f.depth_m.begin(), f.depth_m.end());
  // The frame's mask goes with the tool (exclude_tool); the silhouette and the like always.
  std::vector<std::uint8_t> excluded = extra.pixels;
  if (tracker_->params().exclude_tool && !f.mask.empty()) {
    if (excluded.empty()) excluded.assign(f.mask.size(), 0);
    for (std::size_t i = 0; i < excluded.size() && i < f.mask.size(); ++i)
      excluded[i] = excluded[i] || f.mask[i];
  }
  const auto classes = static_cast<std::uint32_t>(
      !f.probabilities.empty() ? f.probabilities.size() / pixels : table_classes_);
  tracker::FrameInput in{depth_, f.rgb, excluded, f.labels, f.probabilities, classes};
  in.class_exclusion = extra.classes;
  if (!depth_checked_) check_depth(given_);
  std::vector<glm::vec3> before;
  if (!motion_warned_) before = tracker_->graph().positions;
  auto result = tracker_->track(in);
  if (!motion_warned_ && !before.empty()) check_motion(before);
  return result;
}

BindFrame FrameTracker::bind_frame() const {
  const auto& p = tracker_->params();
  return BindFrame{camera_.width, camera_.height, depth_, tracker_->excluded(), p.min_depth_m,
                   p.max_depth_m};
}

TrackingRun run_tracking(engine::Context& context, const FrameSource& src,
                         const tracker::TrackerParams& params,
                         const std::function<void(std::size_t, std::size_t)>& progress,
                         const FrameHook& hook, const TrackingControl& control) {
  const auto& c = src.camera;
  FrameTracker ft(context, c, src.classes, params);
  tracker::Tracker& tr = ft.tracker();
  TrackingRun run;
  std::optional<io::Tracks> gt = src.ground_truth;
  // The points followed: the user's (on every frame, FrameSource::points), else the ground
  // truth's (on its labelled frames).
  const bool user = src.points.has_value();
  const io::Tracks* followed = user ? &*src.points : gt ? &*gt : nullptr;
  std::optional<TrackFollower> follower;
  if (followed) follower.emplace(*followed, user);
  // --cycle follows the user's points, or its own: the ground truth's first visible positions,
  // else a grid at the first frame.
  std::optional<io::Tracks> cycle_points;
  std::optional<TrackFollower> cycle_own;
  std::string cycle_from = "--points";
  if (control.cycle && !user && src.count > 0) {
    if (gt && !src.synth_tracks)
      if (const auto q = io::first_visible(*gt); !q.empty()) {
        cycle_points = io::query_tracks(q, src.frame_id(0));
        cycle_from = "the ground truth's first visible positions";
      }
    if (!cycle_points) {
      cycle_points = grid_points(c.width, c.height, control.cycle_grid, src.frame_id(0));
      cycle_from = "a " + std::to_string(control.cycle_grid) + "x" +
                   std::to_string(cycle_points->point_count / std::max(1u, control.cycle_grid)) +
                   " grid at frame " + std::to_string(src.frame_id(0));
    }
    cycle_own.emplace(*cycle_points, true);
  }
  TrackFollower* cycler = !control.cycle ? nullptr
                          : user         ? &*follower
                          : cycle_own    ? &*cycle_own
                                         : nullptr;
  const io::Tracks* cycle_tracks = user ? &*src.points : cycle_points ? &*cycle_points : nullptr;
  bool told_no_segmentation = false;
  std::size_t told_unbound = 0;

  // One frame through the tracker. `forward`: the first pass (control.before_track runs; the
  // backward pass of --cycle excludes by the segmentation and mask alone, the tool filter having
  // seen every frame once).
  const auto track_one = [&](const io::Frame& f, bool forward) {
    Exclusion ex;
    if (forward && control.tool) {  // the tool first: its silhouette may be the tissue's mask
      control.tool->frame(f);
      if (params.exclude_tool)
        tool::exclude_tool(*control.tool, f, control.tool_mask, ex.pixels, ex.classes);
    }
    if (forward && control.before_track) control.before_track(f, ex);
    if (!told_no_segmentation && f.labels.empty() && f.probabilities.empty() &&
        params.semantic.any()) {
      // Said once: a semantic method without semantics runs as its non-semantic twin.
      std::fprintf(stderr,
                   "semsuper: no segmentation: the frames have no semantics/ and no "
                   "--segmentation-model was given, so the semantic terms are off (the method "
                   "runs as SuPer + flow) and tool pixels are tissue unless kinematics/ give the "
                   "tool's silhouette; supply semantics/<frame>.png|.npy or a network trained by "
                   "`semsuper segment train` (docs/segmentation.md)\n");
      told_no_segmentation = true;
    }
    return ft.track(view_of(f), ex);
  };

  // One frame: track it, bind and predict the points followed, call the hook.
  const auto track_frame = [&](const io::Frame& f, std::size_t i) {
    if (gt && src.synth_tracks) {  // synthetic ground truth arrives with its frame
      const auto& t = (*src.synth_tracks)[i];
      for (std::size_t p = 0; p < gt->point_count; ++p) gt->at(i, p) = t[p];
    }
    run.frames.push_back(track_one(f, true));
    for (const auto& [stage, ms] : f.stage_ms) run.frames.back().wall_ms[stage] = ms;
    run.frame_ids.push_back(src.frame_id(i));
    run.unreadable.emplace_back();

    const BindFrame bf = ft.bind_frame();
    if (follower) follower->update(tr, *followed, src.frame_id(i), user ? &bf : nullptr);
    if (cycle_own) cycle_own->update(tr, *cycle_points, src.frame_id(i), &bf);
    if (user && follower->unbound().size() > told_unbound) {
      // The user's points that did not bind, said once, as they fail: ids by reason.
      std::map<std::string, std::string> by_reason;
      for (std::size_t k = told_unbound; k < follower->unbound().size(); ++k) {
        const auto& u = follower->unbound()[k];
        auto& ids = by_reason[u.reason];
        ids += (ids.empty() ? "" : ", ") + std::to_string(u.point);
      }
      std::string line;
      for (const auto& [reason, ids] : by_reason)
        line += (line.empty() ? "" : "; ") + ids + " (" + reason + ")";
      std::fprintf(stderr, "semsuper: points not bound at frame %lld, not followed: %s\n",
                   static_cast<long long>(src.frame_id(i)), line.c_str());
    }
    if (follower) told_unbound = follower->unbound().size();
    if (hook) {
      FrameHookData h;
      h.index = i;
      h.id = src.frame_id(i);
      h.frame = &f;
      h.tracker = &tr;
      h.result = &run.frames.back();
      const io::Tracks* pred = follower ? &follower->predicted() : nullptr;
      if (pred && !pred->frame_ids.empty() && pred->frame_ids.back() == h.id) {
        if (user) {  // no truth: the predictions alone
          for (std::size_t p = 0; p < pred->point_count; ++p)
            h.predicted.push_back(pred->at(pred->frame_ids.size() - 1, p));
        } else {
          const auto gf = static_cast<std::size_t>(gt->frame_index(h.id));
          for (std::size_t p = 0; p < gt->point_count; ++p) {
            h.truth.push_back(gt->at(gf, p));
            h.predicted.push_back(pred->at(pred->frame_ids.size() - 1, p));
          }
        }
      }
      hook(h);
    }
  };

  run.frames_total = src.count;
  for (std::size_t i = 0; i < src.count; ++i) {
    std::optional<io::Frame> f;
    try {
      f = src.load(i);
    } catch (const std::exception& e) {
      // One unreadable frame must not cost a long recording: report it and go on (or stop).
      run.frames.emplace_back();
      run.frame_ids.push_back(src.frame_id(i));
      run.unreadable.emplace_back(e.what());
      if (control.strict) {  // the caller's error line says it
        run.end = RunEnd::partial;
        run.end_reason = e.what();
        break;
      }
      std::fprintf(stderr, "semsuper: frame %lld unreadable, skipped: %s\n",
                   static_cast<long long>(src.frame_id(i)), e.what());
    }
    if (f) {
      try {
        track_frame(*f, i);
      } catch (const std::exception& e) {  // the frames done are kept, the run ends
        run.end = RunEnd::failed;
        run.end_reason = e.what();
        run.frames.resize(run.frame_ids.size());
        if (follower) follower->drop_partial_frame();  // a frame's predictions half written
        if (cycle_own) cycle_own->drop_partial_frame();
        break;
      }
    }
    if (progress) progress(i + 1, cycler ? 2 * src.count - 1 : src.count);
    if (control.stop && control.stop()) {
      run.end = RunEnd::interrupted;
      break;
    }
  }
  run.params_used = tr.params();
  run.warnings = ft.warnings();
  try {
    run.final_surfels = tr.snapshot();
  } catch (const std::exception&) {
    if (run.end != RunEnd::failed) throw;  // after a failure the model may be gone with it
  }
  if (user) {
    run.predicted = follower->predicted();
    run.user_points = true;
    run.unbound = follower->unbound();
    // Points whose query frame was never tracked (unreadable, or the run stopped before it).
    for (const auto& q : io::first_visible(*src.points)) {
      const auto p = static_cast<std::size_t>(src.points->point_index(q.point));
      const bool failed = std::any_of(run.unbound.begin(), run.unbound.end(),
                                      [&](const UnboundPoint& u) { return u.index == p; });
      if (run.predicted->bound_surfel[p] < 0 && !failed)
        run.unbound.push_back({p, q.point, *q.frame, q.x, q.y,
                               "its frame " + std::to_string(*q.frame) +
                                   " was not tracked (unreadable, or the run stopped before it)"});
    }
  }
  if (cycler) {
    // After the forward pass's model was kept (surfels.ply): the frames backward to the first.
    CycleReport cy;
    cy.points_from = cycle_from;
    std::map<std::int64_t, std::vector<io::TrackPoint>> back;  // per frame id
    const io::Tracks& fwd = cycler->predicted();
    for (std::size_t i = 0; i < run.frames.size(); ++i)
      if (run.unreadable[i].empty())
        cy.frames.push_back({run.frame_ids[i], false, frame_status(run, i),
                             correspondence_share(run.frames[i], tr.params()), std::nan(""), 0});
    if (run.end != RunEnd::complete) {
      cy.end = run.end;
      cy.end_reason = "the forward pass did not complete";
    }
    for (std::size_t k = 0; cy.end == RunEnd::complete && k + 1 < src.count; ++k) {
      const std::size_t i = src.count - 2 - k;
      const std::int64_t id = src.frame_id(i);
      std::optional<io::Frame> f;
      try {
        f = src.load(i);
      } catch (const std::exception&) {  // reported on the way forward; skipped again
      }
      if (f) {
        try {
          const tracker::FrameResult back_result = track_one(*f, false);
          auto now = cycler->follow(tr);
          CycleReport::Frame row{id,
                                 true,
                                 frame_status(back_result),
                                 correspondence_share(back_result, tr.params()),
                                 std::nan(""),
                                 0};
          // How far the two passes' predictions of this frame lie apart.
          if (const auto ff = fwd.frame_index(id); ff >= 0) {
            double sum = 0;
            for (std::size_t p = 0; p < now.size(); ++p) {
              const auto& a = fwd.at(static_cast<std::size_t>(ff), p);
              if (!a.visible || !now[p].visible) continue;
              sum += std::hypot(double{a.x} - now[p].x, double{a.y} - now[p].y);
              ++row.points;
            }
            if (row.points) row.forward_backward_px = sum / static_cast<double>(row.points);
          }
          cy.frames.push_back(row);
          back[id] = std::move(now);
        } catch (const std::exception& e) {
          cy.end = RunEnd::failed;
          cy.end_reason = e.what();
        }
      }
      if (progress) progress(src.count + k + 1, 2 * src.count - 1);
      if (control.stop && control.stop()) cy.end = RunEnd::interrupted;
    }
    // Each point's return: the backward prediction at its query frame against where it was given.
    std::vector<double> errors;
    const std::int64_t last_id = src.count ? src.frame_id(src.count - 1) : 0;
    for (const auto& q : io::first_visible(*cycle_tracks)) {
      const auto p = static_cast<std::size_t>(cycle_tracks->point_index(q.point));
      CycleReport::Point pt{q.point, *q.frame, q.x, q.y, "returned", 0, 0, std::nan("")};
      const auto it = back.find(*q.frame);
      if (p >= fwd.bound_surfel.size() || fwd.bound_surfel[p] < 0) {
        pt.status = "not bound";
      } else if (*q.frame == last_id) {
        pt.status = "no cycle";
      } else if (it == back.end()) {
        pt.status = "not reached";
      } else {
        const auto& e = it->second[p];
        if (!e.visible) pt.status = "invisible";  // lost or out of view: its position is scored
        pt.return_x = e.x;
        pt.return_y = e.y;
        pt.error_px = std::hypot(double{e.x} - q.x, double{e.y} - q.y);
        errors.push_back(pt.error_px);
        if (cy.worst_point < 0 || pt.error_px > cy.worst_px) {
          cy.worst_px = pt.error_px;
          cy.worst_point = q.point;
        }
      }
      cy.points.push_back(pt);
    }
    cy.error.count = errors.size();
    if (!errors.empty()) {
      cy.error.mean = cy.error.stddev = 0;
      for (double e : errors) cy.error.mean += e / static_cast<double>(errors.size());
      for (double e : errors)
        cy.error.stddev +=
            (e - cy.error.mean) * (e - cy.error.mean) / static_cast<double>(errors.size());
      cy.error.stddev = std::sqrt(cy.error.stddev);
      cy.median_px = median(errors);
    }
    run.cycle = std::move(cy);
  }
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
    const auto s = per_frame_reprojection_error(*gt, still);
    for (std::size_t f = 0; f < t.size(); ++f)
      if (counts[f]) run.per_frame_error.push_back({gt->frame_ids[f], t[f], s[f], counts[f]});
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
