// What `semsuper track` reads frames from: a dataset folder (native or Python-SuPer layout,
// stereo depth on the fly) or a ROS 1 bag (with SEMSUPER_ROS; bag_input.cpp).
#pragma once
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "cli.h"
#include "semsuper/pipeline/input.h"
#include "semsuper/stereo/stereo.h"
#include "tool_tracking.h"
#include "tracking.h"

namespace semsuper::tools {

using TrackInput = pipeline::RunInput;

/// A dataset folder as track reads it (track and check): with depth maps, or by stereo matching
/// (`depth_mode` auto: when it has right images and no depth; stereo: always), its kinematics.
/// Throws io::IoError naming the folder or file: no depth and no right images, right images
/// without a stereo calibration, a bad calibration or kinematics file, and every dataset error.
TrackInput open_folder_input(const std::filesystem::path& root, const cli::Args& args,
                             const stereo::SgbmParams& sgbm, const std::string& depth_mode);

/// Whether `path` is a ROS 1 bag file (by its first bytes; no ROS needed).
bool is_bag_path(const std::filesystem::path& path);
/// Whether this build reads bags.
bool ros_support();

/// The bag options of track / check / convert (topics, time tolerance, classes, kinematics,
/// ground truth); empty without ROS support.
std::vector<cli::Option> bag_options();
/// `depth_mode`: auto (the depth topic, else stereo), dataset (the depth topic), stereo.
/// Throws io::IoError naming the bag (or, without ROS support, saying so).
TrackInput open_bag_input(const std::filesystem::path& bag, const cli::Args& args,
                          const stereo::SgbmParams& sgbm, const std::string& depth_mode);
/// `semsuper depth BAG`: the bag's frames (left, right; rectified on reading when the camera
/// infos say so) and the stereo calibration of its camera infos (which rectifies nothing more).
/// Throws io::IoError naming the bag: no right image topic, no baseline.
struct StereoBagInput {
  FrameSource source;  ///< keeps the bag open; no ground truth
  stereo::StereoCalibration calibration;
  bool rectified = false;  ///< the images are rectified on reading
};
StereoBagInput open_stereo_bag(const std::filesystem::path& bag, const cli::Args& args);
/// `semsuper check BAG` and `semsuper convert BAG --out DIR`.
int check_bag(const std::filesystem::path& bag, const cli::Args& args);
int convert_bag(const std::filesystem::path& bag, const cli::Args& args);

}  // namespace semsuper::tools
