// Private: OpenCV rectification maps behind StereoCalibration::Maps.
#pragma once
#include <opencv2/core.hpp>

#include "semsuper/stereo/stereo.h"

namespace semsuper::stereo {

struct StereoCalibration::Maps {
  cv::Mat left_x, left_y, right_x, right_y;  ///< CV_32FC1, rectified pixel -> raw pixel
};

}  // namespace semsuper::stereo
