// What a run reads frames from, opened the way `semsuper track` opens it: a dataset folder
// (native or Python-SuPer layout) with its depth maps, or with depth by stereo matching on the
// fly, and its kinematics for the tool stage. (A ROS 1 bag: tools/semsuper/bag_input.cpp, built
// with SEMSUPER_ROS; it gives the same RunInput.)
#pragma once
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "semsuper/io/dataset.h"
#include "semsuper/io/frame_source.h"
#include "semsuper/stereo/stereo.h"
#include "semsuper/tool/tool_run.h"

namespace semsuper::pipeline {

struct RunInput {
  io::FrameSource source;                 ///< a folder's load() reads from `owner`
  std::optional<tool::ToolRun> tool_run;  ///< when the input has kinematics
  std::string name;                       ///< the folder or bag, for reports
  std::string stereo;                     ///< depth from stereo: the calibration's description
  /// A folder's dataset and stereo matcher (a bag's source holds its recording itself).
  std::shared_ptr<void> owner;
  const io::Dataset* dataset = nullptr;  ///< a folder's dataset (in `owner`); null for a bag
};

struct FolderOptions {
  io::DatasetOptions dataset;
  /// "auto": the depth maps, else stereo when the folder has right images; "dataset": the depth
  /// maps; "stereo": always stereo matching.
  std::string depth_mode = "auto";
  stereo::SgbmParams sgbm;
  std::vector<std::filesystem::path> calibration_files;  ///< empty: the folder's stereo.yml
  stereo::ImageState images = stereo::ImageState::automatic;
  tool::ToolFilterParams tool;
};

/// A dataset folder as `track` (and `check`) reads it. Throws io::IoError naming the folder or
/// file: no depth and no right images, right images without a stereo calibration, a bad
/// calibration or kinematics file, and every dataset error; UsageError for a bad depth_mode or
/// a tool bias joint the model lacks.
RunInput open_folder(const std::filesystem::path& root, const FolderOptions& options);

}  // namespace semsuper::pipeline
