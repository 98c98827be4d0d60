#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "rectification_maps.h"
#include "semsuper/io/error.h"
#include "semsuper/stereo/stereo.h"

namespace semsuper::stereo {

namespace fs = std::filesystem;

namespace {

// The merged calibration files: a key is taken from the first file that has it.
class CalibrationFiles {
 public:
  explicit CalibrationFiles(const std::vector<fs::path>& files) : files_(files) {
    if (files.empty()) throw io::IoError("", "no stereo calibration file given");
    for (const auto& f : files) {
      std::error_code ec;
      if (!fs::is_regular_file(f, ec)) throw io::IoError(f, "no such calibration file");
      storages_.emplace_back();
      try {
        if (!storages_.back().open(f.string(), cv::FileStorage::READ))
          throw io::IoError(f, "OpenCV cannot open it as YAML, XML or JSON");
      } catch (const cv::Exception& e) {
        throw io::IoError(f, "is not an OpenCV YAML / XML / JSON file: " + e.err);
      }
    }
  }

  bool has(const std::string& key) const { return find(key).first != nullptr; }

  /// The file that holds `key` (for messages), else the first file.
  const fs::path& where(const std::string& key) const {
    const auto [node, file] = find(key);
    return node ? *file : files_.front();
  }
  std::string where_all() const {
    std::string s;
    for (const auto& f : files_) s += (s.empty() ? "" : " + ") + f.string();
    return s;
  }

  double number(const std::string& key) const {
    const auto [node, file] = find(key);
    if (!node) throw io::IoError(files_.front(), "missing key '" + key + "'");
    if (!node->isReal() && !node->isInt())
      throw io::IoError(*file, "'" + key + "' is not a number");
    const double v = node->real();
    if (!std::isfinite(v)) throw io::IoError(*file, "'" + key + "' is not finite");
    return v;
  }
  std::optional<std::string> text(const std::string& key) const {
    const auto [node, file] = find(key);
    if (!node) return std::nullopt;
    if (!node->isString()) throw io::IoError(*file, "'" + key + "' must be a string");
    return node->string();
  }

  /// A rows x cols matrix of doubles; `alternatives` lists other accepted shapes.
  cv::Mat matrix(const std::string& key, int rows, int cols,
                 const std::vector<std::pair<int, int>>& alternatives = {}) const {
    const auto [node, file] = find(key);
    if (!node) throw io::IoError(files_.front(), "missing key '" + key + "'");
    cv::Mat m;
    try {
      if (node->isSeq()) {  // a plain list of numbers (JSON)
        std::vector<double> v;
        for (const auto& e : *node) {
          if (!e.isReal() && !e.isInt())
            throw io::IoError(*file, "'" + key + "' holds a non-number");
          v.push_back(e.real());
        }
        m = cv::Mat(v, true).reshape(1, 1);
        if (static_cast<int>(v.size()) == rows * cols) m = m.reshape(1, rows);
        for (const auto& [r, c] : alternatives)
          if (static_cast<int>(v.size()) == r * c && r * c != rows * cols) m = m.reshape(1, r);
      } else {
        (*node) >> m;
      }
    } catch (const cv::Exception& e) {
      throw io::IoError(*file, "'" + key + "' is not a matrix: " + e.err);
    }
    if (m.empty()) throw io::IoError(*file, "'" + key + "' is not a matrix");
    m.convertTo(m, CV_64F);
    bool ok = m.rows == rows && m.cols == cols;
    for (const auto& [r, c] : alternatives) ok = ok || (m.rows == r && m.cols == c);
    if (!ok) {
      std::string want = std::to_string(rows) + "x" + std::to_string(cols);
      for (const auto& [r, c] : alternatives)
        want += " or " + std::to_string(r) + "x" + std::to_string(c);
      throw io::IoError(*file, "'" + key + "' must be a " + want + " matrix (is " +
                                   std::to_string(m.rows) + "x" + std::to_string(m.cols) + ")");
    }
    for (int i = 0; i < m.rows * m.cols; ++i)
      if (!std::isfinite(m.at<double>(i)))
        throw io::IoError(*file, "'" + key + "' holds a non-finite value");
    return m;
  }

