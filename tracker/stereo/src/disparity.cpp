#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <stdexcept>

#include "rectification_maps.h"
#include "semsuper/io/error.h"
#include "semsuper/stereo/stereo.h"

namespace semsuper::stereo {

namespace {

cv::Mat to_u8(const io::ImageF& img) {
  if (img.channels != 1 && img.channels != 3)
    throw std::invalid_argument("stereo images need 1 or 3 channels, got " +
                                std::to_string(img.channels));
  cv::Mat m(static_cast<int>(img.height), static_cast<int>(img.width),
            img.channels == 3 ? CV_8UC3 : CV_8UC1);
  auto* out = m.ptr<std::uint8_t>();
  for (std::size_t i = 0; i < img.pixels.size(); ++i)
    out[i] = static_cast<std::uint8_t>(std::lround(std::clamp(img.pixels[i], 0.0f, 1.0f) * 255.0f));
  return m;
}

cv::Ptr<cv::StereoSGBM> make_matcher(const SgbmParams& p, int channels) {
  const int area = channels * p.block_size * p.block_size;
  int mode = cv::StereoSGBM::MODE_SGBM;
  if (p.mode == "hh") mode = cv::StereoSGBM::MODE_HH;
  if (p.mode == "3way") mode = cv::StereoSGBM::MODE_SGBM_3WAY;
  // disp12MaxDiff -1: the explicit check below replaces OpenCV's internal one.
  return cv::StereoSGBM::create(p.min_disparity, p.num_disparities, p.block_size,
                                p.p1 > 0 ? p.p1 : 8 * area, p.p2 > 0 ? p.p2 : 32 * area, -1,
                                p.pre_filter_cap, p.uniqueness_ratio, p.speckle_window,
                                p.speckle_range, mode);
}

// SGBM's fixed-point output (x16) to float pixels, 0 where it found no match.
std::vector<float> to_pixels(const cv::Mat& d16, int min_disparity) {
  std::vector<float> out(d16.total(), 0.0f);
  const auto* d = d16.ptr<std::int16_t>();
  for (std::size_t i = 0; i < out.size(); ++i)
    if (d[i] >= min_disparity * 16) out[i] = static_cast<float>(d[i]) / 16.0f;
  return out;
}

// Fills row gaps of at most `max_gap` invalid pixels bounded by valid ones on both sides with
// the smaller disparity (the farther surface: gaps are mostly occlusions of the background).
std::size_t fill_holes(std::vector<float>& d, int w, int h, int max_gap) {
  std::size_t filled = 0;
  for (int y = 0; y < h; ++y) {
    float* row = d.data() + static_cast<std::size_t>(y) * w;
    int x = 0;
    while (x < w) {
      if (row[x] != 0.0f) {
        ++x;
        continue;
      }
      const int start = x;
      while (x < w && row[x] == 0.0f) ++x;
      if (start == 0 || x == w || x - start > max_gap) continue;
      const float v = std::min(row[start - 1], row[x]);
      for (int k = start; k < x; ++k) row[k] = v;
      filled += static_cast<std::size_t>(x - start);
    }
  }
  return filled;
}

// SGBM leaves the first min_disparity + num_disparities columns without a disparity, even where
// the match lies inside the right image (20 % of a 640-px image at 128 disparities). Padding
// both images on the left by that much, then cropping, keeps every pixel whose match exists;
// the black padding never matches, so pixels whose match is outside stay unmatched.
cv::Mat match_padded(cv::StereoSGBM& matcher, const cv::Mat& left, const cv::Mat& right, int pad) {
  cv::Mat L, R, d16;
  cv::copyMakeBorder(left, L, 0, 0, pad, 0, cv::BORDER_CONSTANT, cv::Scalar::all(0));
  cv::copyMakeBorder(right, R, 0, 0, pad, 0, cv::BORDER_CONSTANT, cv::Scalar::all(0));
  matcher.compute(L, R, d16);
  return d16(cv::Rect(pad, 0, left.cols, left.rows)).clone();
}

}  // namespace

std::string SgbmParams::validate() const {
  if (num_disparities <= 0 || num_disparities % 16 != 0)
    return "num_disparities must be a positive multiple of 16 (got " +
           std::to_string(num_disparities) + ")";
  if (block_size < 1 || block_size > 31 || block_size % 2 == 0)
    return "block_size must be odd, 1..31 (got " + std::to_string(block_size) + ")";
  if (p1 < 0 || p2 < 0 || (p1 > 0 && p2 > 0 && p2 <= p1)) return "need 0 < p1 < p2 (or 0 = auto)";
  if (uniqueness_ratio < 0 || uniqueness_ratio > 100) return "uniqueness_ratio must be 0..100";
  if (speckle_window < 0 || speckle_range < 0) return "speckle window and range must be >= 0";
  if (mode != "sgbm" && mode != "hh" && mode != "3way")
    return "mode must be sgbm, hh or 3way (got '" + mode + "')";
  if (!(lr_max_diff_px >= 0)) return "lr_max_diff_px must be >= 0";
  if (fill_holes_px < 0) return "fill_holes_px must be >= 0";
  if (min_depth_m < 0 || max_depth_m < 0 || (max_depth_m > 0 && max_depth_m <= min_depth_m))
    return "depth limits: need 0 <= min < max (0 = no limit)";
  return {};
}

StereoDepth::StereoDepth(StereoCalibration calibration, SgbmParams params)
    : calibration_(std::move(calibration)), params_(std::move(params)) {
  if (const auto problem = params_.validate(); !problem.empty())
    throw std::invalid_argument("stereo matching: " + problem);
}

std::vector<float> StereoDepth::disparity(const io::ImageF& left, const io::ImageF& right,
                                          DisparityStats* stats) const {
  if (left.width != right.width || left.height != right.height || left.channels != right.channels)
    throw std::invalid_argument("stereo pair: the left image is " + std::to_string(left.width) +
                                "x" + std::to_string(left.height) + ", the right " +
                                std::to_string(right.width) + "x" + std::to_string(right.height));
  const auto t0 = std::chrono::steady_clock::now();
  const cv::Mat L = to_u8(left), R = to_u8(right);
  const auto matcher = make_matcher(params_, static_cast<int>(left.channels));
  const int pad = std::max(0, params_.min_disparity + params_.num_disparities);
  std::vector<float> d = to_pixels(match_padded(*matcher, L, R, pad), params_.min_disparity);
  const int w = static_cast<int>(left.width), h = static_cast<int>(left.height);
  DisparityStats s;
  s.pixels = d.size();
  for (float v : d) s.sgbm_invalid += v == 0.0f;

  if (params_.lr_check) {
    // The right-referenced disparity: match the mirrored pair (right as the left image), so
    // disparities stay positive, then mirror back.
    cv::Mat Lf, Rf, d16r;
    cv::flip(R, Lf, 1);
    cv::flip(L, Rf, 1);
    cv::flip(match_padded(*matcher, Lf, Rf, pad), d16r, 1);
    const std::vector<float> dr = to_pixels(d16r, params_.min_disparity);
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x) {
        float& v = d[static_cast<std::size_t>(y) * w + x];
        if (v == 0.0f) continue;
        const int xr = static_cast<int>(std::lround(static_cast<float>(x) - v));
        const float other = xr >= 0 && xr < w ? dr[static_cast<std::size_t>(y) * w + xr] : 0.0f;
        if (other == 0.0f || std::abs(other - v) > params_.lr_max_diff_px) {
          v = 0.0f;
          ++s.lr_rejected;
        }
      }
  }
  if (params_.fill_holes_px > 0) s.filled = fill_holes(d, w, h, params_.fill_holes_px);
  for (float v : d) s.valid += v != 0.0f;
  s.match_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  if (stats) *stats = s;
  return d;
}

