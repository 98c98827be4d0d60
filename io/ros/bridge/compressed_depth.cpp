// image_transport's compressedDepth codec (compressed_depth_image_transport, PNG variant), read
// and written with OpenCV alone: no ROS header, so the bag reader and the live node share it.
#include <cmath>
#include <cstring>
#include <limits>
#include <opencv2/imgcodecs.hpp>
#include <stdexcept>

#include "semsuper/rosio/bag_file.h"

namespace semsuper::rosio {

namespace {

// The codec's ConfigHeader as it lies in the message: int32 format (0: inverse depth), float
// depthParam[2] (A, B), little-endian, 12 bytes, then the PNG.
constexpr std::size_t kHeaderBytes = 12;

std::string encoding_of(const std::string& format) {
  std::string e = format.substr(0, format.find(';'));
  while (!e.empty() && e.back() == ' ') e.pop_back();
  return e;
}

}  // namespace

bool is_compressed_depth_format(const std::string& format) {
  return format.find("compressedDepth") != std::string::npos;
}

DecodedImage decode_compressed_depth(const std::string& format,
                                     const std::vector<std::uint8_t>& data) {
  if (format.find("compressedDepth rvl") != std::string::npos)
    throw std::runtime_error("compressedDepth image in RVL ('" + format +
                             "') is not supported (only PNG)");
  const std::string encoding = encoding_of(format);
  if (encoding != "32FC1" && encoding != "16UC1" && encoding != "mono16")
    throw std::runtime_error("compressedDepth image of encoding '" + encoding +
                             "' is not supported (32FC1 or 16UC1)");
  if (data.size() <= kHeaderBytes)
    throw std::runtime_error("compressedDepth image has " + std::to_string(data.size()) +
                             " bytes, less than its 12-byte header and a PNG");
  std::int32_t kind = 0;
  float A = 0, B = 0;
  std::memcpy(&kind, data.data(), 4);
  std::memcpy(&A, data.data() + 4, 4);
  std::memcpy(&B, data.data() + 8, 4);
  const std::vector<std::uint8_t> png(data.begin() + kHeaderBytes, data.end());
  cv::Mat q;
  try {
    q = cv::imdecode(png, cv::IMREAD_UNCHANGED);
  } catch (const cv::Exception& e) {
    throw std::runtime_error(std::string("compressedDepth image: its PNG cannot be decoded: ") +
                             e.what());
  }
  if (q.empty()) throw std::runtime_error("compressedDepth image: its PNG cannot be decoded");
  if (q.type() != CV_16UC1)
    throw std::runtime_error("compressedDepth image: its PNG is not 16-bit single-channel");
  if (encoding != "32FC1") return {q, encoding};
  if (kind != 0)
    throw std::runtime_error("compressedDepth image has compression format " +
                             std::to_string(kind) + " (0, inverse depth, expected)");
  // Inverse depth q = A / z + B, so z = A / (q - B); q = 0 is no depth.
  cv::Mat z(q.rows, q.cols, CV_32FC1);
  for (int y = 0; y < q.rows; ++y) {
    const auto* in = q.ptr<std::uint16_t>(y);
    auto* out = z.ptr<float>(y);
    for (int x = 0; x < q.cols; ++x)
      out[x] =
          in[x] ? A / (static_cast<float>(in[x]) - B) : std::numeric_limits<float>::quiet_NaN();
  }
  return {z, encoding};
}

std::vector<std::uint8_t> encode_compressed_depth(const cv::Mat& depth, double depth_max_m,
                                                  double quantization, std::string& format) {
  std::int32_t kind = 0;
  float A = 0, B = 0;
  cv::Mat q;
  if (depth.type() == CV_32FC1) {
    // The encoder's quantisation (depth_max, depth_quantization), truncating as it does.
    const float z0 = static_cast<float>(quantization), zmax = static_cast<float>(depth_max_m);
    A = z0 * (z0 + 1.0f);
    B = 1.0f - A / zmax;
    q.create(depth.rows, depth.cols, CV_16UC1);
    for (int y = 0; y < depth.rows; ++y) {
      const auto* in = depth.ptr<float>(y);
      auto* out = q.ptr<std::uint16_t>(y);
      for (int x = 0; x < depth.cols; ++x) {
        const float z = in[x];
        if (!(z > 0 && z < zmax)) {
          out[x] = 0;
          continue;
        }
        const float v = A / z + B;
        if (v >= 65536.0f)
          throw std::runtime_error("compressedDepth: depth " + std::to_string(z) +
                                   " m is below the quantisation's range (" +
                                   std::to_string(A / (65535.0f - B)) +
                                   " m; lower the depth quantization)");
        out[x] = static_cast<std::uint16_t>(v);
      }
    }
    format = "32FC1; compressedDepth png";
  } else if (depth.type() == CV_16UC1) {
    q = depth;
    format = "16UC1; compressedDepth png";
  } else {
    throw std::runtime_error("compressedDepth encodes 32FC1 or 16UC1 depth");
  }
  std::vector<std::uint8_t> png, out(kHeaderBytes);
  if (!cv::imencode(".png", q, png))
    throw std::runtime_error("compressedDepth: PNG encoding failed");
  std::memcpy(out.data(), &kind, 4);
  std::memcpy(out.data() + 4, &A, 4);
  std::memcpy(out.data() + 8, &B, 4);
  out.insert(out.end(), png.begin(), png.end());
  return out;
}

}  // namespace semsuper::rosio