 private:
  std::pair<const cv::FileNode*, const fs::path*> find(const std::string& key) const {
    for (std::size_t i = 0; i < storages_.size(); ++i) {
      cache_ = storages_[i][key];
      if (!cache_.empty() && !cache_.isNone()) return {&cache_, &files_[i]};
    }
    return {nullptr, nullptr};
  }
  std::vector<fs::path> files_;
  std::vector<cv::FileStorage> storages_;
  mutable cv::FileNode cache_;
};

double metres_per_unit(const CalibrationFiles& c) {
  const auto unit = c.text("translation_unit");
  if (!unit || *unit == "m") return 1.0;
  if (*unit == "mm") return 0.001;
  if (*unit == "cm") return 0.01;
  throw io::IoError(c.where("translation_unit"),
                    "translation_unit must be m, cm or mm (got '" + *unit + "')");
}

void check_camera(const fs::path& file, const StereoCalibration& s) {
  if (!(s.left.fx > 0 && s.left.fy > 0))
    throw io::IoError(file, "focal lengths must be positive (fx " + std::to_string(s.left.fx) +
                                ", fy " + std::to_string(s.left.fy) + ")");
  if (!(s.baseline_m > 0))
    throw io::IoError(file, "baseline must be positive (got " + std::to_string(s.baseline_m) +
                                " m; the right camera must be to the right of the left, "
                                "T_x < 0 in OpenCV's convention)");
  if (s.baseline_m > 0.5)
    std::fprintf(stderr,
                 "semsuper: warning: %s: stereo baseline %.3f m is unusually long; if T is in "
                 "millimetres add 'translation_unit: mm'\n",
                 file.c_str(), s.baseline_m);
}

std::pair<std::uint32_t, std::uint32_t> size_from(
    const CalibrationFiles& c, std::optional<std::pair<std::uint32_t, std::uint32_t>> image_size) {
  for (const auto& [wk, hk] : {std::pair{"image_width", "image_height"}, {"width", "height"}}) {
    if (c.has(wk) && c.has(hk)) {
      const double w = c.number(wk), h = c.number(hk);
      if (w != std::floor(w) || h != std::floor(h) || w < 16 || h < 16 || w > 16384 || h > 16384)
        throw io::IoError(c.where(wk), std::string("'") + wk + "' and '" + hk +
                                           "' must be integers in 16..16384");
      const std::pair<std::uint32_t, std::uint32_t> s{static_cast<std::uint32_t>(w),
                                                      static_cast<std::uint32_t>(h)};
      if (image_size && *image_size != s)
        throw io::IoError(c.where(wk), "calibrated for " + std::to_string(s.first) + "x" +
                                           std::to_string(s.second) + ", the images are " +
                                           std::to_string(image_size->first) + "x" +
                                           std::to_string(image_size->second));
      return s;
    }
  }
  if (image_size) return *image_size;
  throw io::IoError(c.where("M1"),
                    "needs the image size: add image_width and image_height, or give the images");
}

}  // namespace

StereoCalibration read_stereo_calibration(
    const std::vector<fs::path>& files, ImageState state,
    std::optional<std::pair<std::uint32_t, std::uint32_t>> image_size) {
  const CalibrationFiles c(files);
  const double unit = metres_per_unit(c);
  StereoCalibration s;
  // Any of the raw pair's keys means a raw calibration (then a missing one is named below).
  const bool has_raw = c.has("M1") || c.has("M2") || c.has("R") || c.has("T");
  const bool has_rectified = (c.has("P1") && c.has("P2")) || c.has("Q") ||
                             (c.has("fx") && (c.has("baseline") || c.has("baseline_m")));
  if (state == ImageState::automatic) {
    if (has_raw && !has_rectified)
      state = ImageState::raw;
    else if (has_raw && c.has("M1") && c.has("M2") && c.has("R") && c.has("T"))
      state = ImageState::raw;
    else if (has_rectified)
      state = ImageState::rectified;
    else
      throw io::IoError(c.where_all(),
                        "holds no stereo calibration: expected M1, D1, M2, D2, R, T (raw images), "
                        "P1 and P2, Q, or fx, cx, cy and baseline (rectified images)");
  }

  if (state == ImageState::raw) {
    for (const char* key : {"M1", "M2", "R", "T"})
      if (!c.has(key))
        throw io::IoError(c.where_all(), std::string("raw images need M1, D1, M2, D2, R and T: "
                                                     "missing key '") +
                                             key + "'");
    const auto [w, h] = size_from(c, image_size);
    const cv::Mat M1 = c.matrix("M1", 3, 3), M2 = c.matrix("M2", 3, 3);
    const std::vector<std::pair<int, int>> dist_shapes = {{1, 4}, {1, 8}, {1, 12}, {1, 14},
                                                          {4, 1}, {5, 1}, {8, 1}};
    const cv::Mat D1 =
        c.has("D1") ? c.matrix("D1", 1, 5, dist_shapes) : cv::Mat::zeros(1, 5, CV_64F);
    const cv::Mat D2 =
        c.has("D2") ? c.matrix("D2", 1, 5, dist_shapes) : cv::Mat::zeros(1, 5, CV_64F);
    cv::Mat R = c.matrix("R", 3, 3, {{3, 1}, {1, 3}});
    if (R.rows * R.cols == 3) cv::Rodrigues(R.reshape(1, 3), R);
    if (std::abs(cv::determinant(R) - 1.0) > 1e-3)
      throw io::IoError(c.where("R"), "'R' is not a rotation (determinant " +
                                          std::to_string(cv::determinant(R)) + ")");
    const cv::Mat T = c.matrix("T", 3, 1, {{1, 3}}).reshape(1, 3) * unit;
    if (!(M1.at<double>(0, 0) > 0 && M1.at<double>(1, 1) > 0 && M2.at<double>(0, 0) > 0 &&
          M2.at<double>(1, 1) > 0))
      throw io::IoError(c.where("M1"), "focal lengths in M1 and M2 must be positive");
    if (!(T.at<double>(0) < 0))
      throw io::IoError(c.where("T"),
                        "baseline must be positive: T_x is " + std::to_string(T.at<double>(0)) +
                            " (OpenCV's convention: the right camera at negative T_x)");
    if (std::abs(T.at<double>(1)) > std::abs(T.at<double>(0)))
      throw io::IoError(c.where("T"), "is a vertical rig (|T_y| > |T_x|): not supported");
    cv::Mat R1, R2, P1, P2, Q;
    const cv::Size size(static_cast<int>(w), static_cast<int>(h));
    cv::stereoRectify(M1, D1, M2, D2, size, R, T, R1, R2, P1, P2, Q, cv::CALIB_ZERO_DISPARITY, 0,
                      size);
    auto maps = std::make_shared<StereoCalibration::Maps>();
    cv::initUndistortRectifyMap(M1, D1, R1, P1, size, CV_32FC1, maps->left_x, maps->left_y);
    cv::initUndistortRectifyMap(M2, D2, R2, P2, size, CV_32FC1, maps->right_x, maps->right_y);
    s.maps = maps;
    s.rectify = true;
    s.left.fx = P1.at<double>(0, 0);
    s.left.fy = P1.at<double>(1, 1);
    s.left.cx = P1.at<double>(0, 2);
    s.left.cy = P1.at<double>(1, 2);
    s.left.width = w;
    s.left.height = h;
    s.baseline_m = -P2.at<double>(0, 3) / P2.at<double>(0, 0);
    s.disparity_offset_px = P2.at<double>(0, 2) - P1.at<double>(0, 2);
    s.description = "raw pair (M1 D1 M2 D2 R T), rectified by OpenCV, from " + c.where_all();
  } else if (c.has("P1") && c.has("P2")) {
    const cv::Mat P1 = c.matrix("P1", 3, 4), P2 = c.matrix("P2", 3, 4);
    if (std::abs(P2.at<double>(1, 3)) > std::abs(P2.at<double>(0, 3)))
      throw io::IoError(c.where("P2"), "is a vertical rig (P2 translates along y): not supported");
    s.left.fx = P1.at<double>(0, 0);
    s.left.fy = P1.at<double>(1, 1);
    s.left.cx = P1.at<double>(0, 2);
    s.left.cy = P1.at<double>(1, 2);
    s.baseline_m = P2.at<double>(0, 0) > 0 ? -P2.at<double>(0, 3) / P2.at<double>(0, 0) * unit : 0;
    s.disparity_offset_px = P2.at<double>(0, 2) - P1.at<double>(0, 2);
    s.description = "rectified pair (P1, P2) from " + c.where_all();
  } else if (c.has("Q")) {
    const cv::Mat Q = c.matrix("Q", 4, 4);
    s.left.fx = s.left.fy = Q.at<double>(2, 3);
    s.left.cx = -Q.at<double>(0, 3);
    s.left.cy = -Q.at<double>(1, 3);
    // Q(3, 2) = -1 / T_x = 1 / B; Q(3, 3) = (cx - cx') / T_x.
    s.baseline_m = Q.at<double>(3, 2) > 0 ? unit / Q.at<double>(3, 2) : 0;
    s.disparity_offset_px = Q.at<double>(3, 3) / Q.at<double>(3, 2);
    s.description = "rectified pair (Q) from " + c.where_all();
  } else {
    s.left.fx = c.number("fx");
    s.left.fy = c.has("fy") ? c.number("fy") : s.left.fx;
    s.left.cx = c.number("cx");
    s.left.cy = c.number("cy");
    s.baseline_m = c.has("baseline_m") ? c.number("baseline_m") : c.number("baseline") * unit;
    s.disparity_offset_px = c.has("doffs") ? c.number("doffs") : 0.0;
    s.description = "rectified pair (fx, cx, cy, baseline) from " + c.where_all();
  }
  if (!s.rectify) {
    if (c.has("image_width") || c.has("width") || image_size) {
      const auto [w, h] = size_from(c, image_size);
      s.left.width = w;
      s.left.height = h;
    }
  }
  check_camera(files.front(), s);
  s.left.baseline_m = s.baseline_m;
  return s;
}

StereoCalibration calibration_from_camera(const io::CameraInfo& camera, const fs::path& where) {
  if (!camera.baseline_m || !(*camera.baseline_m > 0))
    throw io::IoError(where,
                      "has right images but no depth, and no stereo calibration: add "
                      "baseline_m to the camera file (rectified images) or a stereo.yml "
                      "(see docs/formats.md: stereo calibration)");
  StereoCalibration s;
  s.left = camera;
  s.baseline_m = *camera.baseline_m;
  s.description = "rectified pair (camera file with baseline_m) at " + where.string();
  return s;
}

std::vector<fs::path> find_calibration_files(const fs::path& root) {
  for (const char* name : {"stereo.yml", "stereo.yaml", "stereo.xml", "stereo.json"})
    if (fs::exists(root / name)) return {root / name};
  if (fs::exists(root / "intrinsics.yml") && fs::exists(root / "extrinsics.yml"))
    return {root / "intrinsics.yml", root / "extrinsics.yml"};
  return {};
}

}  // namespace semsuper::stereo

