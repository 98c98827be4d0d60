// Pinhole camera model shared by the tracker's kernels and their CPU references.
#pragma once
#include <cstdint>
#include <string>

namespace semsuper::tracker {

/// Pinhole intrinsics in pixels; pixel (u, v) has its centre at (u, v), x right, y down, z forward.
struct CameraIntrinsics {
  float fx = 0, fy = 0, cx = 0, cy = 0;
  std::uint32_t width = 0, height = 0;

  /// Empty when usable, else one line saying what is wrong.
  std::string validate() const;
};

/// Depths (metres) outside [min_depth_m, max_depth_m] are treated as missing.
struct DepthRange {
  float min_depth_m = 0.001f;
  float max_depth_m = 10.0f;
  std::string validate() const;
};

}  // namespace semsuper::tracker
