#include "tracking.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <numeric>
#include <sstream>

#include "cli.h"
#include "config.h"
#include "semsuper/io/error.h"
#include "semsuper/io/json_writer.h"
#include "semsuper/synth/synth.h"

namespace semsuper::tools {

namespace {
double median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v.size() % 2 ? v[v.size() / 2] : 0.5 * (v[v.size() / 2 - 1] + v[v.size() / 2]);
}
}  // namespace

FrameSource dataset_source(const io::Dataset& d) {
  FrameSource s;
  s.camera = d.camera();
  s.classes = d.classes();
  s.count = d.frame_count();
  s.load = [&d](std::size_t i) { return d.load(i); };
  s.frame_id = [&d](std::size_t i) { return d.frame_id(i); };
  if (d.tracks_file()) s.ground_truth = d.read_ground_truth();
  return s;
}

FrameSource synth_source(const std::string& preset, bool noisy, std::uint32_t frames,
                         std::uint32_t width, std::uint32_t height, std::uint32_t seed) {
  auto p = synth::preset(preset, noisy);
  if (seed) p.seed = seed;
  if (frames) p.frames = frames;
  if (width) p.width = width;
  if (height) p.height = height;
  const auto gen = std::make_shared<synth::SceneGenerator>(p);
  FrameSource s;
  s.camera = gen->camera();
  s.classes = synth::scene_classes();
  s.count = p.frames;
  s.frame_id = [](std::size_t i) { return static_cast<std::int64_t>(i); };
  // The ground truth of a frame arrives with its rendering: run_tracking copies it in.
  s.synth_tracks = std::make_shared<std::vector<std::vector<io::TrackPoint>>>(p.frames);
  s.load = [gen, tracks = s.synth_tracks](std::size_t i) {
    const auto f = gen->render(static_cast<std::uint32_t>(i));
    (*tracks)[i] = f.track_points;
    io::Frame out;
    out.id = static_cast<std::int64_t>(i);
    out.index = i;
    out.rgb = f.rgb;
    out.depth_m = f.depth_m;
    out.class_count = 4;
    out.probabilities = f.probabilities;
    out.labels = io::argmax_labels(f.probabilities, 4, f.labels.size());
    return out;
  };
  io::Tracks gt;
  gt.point_count = gen->boundary_distances_px().size();
  gt.boundary_distance_px = gen->boundary_distances_px();
  for (std::uint32_t k = 0; k < p.frames; ++k) gt.frame_ids.push_back(k);
  gt.entries.assign(gt.frame_ids.size() * gt.point_count, io::TrackPoint{});
  s.ground_truth = gt;
  return s;
}

io::PointCloud to_cloud(const tracker::SurfelArrays& s, std::uint32_t class_count) {
  io::PointCloud c;
  const std::uint32_t G = s.class_groups;
  class_count = std::min(class_count, 4 * G);
  c.score_count = class_count;
  for (std::size_t i = 0; i < s.size(); ++i) {
    c.positions.push_back({s.positions[i].x, s.positions[i].y, s.positions[i].z});
    c.normals.push_back({s.normals[i].x, s.normals[i].y, s.normals[i].z});
    auto u8 = [](float v) {
      return static_cast<std::uint8_t>(std::lround(std::clamp(v, 0.0f, 1.0f) * 255.0f));
    };
    c.colors.push_back({u8(s.colours[i].r), u8(s.colours[i].g), u8(s.colours[i].b)});
    c.radius.push_back(s.positions[i].w);
    c.confidence.push_back(s.normals[i].w);
    if (class_count > 0) {
      std::uint32_t best = 0;
      float best_score = -1.0f;
      for (std::uint32_t k = 0; k < class_count; ++k) {
        const float v = s.scores[i * G + k / 4][static_cast<int>(k % 4)];
        c.scores.push_back(v);
        if (v > best_score) {
          best_score = v;
          best = k;
        }
      }
      c.label.push_back(static_cast<std::uint8_t>(best));
    }
  }
  return c;
}

