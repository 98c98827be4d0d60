// C++17 (see bag_file.h): rosbag, cv_bridge and the sensor_msgs headers.
#include "semsuper/rosio/bag_file.h"

#include "camera_info.h"

#include <cv_bridge/cv_bridge.h>
#include <rosbag/bag.h>
#include <rosbag/view.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/CompressedImage.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/JointState.h>
#include <std_msgs/Header.h>

#include <algorithm>
#include <opencv2/imgcodecs.hpp>
#include <stdexcept>

// A message type that reads only the header every stamped message starts with, so that
// indexing a recording does not deserialise its images ("*": rosbag accepts any type).
namespace semsuper::rosio::detail {
struct HeaderOnly {
  std_msgs::Header header;
};
}  // namespace semsuper::rosio::detail

namespace ros::message_traits {
template <>
struct MD5Sum<semsuper::rosio::detail::HeaderOnly> {
  static const char* value() { return "*"; }
  static const char* value(const semsuper::rosio::detail::HeaderOnly&) { return value(); }
};
template <>
struct DataType<semsuper::rosio::detail::HeaderOnly> {
  static const char* value() { return "*"; }
  static const char* value(const semsuper::rosio::detail::HeaderOnly&) { return value(); }
};
template <>
struct Definition<semsuper::rosio::detail::HeaderOnly> {
  static const char* value() { return ""; }
  static const char* value(const semsuper::rosio::detail::HeaderOnly&) { return value(); }
};
}  // namespace ros::message_traits

namespace ros::serialization {
template <>
struct Serializer<semsuper::rosio::detail::HeaderOnly> {
  template <typename Stream>
  static void read(Stream& stream, semsuper::rosio::detail::HeaderOnly& m) {
    stream.next(m.header);  // the rest of the message is not read
  }
};
}  // namespace ros::serialization

namespace semsuper::rosio {

struct BagFile::Impl {
  rosbag::Bag bag;
  // Per topic its messages in record order (they point into `bag`).
  mutable std::map<std::string, std::vector<rosbag::MessageInstance>> messages;

