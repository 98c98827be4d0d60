// Between io's and the tracker's types: camera files and class tables to the tracker's
// intrinsics, palette and exclusion masks; the model to and from PLY point clouds.
#pragma once
#include <cstdint>
#include <span>
#include <vector>

#include "semsuper/io/camera_file.h"
#include "semsuper/io/dataset.h"
#include "semsuper/io/ply.h"
#include "semsuper/tracker/camera.h"
#include "semsuper/tracker/splat_renderer.h"
#include "semsuper/tracker/surfel_map.h"

namespace semsuper::pipeline {

/// Per class of `classes`: true for tool-role classes (Tracker::exclude_classes).
std::vector<bool> tool_classes(const io::ClassTable& classes);
/// The surfels as a PLY point cloud (position, normal, colour, radius, confidence, and with
/// semantics label and per-class scores).
io::PointCloud to_cloud(const tracker::SurfelArrays& surfels, std::uint32_t class_count = 0);
/// The inverse, for rendering a saved model (scores from the cloud's, else one-hot labels).
/// Throws std::runtime_error when the cloud lacks normals or radii.
tracker::SurfelArrays from_cloud(const io::PointCloud& cloud);
/// The renderer's class colours of a class table (black lifted to dark grey).
tracker::Palette palette_of(const io::ClassTable& classes);
/// The tracker's intrinsics of a camera file's camera.
tracker::CameraIntrinsics intrinsics_of(const io::CameraInfo& camera);

}  // namespace semsuper::pipeline
