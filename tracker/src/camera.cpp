#include "semsuper/tracker/camera.h"

#include <cmath>

namespace semsuper::tracker {

std::string CameraIntrinsics::validate() const {
  if (!(std::isfinite(fx) && std::isfinite(fy) && fx > 0 && fy > 0))
    return "focal lengths fx, fy must be positive and finite (got " + std::to_string(fx) + ", " +
           std::to_string(fy) + ")";
  if (!(std::isfinite(cx) && std::isfinite(cy))) return "principal point cx, cy must be finite";
  if (width == 0 || height == 0) return "image width and height must be positive";
  return {};
}

std::string DepthRange::validate() const {
  if (!(std::isfinite(min_depth_m) && std::isfinite(max_depth_m) && min_depth_m >= 0 &&
        max_depth_m > min_depth_m))
    return "depth range must satisfy 0 <= min_depth_m < max_depth_m (got " +
           std::to_string(min_depth_m) + ", " + std::to_string(max_depth_m) + ")";
  return {};
}

}  // namespace semsuper::tracker