  const std::vector<rosbag::MessageInstance>& of(const std::string& topic) const {
    auto it = messages.find(topic);
    if (it != messages.end()) return it->second;
    std::vector<rosbag::MessageInstance> list;
    rosbag::View v(bag, rosbag::TopicQuery(topic));
    for (const auto& m : v) list.push_back(m);
    return messages.emplace(topic, std::move(list)).first->second;
  }
  template <class T>
  boost::shared_ptr<T> get(const std::string& topic, std::size_t k) const {
    const auto& list = of(topic);
    if (k >= list.size()) throw std::runtime_error("no message " + std::to_string(k));
    auto p = list[k].instantiate<T>();
    if (!p)
      throw std::runtime_error("is " + list[k].getDataType() + ", not " +
                               ros::message_traits::DataType<T>::value());
    return p;
  }
};

BagFile::BagFile(const std::string& file) : impl_(std::make_unique<Impl>()) {
  impl_->bag.open(file, rosbag::bagmode::Read);
}
BagFile::BagFile(BagFile&&) noexcept = default;
BagFile& BagFile::operator=(BagFile&&) noexcept = default;
BagFile::~BagFile() = default;

std::map<std::string, std::string> BagFile::topics() const {
  std::map<std::string, std::string> out;
  rosbag::View all(impl_->bag);
  for (const auto* c : all.getConnections()) out[c->topic] = c->datatype;
  return out;
}

std::vector<MessageStamp> BagFile::stamps(const std::string& topic) const {
  std::vector<MessageStamp> out;
  for (const auto& m : impl_->of(topic)) {
    const auto h = m.instantiate<detail::HeaderOnly>();
    MessageStamp s;
    s.record_s = m.getTime().toSec();
    s.stamp_s = h ? h->header.stamp.toSec() : 0.0;
    if (s.stamp_s == 0.0) s.stamp_s = s.record_s;
    out.push_back(s);
  }
  return out;
}

DecodedImage BagFile::image(const std::string& topic, std::size_t k) const {
  const auto& list = impl_->of(topic);
  if (k >= list.size()) throw std::runtime_error("no message " + std::to_string(k));
  const auto type = list[k].getDataType();
  if (type == "sensor_msgs/CompressedImage") {
    const auto p = impl_->get<sensor_msgs::CompressedImage>(topic, k);
    if (is_compressed_depth_format(p->format)) return decode_compressed_depth(p->format, p->data);
    try {
      const auto c = cv_bridge::toCvCopy(*p);
      if (c->image.empty()) throw std::runtime_error("nothing decoded");
      return {c->image, c->encoding};
    } catch (const std::exception& e) {
      throw std::runtime_error("compressed image (format '" + p->format +
                               "') cannot be decoded: " + e.what());
    }
  }
  const auto p = impl_->get<sensor_msgs::Image>(topic, k);
  try {
    const auto c = cv_bridge::toCvCopy(*p);
    return {c->image, c->encoding};
  } catch (const std::exception& e) {
    throw std::runtime_error("image (" + p->encoding + ", " + std::to_string(p->width) + "x" +
                             std::to_string(p->height) + ") cannot be read: " + e.what());
  }
}

std::optional<CameraInfoData> BagFile::first_camera_info(const std::string& topic) const {
  for (const auto& m : impl_->of(topic))
    if (const auto p = m.instantiate<sensor_msgs::CameraInfo>()) return camera_info_data(*p);
  return std::nullopt;
}

JointData BagFile::joints(const std::string& topic, std::size_t k) const {
  const auto p = impl_->get<sensor_msgs::JointState>(topic, k);
  return {p->name, p->position};
}

struct BagWriter::Impl {
  rosbag::Bag bag;
};

BagWriter::BagWriter(const std::string& file) : impl_(std::make_unique<Impl>()) {
  impl_->bag.open(file, rosbag::bagmode::Write);
}
BagWriter::BagWriter(BagWriter&&) noexcept = default;
BagWriter::~BagWriter() = default;

namespace {
std_msgs::Header header(const BagWriter::Stamp& s) {
  std_msgs::Header h;
  h.stamp = ros::Time(s.stamp_s);
  h.seq = s.seq;
  h.frame_id = s.frame_id;
  return h;
}
}  // namespace

void BagWriter::image(const std::string& topic, const Stamp& s, const cv::Mat& mat,
                      const std::string& encoding) {
  const cv_bridge::CvImage c(header(s), encoding, mat);
  impl_->bag.write(topic, ros::Time(s.record_s), *c.toImageMsg());
}

void BagWriter::compressed_png(const std::string& topic, const Stamp& s, const cv::Mat& bgr) {
  sensor_msgs::CompressedImage m;
  m.header = header(s);
  m.format = "bgr8; png compressed bgr8";
  cv::imencode(".png", bgr, m.data);
  impl_->bag.write(topic, ros::Time(s.record_s), m);
}

void BagWriter::compressed_depth(const std::string& topic, const Stamp& s, const cv::Mat& depth,
                                 double depth_max_m, double quantization) {
  sensor_msgs::CompressedImage m;
  m.header = header(s);
  m.data = encode_compressed_depth(depth, depth_max_m, quantization, m.format);
  impl_->bag.write(topic, ros::Time(s.record_s), m);
}

void BagWriter::camera_info(const std::string& topic, const Stamp& s, const CameraInfoData& c) {
  sensor_msgs::CameraInfo m;
  m.header = header(s);
  m.width = c.width;
  m.height = c.height;
  m.distortion_model = c.distortion_model;
  m.D = c.D;
  std::copy(c.K, c.K + 9, m.K.begin());
  std::copy(c.R, c.R + 9, m.R.begin());
  std::copy(c.P, c.P + 12, m.P.begin());
  impl_->bag.write(topic, ros::Time(s.record_s), m);
}

void BagWriter::joints(const std::string& topic, const Stamp& s, const JointData& j) {
  sensor_msgs::JointState m;
  m.header = header(s);
  m.name = j.names;
  m.position = j.positions;
  impl_->bag.write(topic, ros::Time(s.record_s), m);
}

void BagWriter::close() {
  impl_->bag.close();
}

}  // namespace semsuper::rosio
