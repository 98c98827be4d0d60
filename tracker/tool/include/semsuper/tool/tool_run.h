// The tool half as a stage of a run (inside `semsuper track`, alone: `semsuper tools`, the ROS
// node): the particle filter over a recording's kinematics, frame by frame, and what the tissue
// tracker excludes as the tool.
#pragma once
#include <optional>
#include <string>
#include <vector>

#include "semsuper/io/dataset.h"
#include "semsuper/tool/kinematics.h"
#include "semsuper/tool/particle_filter.h"
#include "semsuper/tool/tool_surface.h"
#include "semsuper/tracker/surfel_map.h"

namespace semsuper::tool {

class ToolRun {
 public:
  ToolRun(Kinematics kinematics, const io::CameraInfo& camera, const io::ClassTable& classes,
          const ToolFilterParams& params);

  /// Filters one frame: its readings (by frame id), its tool-class pixels (the argmax labels of
  /// the segmentation) and depth. A frame without readings is reported and skipped.
  void frame(const io::Frame& frame);
  /// Adds the readings of frame `id` (in kinematics().readings.joint_names order) as they
  /// arrive (the live node); frame() then filters it.
  void add_readings(std::int64_t id, std::vector<double> values);
  const ToolTrack& track() const { return track_; }
  /// Frames filtered, observed, and the median filter time (ms).
  std::string summary() const;
  const Kinematics& kinematics() const { return kinematics_; }
  const io::CameraInfo& camera() const { return camera_; }
  /// The filtered pose of frame `id` when it was the last frame filtered, else nullptr (a frame
  /// without readings, or none filtered yet).
  const ToolPose* filtered_pose(std::int64_t id) const;
  /// The filtered tool of frame `id` as surfels for the splat renderer (`track --render`): its
  /// surface sampled about 1.2 px apart at the tip's depth, steel grey lit from the camera,
  /// one-hot scores of the first tool-role class in `class_groups` groups. Empty when the frame
  /// has no filtered pose.
  tracker::SurfelArrays surfels(std::int64_t id, std::uint32_t class_groups) const;

 private:
  Kinematics kinematics_;
  ToolParticleFilter filter_;
  std::vector<bool> tool_class_;
  ToolTrack track_;
  io::CameraInfo camera_;
  int tool_label_ = -1;  ///< the first tool-role class, -1 when none
  std::size_t skipped_ = 0;
};

/// What `track` excludes from the tissue as the tool (--tool-mask): the tool classes of the
/// segmentation, the filtered tool's silhouette grown by --tool-mask-dilate, or their union;
/// automatic: the segmentation, or the silhouette on a frame without segmentation (so a
/// recording with kinematics keeps its tool out of the tissue with no network).
enum class ToolMask { automatic, segmentation, silhouette, both };
struct ToolMaskOptions {
  ToolMask mode = ToolMask::automatic;
  double dilate_px = 4.0;
};
/// The tracker's exclusion of frame `f` under `options`: on entry `excluded` holds the pixels
/// the run excludes besides the tool classes (the dataset's mask; empty: none) and `by_class` is
/// true (the tracker excludes the segmentation's tool classes). Kept for `segmentation`, for
/// `automatic` on a segmented frame and for a frame without a filtered pose (no readings);
/// `silhouette` (and `automatic` on a frame without segmentation) replaces the tool classes with
/// the filtered tool's silhouette grown by dilate_px (by_class false); `both` adds it.
void exclude_tool(const ToolRun& run, const io::Frame& f, const ToolMaskOptions& options,
                  std::vector<std::uint8_t>& excluded, bool& by_class);

/// A ToolRun when the dataset has kinematics (kinematics/joints.csv), else nothing; a dataset
/// whose kinematics files are wrong throws io::IoError naming the file.
std::optional<ToolRun> tool_run_for(const io::Dataset& dataset,
                                    const ToolFilterParams& params);

}  // namespace semsuper::tool