namespace semsuper::stereo {

StereoDataset open_stereo_dataset(const std::filesystem::path& root, io::DatasetOptions options,
                                  const std::vector<std::filesystem::path>& calibration_files,
                                  ImageState state) {
  auto files = calibration_files.empty() ? find_calibration_files(root) : calibration_files;
  if (files.empty()) {
    auto dataset = io::Dataset::open(root, options);
    if (!dataset.has_right_images())
      throw io::IoError(root, "has no right images (right/<frame>.png) for stereo depth");
    fs::path camera_file = options.camera_file;
    if (camera_file.empty()) camera_file = root / "camera.json";
    auto calibration = calibration_from_camera(dataset.camera(), camera_file);
    return {std::move(dataset), std::move(calibration)};
  }
  // The image size, for calibration files that do not state it: the first frame's.
  const auto probe = io::Dataset::open(root, [&] {
    auto o = options;
    o.camera = io::CameraInfo{1, 1, 0, 0, 1, 1};  // size checks happen only on load
    return o;
  }());
  if (!probe.has_right_images())
    throw io::IoError(root, "has no right images (right/<frame>.png) for stereo depth");
  const io::ImageF first = io::read_image(probe.rgb_file(0));
  auto calibration = read_stereo_calibration(files, state, std::pair{first.width, first.height});
  options.camera = calibration.left;
  auto dataset = io::Dataset::open(root, options);
  return {std::move(dataset), std::move(calibration)};
}

}  // namespace semsuper::stereo
