// The bridge's one reading of a sensor_msgs/CameraInfo (bag and live node alike).
#pragma once
#include <sensor_msgs/CameraInfo.h>

#include <algorithm>

#include "semsuper/rosio/bag_file.h"

namespace semsuper::rosio {

inline CameraInfoData camera_info_data(const sensor_msgs::CameraInfo& p) {
  CameraInfoData c;
  c.width = p.width;
  c.height = p.height;
  c.distortion_model = p.distortion_model;
  c.D = p.D;
  std::copy(p.K.begin(), p.K.end(), c.K);
  std::copy(p.R.begin(), p.R.end(), c.R);
  std::copy(p.P.begin(), p.P.end(), c.P);
  return c;
}

}  // namespace semsuper::rosio
