#include "semsuper/rosio/messages.h"

#include <algorithm>
#include <cmath>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>
#include <stdexcept>

namespace semsuper::rosio {

// sensor_msgs/image_encodings' names.
namespace enc {
constexpr const char *RGB8 = "rgb8", *RGB16 = "rgb16", *BGR8 = "bgr8", *BGR16 = "bgr16",
                     *RGBA8 = "rgba8", *RGBA16 = "rgba16", *BGRA8 = "bgra8", *BGRA16 = "bgra16",
                     *MONO8 = "mono8", *MONO16 = "mono16", *TYPE_8UC1 = "8UC1", *TYPE_8UC3 = "8UC3",
                     *TYPE_8UC4 = "8UC4", *TYPE_16UC1 = "16UC1", *TYPE_16UC3 = "16UC3";
}  // namespace enc

io::ImageF to_rgb(const DecodedImage& d) {
  const cv::Mat& m = d.mat;
  const std::string& e = d.encoding;
  int code = -1;  // to RGB
  if (e == enc::RGB8 || e == enc::RGB16)
    code = -1;
  else if (e == enc::BGR8 || e == enc::BGR16 || e == enc::TYPE_8UC3 || e == enc::TYPE_16UC3)
    code = cv::COLOR_BGR2RGB;
  else if (e == enc::RGBA8 || e == enc::RGBA16)
    code = cv::COLOR_RGBA2RGB;
  else if (e == enc::BGRA8 || e == enc::BGRA16 || e == enc::TYPE_8UC4)
    code = cv::COLOR_BGRA2RGB;
  else if (e == enc::MONO8 || e == enc::MONO16 || e == enc::TYPE_8UC1 || e == enc::TYPE_16UC1)
    code = cv::COLOR_GRAY2RGB;
  else
    throw std::runtime_error("colour image encoding '" + e +
                             "' is not supported (rgb8, bgr8, rgba8, bgra8, mono8, or 16-bit)");
  if (m.depth() != CV_8U && m.depth() != CV_16U)
    throw std::runtime_error("colour image encoding '" + e + "' is not 8 or 16 bit");
  cv::Mat rgb;
  if (code < 0)
    rgb = m;
  else
    cv::cvtColor(m, rgb, code);
  io::ImageF out;
  out.width = static_cast<std::uint32_t>(rgb.cols);
  out.height = static_cast<std::uint32_t>(rgb.rows);
  out.channels = 3;
  out.pixels.resize(std::size_t{out.width} * out.height * 3);
  // As the image files are read (OpenImageIO: v * (1 / max)), so a recording of a dataset
  // tracks like the dataset.
  const float scale = rgb.depth() == CV_8U ? 1.0f / 255.0f : 1.0f / 65535.0f;
  std::size_t k = 0;
  for (int y = 0; y < rgb.rows; ++y) {
    if (rgb.depth() == CV_8U) {
      const auto* row = rgb.ptr<std::uint8_t>(y);
      for (int x = 0; x < rgb.cols * 3; ++x) out.pixels[k++] = static_cast<float>(row[x]) * scale;
    } else {
      const auto* row = rgb.ptr<std::uint16_t>(y);
      for (int x = 0; x < rgb.cols * 3; ++x) out.pixels[k++] = static_cast<float>(row[x]) * scale;
    }
  }
  return out;
}

std::vector<float> to_depth_m(const DecodedImage& d, double depth_scale_m) {
  const cv::Mat& m = d.mat;
  if (m.channels() != 1)
    throw std::runtime_error("depth image has " + std::to_string(m.channels()) +
                             " channels (encoding '" + d.encoding + "'), expected 1");
  cv::Mat f;
  if (m.depth() == CV_32F || m.depth() == CV_64F)
    m.convertTo(f, CV_32F);
  else if (m.depth() == CV_16U)
    m.convertTo(f, CV_32F, depth_scale_m);
  else
    throw std::runtime_error("depth image encoding '" + d.encoding +
                             "' is not supported (32FC1 metres or 16UC1 millimetres)");
  std::vector<float> out(static_cast<std::size_t>(m.rows) * m.cols);
  std::size_t k = 0;
  for (int y = 0; y < f.rows; ++y) {
    const float* row = f.ptr<float>(y);
    for (int x = 0; x < f.cols; ++x, ++k) {
      const float v = row[x];
      if (!std::isfinite(v)) {
        out[k] = 0.0f;  // REP 118: NaN / inf are no measurement
        continue;
      }
      if (v < 0)
        throw std::runtime_error("depth image has a negative depth (" + std::to_string(v) +
                                 " m) at pixel (" + std::to_string(x) + ", " + std::to_string(y) +
                                 ")");
      out[k] = v;
    }
  }
  return out;
}

void to_semantics(const DecodedImage& d, std::uint32_t C, io::Frame& frame) {
  const cv::Mat& m = d.mat;
  const std::size_t n = static_cast<std::size_t>(m.rows) * m.cols;
  std::vector<float> planes(std::size_t{C} * n, 0.0f);
  if (m.channels() == 1 && (m.depth() == CV_8U || m.depth() == CV_16U)) {  // class ids
    cv::Mat ids;
    m.convertTo(ids, CV_32S);
    std::size_t k = 0;
    for (int y = 0; y < ids.rows; ++y)
      for (int x = 0; x < ids.cols; ++x, ++k) {
        const int id = ids.at<int>(y, x);
        if (id >= static_cast<int>(C))
          throw std::runtime_error("label image has class id " + std::to_string(id) +
                                   " at pixel (" + std::to_string(x) + ", " + std::to_string(y) +
                                   "), the class table has " + std::to_string(C) + " classes");
        planes[static_cast<std::size_t>(id) * n + k] = 1.0f;
      }
  } else if (m.depth() == CV_32F) {  // scores, pixel interleaved
    if (static_cast<std::uint32_t>(m.channels()) != C)
      throw std::runtime_error("score image has " + std::to_string(m.channels()) +
                               " channels (encoding '" + d.encoding + "'), the class table has " +
                               std::to_string(C) + " classes");
    std::size_t k = 0;
    for (int y = 0; y < m.rows; ++y) {
      const float* row = m.ptr<float>(y);
      for (int x = 0; x < m.cols; ++x, ++k)
        for (std::uint32_t c = 0; c < C; ++c) {
          const float v = row[static_cast<std::size_t>(x) * C + c];
          if (!std::isfinite(v)) throw std::runtime_error("score image holds a non-finite score");
          planes[c * n + k] = v;
        }
    }
    if (std::all_of(planes.begin(), planes.end(), [](float v) { return v == 0.0f; }))
      throw std::runtime_error("every class score is 0 (no information)");
  } else {
    throw std::runtime_error(
        "segmentation encoding '" + d.encoding +
        "' is not supported (class ids mono8 / mono16, or scores 32FC<classes>)");
  }
  frame.class_count = C;
  frame.probabilities = io::to_probabilities(std::move(planes), C, n);
  frame.labels = io::argmax_labels(frame.probabilities, C, n);
}

bool needs_rectification(const CameraInfoData& info) {
  const bool distorted =
      std::any_of(info.D.begin(), info.D.end(), [](double v) { return v != 0.0; });
  bool rotated = false;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) {
      const double want = r == c ? 1.0 : 0.0;
      // An all-zero R (left unset by some drivers) means no rectification rotation.
      if (info.R[r * 3 + c] != want && info.R[r * 3 + c] != 0.0) rotated = true;
    }
  return distorted || rotated;
}