tracker::Palette palette_of(const io::ClassTable& classes) {
  std::vector<std::array<std::uint8_t, 3>> rgb;
  for (const auto& c : classes.classes) {
    // Black (a common background colour) would vanish on black: lift it to dark grey.
    auto col = c.color;
    if (col[0] + col[1] + col[2] < 60) col = {70, 70, 70};
    rgb.push_back(col);
  }
  return tracker::make_palette(rgb);
}

tracker::CameraIntrinsics intrinsics_of(const io::CameraInfo& c) {
  return {static_cast<float>(c.fx),
          static_cast<float>(c.fy),
          static_cast<float>(c.cx),
          static_cast<float>(c.cy),
          c.width,
          c.height};
}

tracker::SurfelArrays from_cloud(const io::PointCloud& c) {
  if (c.normals.size() != c.size() || c.radius.size() != c.size())
    throw std::runtime_error(
        "the point cloud needs normals and radii (nx ny nz radius) to be "
        "rendered as surfels");
  tracker::SurfelArrays s;
  const std::uint32_t classes =
      c.score_count > 0
          ? c.score_count
          : (c.label.empty() ? 0u : 1u + *std::max_element(c.label.begin(), c.label.end()));
  if (classes > tracker::kMaxClasses)
    throw std::runtime_error("the point cloud has more than " +
                             std::to_string(tracker::kMaxClasses) + " classes");
  s.class_groups = tracker::class_groups_for(classes);
  for (std::size_t i = 0; i < c.size(); ++i) {
    const auto& p = c.positions[i];
    const auto& n = c.normals[i];
    s.positions.emplace_back(p[0], p[1], p[2], c.radius[i]);
    s.normals.emplace_back(n[0], n[1], n[2], c.confidence.empty() ? 1.0f : c.confidence[i]);
    const auto rgb = c.colors.empty() ? std::array<std::uint8_t, 3>{180, 180, 180} : c.colors[i];
    s.colours.emplace_back(rgb[0] / 255.0f, rgb[1] / 255.0f, rgb[2] / 255.0f, 0.0f);
    s.node_ids.emplace_back(0u);
    s.weights.emplace_back(1, 0, 0, 0);
    for (std::uint32_t g = 0; g < s.class_groups; ++g) {
      glm::vec4 v(0.0f);
      for (std::uint32_t k = 0; k < 4 && 4 * g + k < classes; ++k)
        v[static_cast<int>(k)] = c.score_count > 0 ? c.scores[i * c.score_count + 4 * g + k]
                                                   : (c.label[i] == 4 * g + k ? 1.0f : 0.0f);
      s.scores.push_back(v);
    }
  }
  return s;
}

std::vector<bool> tool_classes(const io::ClassTable& classes) {
  std::vector<bool> tool(classes.size(), false);
  for (std::size_t k = 0; k < classes.size(); ++k)
    tool[k] = classes.classes[k].role == io::ClassRole::tool;
  return tool;
}

std::vector<std::uint8_t> excluded_pixels(std::span<const std::uint8_t> labels,
                                          std::span<const std::uint8_t> mask,
                                          const std::vector<bool>& tool) {
  std::vector<std::uint8_t> excluded;
  if (labels.empty() && mask.empty()) return excluded;
  excluded.assign(std::max(labels.size(), mask.size()), 0);
  for (std::size_t k = 0; k < excluded.size(); ++k)
    excluded[k] = (!mask.empty() && mask[k]) ||
                  (!labels.empty() && labels[k] < tool.size() && tool[labels[k]]);
  return excluded;
}

TrackFollower::TrackFollower(const io::Tracks& gt) {
  offset_.assign(gt.point_count, glm::vec2(0));
  pred_.point_count = still_.point_count = gt.point_count;
  pred_.point_ids = still_.point_ids = gt.point_ids;
  bound_.assign(gt.point_count, -1);
  first_seen_.assign(gt.point_count, glm::vec2(0));
  seen_.assign(gt.point_count, false);
  last_position_.assign(gt.point_count, std::nullopt);
}

