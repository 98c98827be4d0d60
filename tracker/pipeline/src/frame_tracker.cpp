#include "semsuper/pipeline/frame_tracker.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "semsuper/pipeline/convert.h"

namespace semsuper::pipeline {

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
  return BindFrame{camera_.width,        camera_.height, depth_,
                   tracker_->excluded(), p.min_depth_m,  p.max_depth_m};
}

}  // namespace semsuper::pipeline
