// The ROS 1 side of a bag, behind a wall: ROS 1's generated message headers do not compile as
// C++20 (they use std::allocator<void>::rebind, removed in C++20), so everything that includes
// them is built as C++17 (target semsuper_ros1_bridge) and hands over plain data: decoded
// images as cv::Mat, camera infos and joint states as vectors. This header is valid C++17 and
// C++20 and includes no ROS header.
#pragma once
#include <cstdint>
#include <map>
#include <memory>
#include <opencv2/core.hpp>
#include <optional>
#include <string>
#include <vector>

namespace semsuper::rosio {

/// A decoded image message: its pixels and encoding (sensor_msgs/image_encodings names).
struct DecodedImage {
  cv::Mat mat;
  std::string encoding;
};

/// sensor_msgs/CameraInfo's calibration.
struct CameraInfoData {
  std::uint32_t width = 0, height = 0;
  std::string distortion_model;
  std::vector<double> D;
  double K[9] = {}, R[9] = {}, P[12] = {};
};

/// sensor_msgs/JointState's positions by name (in message order).
struct JointData {
  std::vector<std::string> names;
  std::vector<double> positions;
};

/// A message's place in a bag: its header stamp (the record time when the header's is zero).
struct MessageStamp {
  double stamp_s = 0;
  double record_s = 0;
};

/// Whether a sensor_msgs/CompressedImage format names image_transport's compressedDepth codec
/// ("32FC1; compressedDepth png", "16UC1; compressedDepth").
bool is_compressed_depth_format(const std::string& format);
/// Decodes a compressedDepth message (compressed_depth_image_transport's PNG variant): `data` is
/// a 12-byte ConfigHeader {int32 format (0: inverse depth); float depthParam[2] = A, B} and a
/// 16-bit PNG. Encoding 16UC1 (or mono16): the PNG is the depth as recorded (REP 118: mm).
/// 32FC1: the PNG holds the quantised inverse depth q = A / z + B, decoded as z = A / (q - B)
/// metres, NaN where q = 0 (no depth). Throws std::runtime_error with the reason (RVL, another
/// encoding, a short or undecodable message).
DecodedImage decode_compressed_depth(const std::string& format,
                                     const std::vector<std::uint8_t>& data);
/// The codec's encoder (the tests' bags): 32FC1 metres quantised as the publisher does with its
/// parameters depth_max (m; beyond it no depth) and depth_quantization (A = q (q + 1), B = 1 -
/// A / depth_max; the value truncated to 16 bits), or 16UC1 as it is. Sets `format`. Throws
/// std::runtime_error for a depth too near for 16 bits (below A / (65535 - B)).
std::vector<std::uint8_t> encode_compressed_depth(const cv::Mat& depth, double depth_max_m,
                                                  double quantization, std::string& format);

/// A bag opened for reading. Every failure is a std::runtime_error with rosbag's reason.
class BagFile {
 public:
  explicit BagFile(const std::string& file);
  BagFile(BagFile&&) noexcept;
  BagFile& operator=(BagFile&&) noexcept;
  ~BagFile();

  /// Topic -> message type (e.g. "sensor_msgs/Image").
  std::map<std::string, std::string> topics() const;
  /// The stamps of a topic's messages, in record order (indexes message k of the topic).
  std::vector<MessageStamp> stamps(const std::string& topic) const;
  /// Message k of a topic, decoded (sensor_msgs/Image by cv_bridge, CompressedImage by OpenCV;
  /// a compressedDepth one by decode_compressed_depth).
  DecodedImage image(const std::string& topic, std::size_t k) const;
  std::optional<CameraInfoData> first_camera_info(const std::string& topic) const;
  JointData joints(const std::string& topic, std::size_t k) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// Writing bags (the tests' recordings of synthetic scenes).
class BagWriter {
 public:
  explicit BagWriter(const std::string& file);
  BagWriter(BagWriter&&) noexcept;
  ~BagWriter();
  struct Stamp {
    double stamp_s = 0, record_s = 0;
    std::uint32_t seq = 0;
    std::string frame_id = "camera";
  };
  /// A raw image: `mat` with `encoding` (rgb8, 32FC1, 32FC4, mono8, ...).
  void image(const std::string& topic, const Stamp& s, const cv::Mat& mat,
             const std::string& encoding);
  /// A PNG-compressed image (sensor_msgs/CompressedImage, format "png"); `bgr` 8-bit.
  void compressed_png(const std::string& topic, const Stamp& s, const cv::Mat& bgr);
  /// A compressedDepth image (encode_compressed_depth) of 32FC1 metres or 16UC1 depth.
  void compressed_depth(const std::string& topic, const Stamp& s, const cv::Mat& depth,
                        double depth_max_m, double quantization);
  void camera_info(const std::string& topic, const Stamp& s, const CameraInfoData& info);
  void joints(const std::string& topic, const Stamp& s, const JointData& joints);
  void close();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace semsuper::rosio