std::vector<float> StereoDepth::depth_from_disparity(const std::vector<float>& disparity) const {
  const double fb = calibration_.left.fx * calibration_.baseline_m;
  std::vector<float> z(disparity.size(), 0.0f);
  for (std::size_t i = 0; i < z.size(); ++i) {
    const double d = disparity[i] + calibration_.disparity_offset_px;
    if (disparity[i] == 0.0f || !(d > 0)) continue;
    const double depth = fb / d;
    if (depth < params_.min_depth_m || (params_.max_depth_m > 0 && depth > params_.max_depth_m))
      continue;
    z[i] = static_cast<float>(depth);
  }
  return z;
}

namespace {

// Remaps interleaved float planes (`channels` per pixel).
void remap_image(io::ImageF& img, const cv::Mat& mx, const cv::Mat& my) {
  cv::Mat src(static_cast<int>(img.height), static_cast<int>(img.width),
              CV_32FC(static_cast<int>(img.channels)), img.pixels.data());
  cv::Mat dst;
  cv::remap(src, dst, mx, my, cv::INTER_LINEAR, cv::BORDER_CONSTANT, cv::Scalar::all(0));
  std::copy(dst.ptr<float>(), dst.ptr<float>() + img.pixels.size(), img.pixels.begin());
}

void remap_plane(float* plane, int w, int h, const cv::Mat& mx, const cv::Mat& my) {
  cv::Mat src(h, w, CV_32FC1, plane), dst;
  cv::remap(src, dst, mx, my, cv::INTER_LINEAR, cv::BORDER_CONSTANT, cv::Scalar::all(0));
  std::copy(dst.ptr<float>(), dst.ptr<float>() + static_cast<std::size_t>(w) * h, plane);
}

void remap_u8(std::vector<std::uint8_t>& v, int w, int h, const cv::Mat& mx, const cv::Mat& my,
              std::uint8_t outside) {
  cv::Mat src(h, w, CV_8UC1, v.data()), dst;
  cv::remap(src, dst, mx, my, cv::INTER_NEAREST, cv::BORDER_CONSTANT, cv::Scalar::all(outside));
  std::copy(dst.ptr<std::uint8_t>(), dst.ptr<std::uint8_t>() + v.size(), v.begin());
}

}  // namespace