namespace {
template <std::size_t N>
bool all_zero(const double (&v)[N]) {
  return std::all_of(v, v + N, [](double x) { return x == 0.0; });
}
}  // namespace

io::CameraInfo camera_from_info(const CameraInfoData& left, const CameraInfoData* right) {
  io::CameraInfo c;
  c.width = left.width;
  c.height = left.height;
  if (!all_zero(left.P)) {
    c.fx = left.P[0];
    c.fy = left.P[5];
    c.cx = left.P[2];
    c.cy = left.P[6];
  } else {
    c.fx = left.K[0];
    c.fy = left.K[4];
    c.cx = left.K[2];
    c.cy = left.K[5];
  }
  if (c.width == 0 || c.height == 0) throw std::runtime_error("camera info has a zero image size");
  if (!(c.fx > 0 && c.fy > 0))
    throw std::runtime_error("camera info has no positive focal length (K and P)");
  if (right) {
    if (right->width != left.width || right->height != left.height)
      throw std::runtime_error("the right camera info is " + std::to_string(right->width) + "x" +
                               std::to_string(right->height) + ", the left " +
                               std::to_string(left.width) + "x" + std::to_string(left.height));
    if (all_zero(right->P) || right->P[0] <= 0)
      throw std::runtime_error("the right camera info has no projection matrix P");
    const double baseline = -right->P[3] / right->P[0];
    if (!(baseline > 0))
      throw std::runtime_error("the right camera info's P has Tx = " + std::to_string(right->P[3]) +
                               " (the right camera must sit to the right: Tx = -fx B < 0)");
    c.baseline_m = baseline;
  }
  return c;
}

double disparity_offset_px(const CameraInfoData& left, const CameraInfoData& right) {
  return right.P[2] - left.P[2];
}

Rectifier::Rectifier(const CameraInfoData& info) {
  cv::Mat K(3, 3, CV_64F), R(3, 3, CV_64F), P(3, 3, CV_64F);
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) {
      K.at<double>(r, c) = info.K[r * 3 + c];
      R.at<double>(r, c) = info.R[r * 3 + c];
      P.at<double>(r, c) = info.P[r * 4 + c];
    }
  if (cv::countNonZero(R) == 0) R = cv::Mat::eye(3, 3, CV_64F);
  const cv::Mat D(1, static_cast<int>(info.D.size()), CV_64F, const_cast<double*>(info.D.data()));
  cv::initUndistortRectifyMap(K, D.empty() ? cv::Mat() : D, R, P,
                              cv::Size(static_cast<int>(info.width), static_cast<int>(info.height)),
                              CV_32FC1, map_x_, map_y_);
}

io::ImageF Rectifier::apply(const io::ImageF& image) const {
  cv::Mat in(static_cast<int>(image.height), static_cast<int>(image.width),
             CV_32FC(static_cast<int>(image.channels)), const_cast<float*>(image.pixels.data()));
  cv::Mat out;
  cv::remap(in, out, map_x_, map_y_, cv::INTER_LINEAR, cv::BORDER_CONSTANT);
  io::ImageF r = image;
  std::copy(out.ptr<float>(0), out.ptr<float>(0) + r.pixels.size(), r.pixels.begin());
  return r;
}

std::map<std::string, double> joint_positions(const JointData& m) {
  if (m.positions.size() < m.names.size())
    throw std::runtime_error("joint state names " + std::to_string(m.names.size()) +
                             " joints but has " + std::to_string(m.positions.size()) +
                             " positions");
  std::map<std::string, double> out;
  for (std::size_t i = 0; i < m.names.size(); ++i) out[m.names[i]] = m.positions[i];
  return out;
}

}  // namespace semsuper::rosio
