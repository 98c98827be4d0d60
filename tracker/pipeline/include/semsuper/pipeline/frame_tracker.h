// One frame through the tracker as every front end runs it: the frame's arrays by reference,
// what it excludes besides its mask, the plausibility warnings.
#pragma once
#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "semsuper/engine/context.h"
#include "semsuper/io/camera_file.h"
#include "semsuper/io/dataset.h"
#include "semsuper/pipeline/follower.h"
#include "semsuper/tracker/params.h"
#include "semsuper/tracker/tracker.h"

namespace semsuper::pipeline {

/// A frame as the tracker takes it, by reference: an io::Frame's arrays (view_of) or Python's.
struct FrameView {
  std::span<const float> depth_m;  ///< width * height, 0 = missing; empty: no depth at all
  std::span<const float> rgb;      ///< width * height * 3, linear 0-1
  std::span<const std::uint8_t> labels;
  std::span<const float> probabilities;  ///< class_count planes
  std::span<const std::uint8_t> mask;    ///< non-zero: not tissue (excluded with the tool)
  std::uint32_t class_count = 0;         ///< of probabilities; 0: the class table's
};
FrameView view_of(const io::Frame& frame);

/// What a frame excludes from the tissue besides its mask: pixels (a tool silhouette), and
/// whether the tool-role classes of the segmentation are excluded too.
struct Exclusion {
  std::vector<std::uint8_t> pixels;  ///< empty: none
  bool classes = true;
};

/// One frame through the tracker, as every front end runs it (run_tracking, the ROS node,
/// Python's Tracker): while the parameters exclude the tool, the frame's mask and (by the
/// tracker, Tracker::exclude_classes) the tool-role classes of the class table are not tissue;
/// missing depth is zeros; the class count comes from the probabilities, else the table. Keeps
/// the last frame as TrackFollower binds in it.
class FrameTracker {
 public:
  FrameTracker(engine::Context& context, const io::CameraInfo& camera,
               const io::ClassTable& classes, const tracker::TrackerParams& params);
  /// Throws what Tracker::track throws (a device error, a frame of the wrong size).
  tracker::FrameResult track(const FrameView& frame, const Exclusion& extra = {});
  tracker::Tracker& tracker() { return *tracker_; }
  const tracker::Tracker& tracker() const { return *tracker_; }
  /// The last frame tracked: its depth and exclusion, the tracker's depth range.
  BindFrame bind_frame() const;
  /// The plausibility warnings so far, each said once (on stderr, "semsuper: warning: ...") as
  /// it arose: the first depth map's median 10x outside the parameters' [min_depth_m,
  /// max_depth_m] (millimetres given as metres?); a frame that moved the model's projection by
  /// more than the image's diagonal on average (a parameter far out of scale?).
  const std::vector<std::string>& warnings() const { return warnings_; }

 private:
  void warn(const std::string& line);
  void check_depth(const tracker::TrackerParams& given);
  void check_motion(const std::vector<glm::vec3>& before);

  io::CameraInfo camera_;
  std::uint32_t table_classes_ = 0;
  std::unique_ptr<tracker::Tracker> tracker_;
  std::vector<float> depth_;      // the last frame's, as tracked
  tracker::TrackerParams given_;  // as the caller gave them (scene_scale not yet resolved)
  bool depth_checked_ = false, motion_warned_ = false;
  std::vector<std::string> warnings_;
};

}  // namespace semsuper::pipeline