std::vector<float> StereoDepth::process(io::Frame& f, const io::ClassTable& classes,
                                        const std::filesystem::path& where,
                                        DisparityStats* stats) const {
  if (!f.right)
    throw io::IoError(where, "frame " + std::to_string(f.id) +
                                 " has no right image: stereo depth needs both images");
  const int w = static_cast<int>(f.rgb.width), h = static_cast<int>(f.rgb.height);
  const std::size_t n = static_cast<std::size_t>(w) * h;
  if (calibration_.rectify) {
    const auto& m = *calibration_.maps;
    if (m.left_x.cols != w || m.left_x.rows != h)
      throw io::IoError(where, "frame " + std::to_string(f.id) + " is " + std::to_string(w) + "x" +
                                   std::to_string(h) + ", the calibration is for " +
                                   std::to_string(m.left_x.cols) + "x" +
                                   std::to_string(m.left_x.rows));
    remap_image(f.rgb, m.left_x, m.left_y);
    remap_image(*f.right, m.right_x, m.right_y);
    for (std::uint32_t c = 0; c < f.class_count; ++c)
      remap_plane(f.probabilities.data() + c * n, w, h, m.left_x, m.left_y);
    if (!f.labels.empty()) remap_u8(f.labels, w, h, m.left_x, m.left_y, 0);
    // Pixels the rectification brings from outside the raw image are excluded.
    if (f.mask.empty()) f.mask.assign(n, 0);
    remap_u8(f.mask, w, h, m.left_x, m.left_y, 1);
  }
  std::vector<float> d = disparity(f.rgb, *f.right, stats);
  f.depth_m = depth_from_disparity(d);
  for (std::size_t i = 0; i < n; ++i) {
    const bool masked = !f.mask.empty() && f.mask[i];
    const bool tool = !f.labels.empty() && f.labels[i] < classes.size() &&
                      classes.classes[f.labels[i]].role == io::ClassRole::tool;
    if (masked || tool) f.depth_m[i] = 0.0f;
  }
  return d;
}

DisparityScore score_disparity(const std::vector<float>& d, const std::vector<float>& gt) {
  if (d.size() != gt.size())
    throw std::invalid_argument("disparity and ground truth differ in size");
  DisparityScore s;
  double sum = 0;
  std::size_t bad3 = 0, bad1 = 0;
  for (std::size_t i = 0; i < d.size(); ++i) {
    if (!(gt[i] > 0)) continue;
    ++s.ground_truth;
    if (d[i] == 0.0f) continue;
    ++s.scored;
    const double e = std::abs(static_cast<double>(d[i]) - gt[i]);
    sum += e;
    bad3 += e > 3.0;
    bad1 += e > 1.0;
  }
  if (s.ground_truth)
    s.density = static_cast<double>(s.scored) / static_cast<double>(s.ground_truth);
  if (s.scored) {
    s.end_point_error = sum / static_cast<double>(s.scored);
    s.bad_3px = static_cast<double>(bad3) / static_cast<double>(s.scored);
    s.bad_1px = static_cast<double>(bad1) / static_cast<double>(s.scored);
  }
  return s;
}

}  // namespace semsuper::stereo
