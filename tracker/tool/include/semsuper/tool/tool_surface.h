// The tool's surface as points for drawing (`track --render`) and its silhouette as an image mask
// (the tissue exclusion mask of `track --tool-mask`): both from one pose of the tool, every joint
// frame in the camera frame (ToolPose::T_camera_joint).
#pragma once
#include <Eigen/Geometry>

#include <cstdint>
#include <vector>

#include "semsuper/io/camera_file.h"
#include "semsuper/tool/tool_model.h"

namespace semsuper::tool {

/// One disc of the sampled surface (camera frame).
struct SurfaceSample {
  Eigen::Vector3d position_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();  ///< unit, outward
  double radius_m = 0;                                ///< the disc's radius
};

struct SurfaceSampling {
  /// Distance between neighbouring samples on each primitive's surface (m); the discs' radius is
  /// 0.8 of it, so that they cover the surface without holes.
  double spacing_m = 0.0003;
  /// At most this many samples: a larger count raises the spacing to fit.
  std::size_t max_samples = 200000;
};

/// Every primitive's surface (cylinder sides and end caps, capsule sides and hemispheres, box
/// faces) sampled on a regular grid with outward normals, in the camera frame. The spacing used
/// is `sampling.spacing_m`, raised when the count would exceed `sampling.max_samples`.
std::vector<SurfaceSample> sample_tool_surface(const ToolModel& model,
                                               const std::vector<Eigen::Isometry3d>& T_camera_joint,
                                               const SurfaceSampling& sampling = {});

/// The tool's silhouette (rasterise_silhouette, particle_filter.h) grown by `dilate_px` pixels
/// (rounded; OpenCV's elliptical structuring element, a disc within a quarter pixel; 0: as it
/// is): 1 = tool. width * height of `camera`.
std::vector<std::uint8_t> tool_exclusion_mask(const ToolModel& model,
                                              const std::vector<Eigen::Isometry3d>& T_camera_joint,
                                              const io::CameraInfo& camera, double dilate_px);

}  // namespace semsuper::tool
