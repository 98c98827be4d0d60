// ROS 1 messages (as the C++17 side hands them over: bag_file.h) to semsuper's frame data:
// images in the usual encodings, depth, segmentation (a label image or per-class scores), camera
// infos, joint states. Shared by the bag reader and the live node (`semsuper ros`). Errors are
// std::runtime_error with the reason; callers name the bag or topic.
#pragma once

#include <map>
#include <opencv2/core.hpp>
#include <optional>
#include <string>
#include <vector>

#include "semsuper/io/camera_file.h"
#include "semsuper/io/dataset.h"
#include "semsuper/io/image_io.h"
#include "semsuper/rosio/bag_file.h"

namespace semsuper::rosio {

/// Colour, 3 channels in [0, 1] (8-bit v / 255, 16-bit v / 65535, as the image files are
/// read). rgb8, bgr8, rgba8, bgra8, mono8, rgb16, bgr16, mono16, and 8UC3 / 8UC1 (as bgr / mono).
io::ImageF to_rgb(const DecodedImage& image);
/// Depth in metres: 32FC1 / 64FC1 metres (NaN and inf: missing), 16UC1 / mono16 times
/// `depth_scale_m` (REP 118: millimetres). 0 = missing; a negative value is an error.
std::vector<float> to_depth_m(const DecodedImage& image, double depth_scale_m);
/// Segmentation into `frame`: class ids (mono8, 8UC1, mono16, 16UC1; each below the class
/// count) as one-hot probabilities, or per-class scores 32FC<n> (n = the class count, pixel
/// interleaved; probabilities kept, other scores soft-maxed once) as the dataset reader does.
void to_semantics(const DecodedImage& image, std::uint32_t class_count, io::Frame& frame);

/// Whether a camera info's images need rectifying: a non-zero distortion or a rotation R other
/// than the identity.
bool needs_rectification(const CameraInfoData& info);
/// The tracking camera of a left camera info: P's intrinsics (the rectified image's; K when P is
/// all zero), the size; with a right camera info the baseline from its P (Tx = -fx B).
/// Throws std::runtime_error for a zero size or focal length, or a right camera that is not to
/// the right (Tx >= 0) or of another size.
io::CameraInfo camera_from_info(const CameraInfoData& left, const CameraInfoData* right = nullptr);
/// cx of the rectified right camera minus the left's (P[2] of each).
double disparity_offset_px(const CameraInfoData& left, const CameraInfoData& right);

/// Undistortion + rectification maps of a camera info (image_proc's: K, D, R, P), applied to a
/// colour image.
class Rectifier {
 public:
  explicit Rectifier(const CameraInfoData& info);
  io::ImageF apply(const io::ImageF& image) const;

 private:
  cv::Mat map_x_, map_y_;
};

/// Joint readings of one message by name (positions; a message with fewer positions than names
/// is an error).
std::map<std::string, double> joint_positions(const JointData& message);

}  // namespace semsuper::rosio