void TrackFollower::update(const tracker::Tracker& tr, const io::Tracks& gt, std::int64_t id) {
  const auto gf = gt.frame_index(id);
  if (gf < 0) return;
  // Bind tracks first visible in this frame, then predict every bound one.
  std::vector<glm::vec2> px;
  std::vector<std::size_t> which;
  for (std::size_t p = 0; p < gt.point_count; ++p) {
    const auto& g = gt.at(static_cast<std::size_t>(gf), p);
    if (g.visible && !seen_[p]) {
      seen_[p] = true;
      first_seen_[p] = glm::vec2(g.x, g.y);
    }
    if (bound_[p] < 0 && g.visible) {
      px.emplace_back(g.x, g.y);
      which.push_back(p);
    }
  }
  if (!px.empty()) {
    const auto ids = tr.bind(px, 0.01f * tr.params().scene_scale);  // 1 cm at 5-20 cm
    // A track is the bound surfel's projection plus the sub-pixel offset it had when bound:
    // surfels sit on pixel centres, ground-truth points do not.
    const auto at_bind = tr.project(ids);
    for (std::size_t k = 0; k < ids.size(); ++k) {
      bound_[which[k]] = ids[k];
      if (at_bind[k]) offset_[which[k]] = px[k] - *at_bind[k];
    }
  }
  auto where = tr.positions(bound_);  // one download for the projections and last positions
  auto now = tr.project(where);
  // A point whose surfel was deleted (fusion drops unstable surfels unseen for a while, e.g. a
  // duplicate that lost its pixels to a neighbour) moves on with the surfel nearest where the
  // lost one last was, in 3-D, the prediction continuing from its last pixel.
  std::vector<glm::vec3> lost_at;
  std::vector<std::size_t> lost;
  for (std::size_t p = 0; p < gt.point_count; ++p)
    if (bound_[p] >= 0 && !now[p] && last_position_[p]) {
      lost_at.push_back(*last_position_[p]);
      lost.push_back(p);
    }
  if (!lost.empty()) {
    const auto ids = tr.nearest_surfels(lost_at, 0.003f * tr.params().scene_scale);
    const auto found = tr.positions(ids);
    const auto at = tr.project(found);
    for (std::size_t k = 0; k < lost.size(); ++k)
      if (at[k] && !pred_.frame_ids.empty()) {
        const auto& last = pred_.at(pred_.frame_ids.size() - 1, lost[k]);
        bound_[lost[k]] = ids[k];
        offset_[lost[k]] = glm::vec2(last.x, last.y) - *at[k];
        now[lost[k]] = at[k];
        where[lost[k]] = found[k];
      }
  }
  for (std::size_t p = 0; p < gt.point_count; ++p)
    if (where[p]) last_position_[p] = where[p];
  pred_.frame_ids.push_back(id);
  still_.frame_ids.push_back(id);
  for (std::size_t p = 0; p < gt.point_count; ++p) {
    io::TrackPoint e, s;
    if (now[p]) {
      e.x = now[p]->x + offset_[p].x;
      e.y = now[p]->y + offset_[p].y;
      e.visible = true;
    } else if (bound_[p] >= 0 && pred_.frame_ids.size() > 1) {  // lost, none near: keep the last
      e = pred_.at(pred_.frame_ids.size() - 2, p);
      e.visible = false;
    }  // never bound: missing (invisible at (0, 0)), no prediction to score
    s.x = first_seen_[p].x;
    s.y = first_seen_[p].y;
    s.visible = seen_[p];
    pred_.entries.push_back(e);
    still_.entries.push_back(s);
  }
}

void TrackFollower::drop_partial_frame() {
  for (auto* t : {&pred_, &still_}) {
    const std::size_t n = t->point_count ? t->entries.size() / t->point_count : 0;
    t->frame_ids.resize(std::min(t->frame_ids.size(), n));
    t->entries.resize(t->frame_ids.size() * t->point_count);
  }
}

