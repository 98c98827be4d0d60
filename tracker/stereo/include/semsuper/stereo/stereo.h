// Depth from rectified stereo (`semsuper depth`, and `semsuper track` on stereo-only datasets):
// a calibration reader, OpenCV's semi-global block matching with a left-right consistency
// check, speckle filtering and optional hole filling, and disparity -> metric depth.
//
// Calibration files (OpenCV FileStorage: YAML, XML or JSON; several files are merged, so the
// `intrinsics.yml` + `extrinsics.yml` pair that OpenCV's stereo_calib sample writes works):
//   raw pair      M1, M2 (3x3), D1, D2 (distortion, optional = none), R (3x3 or Rodrigues 3x1),
//                 T (3x1): the images are rectified by OpenCV (stereoRectify, alpha 0) first.
//                 Image size from image_width / image_height (or width / height), else from the
//                 images.
//   rectified     P1, P2 (3x4 projections of the rectified pair), or Q (4x4 reprojection);
//   simple        fx, cx, cy (fy = fx unless given) and baseline (or baseline_m).
// Units: pixels for intrinsics; T, P2's translation, Q and `baseline` in metres unless the file
// says `translation_unit: mm` (or cm, m). `baseline_m` is always metres. The right camera must
// sit to the right of the left one (OpenCV: T_x < 0); vertical rigs are not supported.
#pragma once
#include <cstdint>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "semsuper/io/camera_file.h"
#include "semsuper/io/dataset.h"
#include "semsuper/io/image_io.h"

namespace semsuper::stereo {

/// Whether images still need rectifying. `automatic`: raw when the file has M1/M2/R/T,
/// rectified when it has only P1/P2, Q or fx/cx/cy/baseline.
enum class ImageState { automatic, raw, rectified };

struct StereoCalibration {
  io::CameraInfo left;  ///< the rectified left camera (what tracking uses), baseline_m set
  double baseline_m = 0;
  /// cx of the rectified right camera minus the left's: depth = fx B / (d + offset).
  double disparity_offset_px = 0;
  bool rectify = false;     ///< the images are raw: both are remapped before matching
  std::string description;  ///< one line: which form, from which files
  struct Maps;
  std::shared_ptr<const Maps> maps;  ///< rectification maps (rectify only)
};

/// Reads and merges `files`. `image_size`: the images' (width, height) when the file may not
/// say it. Throws io::IoError naming the file and the problem (missing key, wrong matrix size,
/// non-positive focal length or baseline, vertical rig, unknown unit).
StereoCalibration read_stereo_calibration(
    const std::vector<std::filesystem::path>& files, ImageState state = ImageState::automatic,
    std::optional<std::pair<std::uint32_t, std::uint32_t>> image_size = std::nullopt);

/// A rectified pair described by a camera file with baseline_m. Throws io::IoError (`where`
/// named) when the camera has no positive baseline.
StereoCalibration calibration_from_camera(const io::CameraInfo& camera,
                                          const std::filesystem::path& where);

/// The dataset's calibration files: stereo.{yml,yaml,xml,json}, else intrinsics.yml +
/// extrinsics.yml; empty when there are none.
std::vector<std::filesystem::path> find_calibration_files(const std::filesystem::path& root);

/// cv::StereoSGBM's parameters (defaults for 640x480 endoscopic images, where tissue at
/// 3-20 cm with a ~5 mm baseline gives disparities of about 20-130 px) and the post-processing.
struct SgbmParams {
  int min_disparity = 0;
  int num_disparities = 128;  ///< search range, a positive multiple of 16
  int block_size = 5;         ///< odd, 1..11 for SGBM
  int p1 = 0;                 ///< smoothness penalties; 0 = 8 * 3 * block^2
  int p2 = 0;                 ///< 0 = 32 * 3 * block^2
  int uniqueness_ratio = 10;  ///< percent margin of the best cost over the second best
  int pre_filter_cap = 63;
  int speckle_window = 100;  ///< pixels; speckles (disparity islands) smaller than this go; 0 off
  int speckle_range = 2;     ///< px: disparity change within one island
  /// 3way (default: on Middlebury Aloe as accurate as 5-path sgbm and 2.7x faster), sgbm
  /// (5 paths), hh (8 paths, much more memory)
  std::string mode = "3way";
  bool lr_check = true;  ///< right-referenced match and consistency check
  float lr_max_diff_px = 1.0f;
  int fill_holes_px = 0;     ///< fill row gaps up to this width with the farther side; 0 off
  double min_depth_m = 0.0;  ///< depth outside [min, max] is invalid (0 = no limit)
  double max_depth_m = 0.0;

  /// Empty when valid, else what is wrong.
  std::string validate() const;
};

struct DisparityStats {
  std::size_t pixels = 0, valid = 0;
  std::size_t sgbm_invalid = 0;  ///< no match, not unique, or in a speckle
  std::size_t lr_rejected = 0;   ///< failed the left-right check
  std::size_t filled = 0;        ///< filled holes
  double match_ms = 0;           ///< wall clock of the matching (both directions)
};

class StereoDepth {
 public:
  StereoDepth(StereoCalibration calibration, SgbmParams params);
  const StereoCalibration& calibration() const { return calibration_; }
  const SgbmParams& params() const { return params_; }

  /// Left-referenced disparity in pixels of a rectified pair, 0 = invalid. Images: 1 or 3
  /// channels in [0, 1], same size. Throws std::invalid_argument on mismatched sizes.
  std::vector<float> disparity(const io::ImageF& left, const io::ImageF& right,
                               DisparityStats* stats = nullptr) const;
  /// depth = fx B / (d + offset) where d > 0 and the depth is within the limits; 0 elsewhere.
  std::vector<float> depth_from_disparity(const std::vector<float>& disparity) const;

  /// Rectifies the frame when the pair is raw (rgb, right, probabilities and labels, mask), then
  /// fills depth_m; pixels of tool-role classes and masked pixels get no depth. Returns the
  /// disparity. Throws io::IoError (`where`) when the frame has no right image.
  std::vector<float> process(io::Frame& frame, const io::ClassTable& classes,
                             const std::filesystem::path& where,
                             DisparityStats* stats = nullptr) const;

 private:
  StereoCalibration calibration_;
  SgbmParams params_;
};

/// Disparity quality against a ground truth (0 = unknown in either), e.g. Middlebury's.
struct DisparityScore {
  std::size_t ground_truth = 0;  ///< pixels with known ground truth
  std::size_t scored = 0;        ///< of those, pixels with an estimate
  double density = 0;            ///< scored / ground_truth
  double end_point_error = 0;    ///< mean |d - gt| over scored pixels
  double bad_3px = 0;            ///< fraction of scored pixels with |d - gt| > 3
  double bad_1px = 0;
};
DisparityScore score_disparity(const std::vector<float>& disparity,
                               const std::vector<float>& ground_truth);

}  // namespace semsuper::stereo

namespace semsuper::stereo {

/// A dataset whose depth comes from its stereo pairs.
struct StereoDataset {
  io::Dataset dataset;  ///< opened with the rectified left camera
  StereoCalibration calibration;
};

/// Opens `root` for stereo depth: the calibration from `calibration_files` (empty: the
/// dataset's own, see find_calibration_files; none: the camera file's baseline_m), the dataset
/// opened with the rectified left camera. Throws io::IoError.
StereoDataset open_stereo_dataset(const std::filesystem::path& root, io::DatasetOptions options,
                                  const std::vector<std::filesystem::path>& calibration_files = {},
                                  ImageState state = ImageState::automatic);

}  // namespace semsuper::stereo
