// A ROS 1 bag (rosbag) as a recording to track: stereo images (raw or compressed), camera infos,
// an optional depth topic, an optional segmentation topic and joint states, matched into frames
// by their header stamps (sync.h). Frame ids are the left images' ranks in stamp order, so a
// dropped frame leaves a gap and the others keep the ids a folder of the same recording has.
#pragma once
#include <cstdint>
#include <filesystem>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "semsuper/io/camera_file.h"
#include "semsuper/io/dataset.h"
#include "semsuper/rosio/sync.h"

namespace semsuper::rosio {

/// Topic names, with dVRK 2.x-style defaults (dvrk_video's stereo namespace, the PSM's CRTK
/// joint state topics). An image topic may be sensor_msgs/Image or sensor_msgs/CompressedImage;
/// when the name itself is absent, its image_transport sibling NAME/compressed is used.
struct Topics {
  std::string left = "/stereo/left/image_raw";
  std::string right = "/stereo/right/image_raw";
  std::string left_info = "/stereo/left/camera_info";
  std::string right_info = "/stereo/right/camera_info";
  std::string depth = "/stereo/depth";
  std::string segmentation = "/stereo/left/segmentation";
  std::vector<std::string> joints = {"/PSM1/measured_js", "/PSM1/jaw/measured_js"};
  /// Topics the user named: absent from a bag, they are an error; the defaults of the optional
  /// ones (right, depth, segmentation, joints) are used when present. An empty name: not read.
  std::vector<std::string> given;
};

struct RecordingOptions {
  Topics topics;
  /// Messages match a left image when their stamps differ by at most this.
  double tolerance_s = 0.015;
  /// Instead of the camera infos (a bag without them needs this).
  std::optional<io::CameraInfo> camera;
  io::ClassTable classes = io::default_classes();
  /// "auto": rectify the images when the camera infos have distortion or a rotation R; "on",
  /// "off" (the images are rectified already).
  std::string rectify = "auto";
  /// Metres per unit of a 16-bit depth topic (REP 118: millimetres).
  double depth_scale_m = 0.001;
};

/// What a recording holds per role, for reports (`semsuper check`).
struct TopicUse {
  std::string role, topic, type;
  std::size_t messages = 0;
};

class BagRecording {
 public:
  /// Opens `file`, reads every message's stamp and matches frames. Throws io::IoError naming
  /// the file and the reason: not a bag or corrupt, a required topic missing (the topics it has
  /// are listed), no camera info (and no `camera`), a topic of an unexpected type.
  static BagRecording open(const std::filesystem::path& file, const RecordingOptions& options = {});
  BagRecording(BagRecording&&) noexcept;
  BagRecording& operator=(BagRecording&&) noexcept;
  ~BagRecording();

  const std::filesystem::path& file() const;
  const io::CameraInfo& camera() const;
  const io::ClassTable& classes() const;
  std::size_t frame_count() const;
  std::int64_t frame_id(std::size_t index) const;
  double stamp_s(std::size_t index) const;
  /// Left images in the bag (frames before matching).
  std::size_t left_messages() const;
  /// Dropped frames and frames without joint states.
  const std::vector<MatchReport>& reports() const;
  std::size_t dropped_frames() const;
  bool has_right() const;
  bool has_depth() const;
  bool has_segmentation() const;
  bool has_joints() const;
  bool rectified() const;  ///< the images are rectified on reading
  /// cx of the rectified right camera minus the left's (stereo depth).
  double disparity_offset_px() const;
  const std::vector<TopicUse>& topics() const;

  /// Frame `index`'s images (rgb, right, depth, segmentation). Throws io::IoError naming the
  /// bag, the topic and the message.
  io::Frame load(std::size_t index) const;
  /// Frame `index`'s joint readings by joint name (every joint topic's nearest message within
  /// the tolerance); empty when none matched.
  std::map<std::string, double> joints(std::size_t index) const;
  /// Every joint name the joint topics carry, in first-seen order.
  std::vector<std::string> joint_names() const;

 private:
  struct Impl;
  explicit BagRecording(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

/// Whether `file` looks like a ROS 1 bag (its first bytes are "#ROSBAG V2.0").
bool is_bag_file(const std::filesystem::path& file);

}  // namespace semsuper::rosio