TrackingRun run_tracking(engine::Context& context, const FrameSource& src,
                         const tracker::TrackerParams& params,
                         const std::function<void(std::size_t, std::size_t)>& progress,
                         const FrameHook& hook, const TrackingControl& control) {
  const auto& c = src.camera;
  tracker::Tracker tr(context, intrinsics_of(c), params);
  TrackingRun run;
  std::optional<io::Tracks> gt = src.ground_truth;
  std::optional<TrackFollower> follower;
  if (gt) follower.emplace(*gt);
  const std::vector<bool> tool = tool_classes(src.classes);

  // One frame: track it, bind and predict the ground truth, call the hook.
  const auto track_frame = [&](const io::Frame& f, std::size_t i) {
    if (gt && src.synth_tracks) {  // synthetic ground truth arrives with its frame
      const auto& t = (*src.synth_tracks)[i];
      for (std::size_t p = 0; p < gt->point_count; ++p) gt->at(i, p) = t[p];
    }
    std::vector<std::uint8_t> excluded;
    if (params.exclude_tool) excluded = excluded_pixels(f.labels, f.mask, tool);
    if (control.before_track) control.before_track(f, excluded);
    std::vector<float> depth = f.depth_m;
    if (depth.empty()) depth.assign(std::size_t{c.width} * c.height, 0.0f);
    const std::size_t pixels = std::size_t{c.width} * c.height;
    const auto classes = static_cast<std::uint32_t>(
        !f.probabilities.empty() ? f.probabilities.size() / pixels : src.classes.size());
    run.frames.push_back(
        tr.track({depth, f.rgb.pixels, excluded, f.labels, f.probabilities, classes}));
    run.frame_ids.push_back(src.frame_id(i));
    run.unreadable.emplace_back();

    if (gt) follower->update(tr, *gt, src.frame_id(i));
    if (hook) {
      FrameHookData h;
      h.index = i;
      h.id = src.frame_id(i);
      h.frame = &f;
      h.tracker = &tr;
      h.result = &run.frames.back();
      const io::Tracks* pred = follower ? &follower->predicted() : nullptr;
      if (pred && !pred->frame_ids.empty() && pred->frame_ids.back() == h.id) {
        const auto gf = static_cast<std::size_t>(gt->frame_index(h.id));
        for (std::size_t p = 0; p < gt->point_count; ++p) {
          h.truth.push_back(gt->at(gf, p));
          h.predicted.push_back(pred->at(pred->frame_ids.size() - 1, p));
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
        break;
      }
    }
    if (progress) progress(i + 1, src.count);
    if (control.stop && control.stop()) {
      run.end = RunEnd::interrupted;
      break;
    }
  }
  run.params_used = tr.params();
  try {
    run.final_surfels = tr.snapshot();
  } catch (const std::exception&) {
    if (run.end != RunEnd::failed) throw;  // after a failure the model may be gone with it
  }
  if (gt) {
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

void write_frame_fields(io::JsonWriter& j, const tracker::FrameResult& f) {
  j.key("lm_iterations")
      .value(f.lm_iterations)
      .key("evaluations")
      .value(f.evaluations)
      .key("cost_before")
      .value(f.cost_before)
      .key("cost_after")
      .value(f.cost_after);
  j.key("icp_cost").value(f.icp_cost).key("morph_cost").value(f.morph_cost);
  j.key("render_cost").value(f.render_cost).key("regulariser_cost").value(f.regulariser_cost);
  j.key("flow_cost").value(f.flow_cost).key("flow_residuals").value(f.flow_residuals);
  j.key("flow_pixels").value(f.flow_pixels);
  j.key("flow_class_shift_px").value(static_cast<double>(f.flow_class_shift_px));
  std::uint64_t cg = 0;
  for (const auto& t : f.trace) cg += t.cg_iterations;
  j.key("solves").value(static_cast<std::uint64_t>(f.trace.size())).key("cg_iterations").value(cg);
  if (!f.flow_problem.empty()) j.key("flow_problem").value(f.flow_problem);
  j.key("correspondences")
      .value(f.correspondences)
      .key("surfels")
      .value(static_cast<std::uint64_t>(f.surfels));
  j.key("nodes")
      .value(static_cast<std::uint64_t>(f.nodes))
      .key("added")
      .value(static_cast<std::uint64_t>(f.surfels_added));
  j.key("deleted")
      .value(static_cast<std::uint64_t>(f.surfels_deleted))
      .key("merged")
      .value(static_cast<std::uint64_t>(f.surfels_merged));
  j.key("dispatches").value(f.dispatches);
  j.key("wall_ms").begin_object();
  for (const auto& [k, v] : f.wall_ms) j.key(k).value(v);
  j.end_object().key("gpu_ms").begin_object();
  for (const auto& [k, v] : f.gpu_ms) j.key(k).value(v);
  j.end_object();
}

void write_run_summary(const std::filesystem::path& file, const TrackingRun& run,
                       const std::string& method, const engine::Context& context,
                       const tracker::TrackerParams& params, const RunJob* job) {
  io::JsonWriter j;
  j.begin_object();
  j.key("method").value(method);
  if (job) {
    j.key("job").begin_object().key("dataset").value(job->dataset);
    j.key("options").begin_object();
    for (const auto& [k, v] : job->options) j.key(k).value(v);
    j.end_object().key("exit_code").value(job->exit_code).end_object();
  }
  j.key("parameters").begin_object();
  for (const auto& e : tracker::param_entries()) {
    const std::string v = tracker::get_param(params, e.key);
    j.key(e.key);
    if (e.type == "boolean")
      j.value(v == "true");
    else if (e.type == "number" || e.type == "integer")
      j.value(std::stod(v));
    else
      j.value(v);
  }
  j.end_object();
  j.key("device").value(context.info().name);
  // How the run ended: the outputs of a partial, interrupted or failed run cover frames_done.
  j.key("run").begin_object().key("status").value(run_end_name(run.end));
  j.key("frames_done").value(static_cast<std::uint64_t>(run.frames.size()));
  j.key("frames_total").value(static_cast<std::uint64_t>(run.frames_total));
  std::uint64_t unreadable = 0;
  for (const auto& u : run.unreadable) unreadable += !u.empty();
  j.key("unreadable_frames").value(unreadable);
  if (!run.end_reason.empty()) j.key("reason").value(run.end_reason);
  j.end_object();
  j.key("frames").value(static_cast<std::uint64_t>(run.frames.size()));
  j.key("median_frame_ms").value(run.median_frame_ms);
  j.key("median_host_ms").value(run.median_host_ms);
  j.key("median_device_ms").value(run.median_device_ms);
  j.key("median_dispatches").value(run.median_dispatches);
  j.key("median_wall_ms").begin_object();
  for (const auto& [k, v] : run.median_wall_ms) j.key(k).value(v);
  j.end_object();
  j.key("median_gpu_ms").begin_object();
  for (const auto& [k, v] : run.median_gpu_ms) j.key(k).value(v);
  j.end_object();
  if (!run.median_kernel_ms.empty()) {  // SEMSUPER_PROFILE_KERNELS=1
    j.key("median_kernel_ms").begin_object();
    for (const auto& [k, v] : run.median_kernel_ms) j.key(k).value(v);
    j.end_object();
  }
  if (run.predicted) {
    j.key("reprojection_error_px").begin_object();
    j.key("mean")
        .value(run.error.mean)
        .key("std")
        .value(run.error.stddev)
        .key("count")
        .value(static_cast<std::uint64_t>(run.error.count));
    j.end_object();
    j.key("no_motion_error_px").begin_object();
    j.key("mean").value(run.no_motion_error.mean).key("std").value(run.no_motion_error.stddev);
    j.end_object();
    if (run.near_boundary_error.count > 0) {
      j.key("near_boundary_error_px").begin_object();
      j.key("threshold_px").value(kNearBoundaryPx);
      j.key("mean").value(run.near_boundary_error.mean);
      j.key("std").value(run.near_boundary_error.stddev);
      j.key("count").value(static_cast<std::uint64_t>(run.near_boundary_error.count));
      j.key("no_motion_mean").value(run.near_boundary_no_motion_error.mean);
      j.end_object();
    }
    j.key("per_frame_error_px").begin_array();
    for (const auto& e : run.per_frame_error) {
      j.begin_object().key("frame").value(e.frame).key("tracker").value(e.tracker);
      j.key("no_motion")
          .value(e.no_motion)
          .key("points")
          .value(static_cast<std::uint64_t>(e.count))
          .end_object();
    }
    j.end_array();
  }
  j.key("per_frame").begin_array();
  for (std::size_t i = 0; i < run.frames.size(); ++i) {
    const auto& f = run.frames[i];
    j.begin_object();
    j.key("frame").value(static_cast<std::uint64_t>(i)).key("id").value(run.frame_ids[i]);
    j.key("status").value(frame_status(run, i));
    if (!run.unreadable[i].empty()) {  // nothing else is known about the frame
      j.key("reason").value(run.unreadable[i]).end_object();
      continue;
    }
    write_frame_fields(j, f);
    j.end_object();
  }
  j.end_array();
  j.end_object();
  io::write_text_file(file, j.str() + "\n");
}

namespace {
// The default of --method: what a run without options tracks with.
constexpr const char* kDefaultMethod = "semantic-super";

std::string number_text(double v) {
  char buf[64];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  return std::string(buf, r.ptr);
}
}  // namespace

std::vector<cli::Option> tracker_options() {
  std::vector<cli::Option> options = {
      {"config", "FILE",
       "tracker parameters from a JSON or YAML file (keys: --help-params; options given here "
       "win)",
       ""},
      {"set", "KEY=V[,KEY=V]",
       "set any tracker parameter (e.g. solver.arap_weight=5); may be repeated", ""},
      {"help-params", "", "list every tracker parameter with its value for --method, and exit", ""},
      {"method", "NAME",
       "super (SuPer: ICP + graph terms), nosoftlabel (hard semantic skinning, same-label ICP, "
       "morph) or semantic-super (soft semantic skinning, JSD-weighted ICP, morph, and beyond "
       "the paper the optical-flow term; --flow off for the paper's)",
       kDefaultMethod},
      // Composite switches: each sets several parameters, or a weight only when turned on.
      {"icp", "on|off", "point-to-plane ICP term (off: the graph terms alone)", "on"},
      {"jsd", "on|off", "weight ICP pairs by exp(-kappa JSD) of their scores (method's)", ""},
      {"morph", "on|off", "semantic morphing loss (method's)", ""},
      {"morph-weight", "W",
       "morphing-loss weight (pixels converted to metres at depth); turns --morph on",
       number_text(tracker::kPresetMorphWeight)},
      {"render-loss", "on|off",
       "the render loss: SSIM between the image and the splat-rendered model (paper eq. 5)", "off"},
      {"render-weight", "W", "render-loss weight; turns --render-loss on",
       number_text(tracker::kPresetRenderWeight)},
      {"flow", "on|off",
       "optical-flow correspondence term (beyond the paper, like Python-SuPer's latest code): "
       "dense flow from the previous frame moves each surfel's target; flow.* parameters; "
       "--flow off gives the paper's method",
       "method's: on for semantic-super"},
      {"flow-weight", "W", "flow-term weight; turns --flow on",
       number_text(tracker::kPresetFlowWeight)},
      {"no-fusion", "", "do not fuse frames into the model", ""}};
  // One option per parameter alias: help and default from the parameter table.
  const auto preset = tracker::method_preset(kDefaultMethod);
  for (const auto& alias : tracker::param_aliases()) {
    std::string help;
    for (const auto& e : tracker::param_entries())
      if (e.key == alias.key) help = e.help;
    help += " (" + alias.key + (alias.unit.empty() ? "" : ", here in " + alias.unit) + ")";
    options.push_back({alias.option, alias.value_name, help, tracker::alias_value(alias, preset)});
  }
  return options;
}

std::string method_of(const ParamSources& sources) {
  if (sources.method) return *sources.method;
  if (sources.config)
    for (const auto& e : read_config(*sources.config))
      if (e.key == "method") return e.value;
  return kDefaultMethod;
}

std::string method_from(const cli::Args& args) {
  ParamSources sources;
  sources.method = args.get("method");
  if (const auto file = args.get("config")) sources.config = *file;
  return method_of(sources);
}

namespace {

ParamSources sources_from(const cli::Args& args) {
  ParamSources sources;
  sources.method = args.get("method");
  if (const auto file = args.get("config")) sources.config = *file;
  if (const auto sets = args.get("set")) {
    std::stringstream list(*sets);
    for (std::string kv; std::getline(list, kv, ',');) sources.sets.push_back(kv);
  }
  return sources;
}

// Parameters being built step by step. Value checks span parameters (TrackerParams::validate),
// so each step is checked after it is applied: when the end result is invalid, the step that
// made it so is named (file, line, key; or the option).
struct ParamBuild {
  struct Step {
    std::string file;   ///< empty: the command line
    std::string where;  ///< "line 3: solver.arap_weight = -5", "--set solver.arap_weight=-5"
  };
  tracker::TrackerParams p;
  std::optional<Step> culprit;
  bool valid = true;

  void checked(Step step) {
    const bool now = p.validate().empty();
    if (valid && !now) culprit = std::move(step);
    valid = now;
  }
  // Throws for the first step that made the parameters invalid.
  void finish() const {
    if (const auto problem = p.validate(); !problem.empty()) {
      const std::string where = culprit ? culprit->where + ": " : std::string();
      if (culprit && !culprit->file.empty()) throw ParamFileError(culprit->file, where + problem);
      throw cli::UsageError(where + problem);
    }
  }
};

// "KEY=VALUE" items (named `name` in messages: "--set"), each checked as it is applied.
void apply_sets(ParamBuild& b, const std::vector<std::string>& sets, const std::string& name) {
  for (const auto& kv : sets) {
    const auto eq = kv.find('=');
    if (eq == std::string::npos) throw cli::UsageError(name + ": '" + kv + "' is not KEY=VALUE");
    if (eq == 0) throw cli::UsageError(name + ": '" + kv + "' has no key before '='");
    try {
      tracker::set_param(b.p, kv.substr(0, eq), kv.substr(eq + 1));
    } catch (const std::invalid_argument& err) {
      throw cli::UsageError(name + ": " + err.what());
    }
    b.checked({"", name + " " + kv});
  }
}

// The preset, then the configuration file, then the sets.
ParamBuild build_params(const ParamSources& sources) {
  ParamBuild b;
  const auto& file = sources.config;
  const auto entries = file ? read_config(*file) : std::vector<ConfigEntry>{};
  const auto line_of = [](const ConfigEntry& e) {
    return e.line ? "line " + std::to_string(e.line) + ": " : std::string();
  };
  // The method comes from the sources, else the file: an unknown one is blamed where it was
  // given.
  const ConfigEntry* file_method = nullptr;
  for (const auto& e : entries)
    if (e.key == "method") file_method = &e;
  try {
    b.p = tracker::method_preset(method_of(sources));
  } catch (const std::invalid_argument& e) {
    if (!sources.method && file_method)
      throw ParamFileError(*file, line_of(*file_method) + "method: " + e.what());
    throw cli::UsageError(sources.method_name + ": " + e.what());
  }
  b.valid = b.p.validate().empty();
  for (const auto& e : entries) {
    if (e.key == "method") continue;
    try {
      tracker::set_param(b.p, e.key, e.value);
    } catch (const std::invalid_argument& err) {
      throw ParamFileError(*file, line_of(e) + err.what());
    }
    b.checked({file->string(), line_of(e) + e.key + " = " + e.value});
  }
  apply_sets(b, sources.sets, sources.set_name);
  return b;
}

}  // namespace

tracker::TrackerParams with_sets(const tracker::TrackerParams& params, const cli::Args& args) {
  ParamBuild b;
  b.p = params;
  b.valid = b.p.validate().empty();
  apply_sets(b, sources_from(args).sets, "--set");
  b.finish();
  return b.p;
}

tracker::TrackerParams tracker_params(const ParamSources& sources) {
  const auto b = build_params(sources);
  b.finish();
  return b.p;
}

tracker::TrackerParams tracker_params_from(const cli::Args& args) {
  auto b = build_params(sources_from(args));
  auto& p = b.p;
  const auto before_options = p;
  // Term switches override the preset, so each row of the paper's ablation runs by name.
  auto on_off = [&](const char* name, bool fallback) {
    const auto v = args.get(name);
    if (!v) return fallback;
    if (*v == "on") return true;
    if (*v == "off") return false;
    throw cli::UsageError(std::string("--") + name + " must be on or off, not '" + *v + "'");
  };
  // The parameter aliases (--arap, --edge-mm, ...), then the composite switches.
  for (const auto& alias : tracker::param_aliases()) {
    const auto v = args.get(alias.option);
    if (!v) continue;
    try {
      tracker::set_alias(p, alias, *v);
    } catch (const std::invalid_argument& err) {
      throw cli::UsageError(err.what());
    }
  }
  if (p.bilateral_radius_px < 0 || p.bilateral_radius_px > 8)
    throw cli::UsageError("--bilateral-px must be in 0..8");
  using Icp = tracker::SemanticIcp;
  if (args.get("jsd")) p.semantic.icp = on_off("jsd", false) ? Icp::jsd : Icp::none;
  if (!on_off("icp", true)) p.solver.icp_weight = 0.0;
  // A term switched on without a weight takes the preset weight (or the file's); a weight given
  // switches its term on.
  const auto term = [&](const char* name, const char* weight_option, double& weight,
                        double preset_weight) {
    if (!on_off(name, weight > 0 || args.get(weight_option))) {
      weight = 0.0;
      return;
    }
    weight = args.get_double(weight_option, weight > 0 ? weight : preset_weight);
  };
  term("morph", "morph-weight", p.semantic.morph_weight, tracker::kPresetMorphWeight);
  term("render-loss", "render-weight", p.render.weight, tracker::kPresetRenderWeight);
  term("flow", "flow-weight", p.flow.weight, tracker::kPresetFlowWeight);
  if (args.flag("no-fusion")) p.fuse = false;
  if (b.valid && !p.validate().empty()) {  // the named options: name the parameters they changed
    std::string changed;
    for (const auto& e : tracker::param_entries()) {
      const auto v = tracker::get_param(p, e.key);
      if (v != tracker::get_param(before_options, e.key))
        changed += (changed.empty() ? "" : ", ") + e.key + " = " + v;
    }
    b.culprit = ParamBuild::Step{"", changed + " (from the command-line options)"};
  }
  b.finish();
  return p;
}

std::string params_help(const cli::Args& args) {
  const auto p = tracker_params_from(args);
  std::string out = "tracker parameters (value for method " + method_from(args) +
                    " with the options given; set them in --config FILE or with --set KEY=V):\n";
  for (const auto& e : tracker::param_entries()) {
    std::string left = "  " + e.key + " = " + tracker::get_param(p, e.key);
    left.resize(std::max<std::size_t>(left.size() + 1, 50), ' ');
    out += left + e.help + " [" + e.type + "]\n";
  }
  return out;
}

}  // namespace semsuper::tools
