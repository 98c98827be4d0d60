#include "semsuper/pipeline/input.h"

#include "semsuper/io/error.h"

namespace semsuper::pipeline {

// A raw stereo dataset may have no camera file: its calibration gives one.
RunInput open_folder(const std::filesystem::path& root, const FolderOptions& options) {
  const auto& depth_mode = options.depth_mode;
  if (depth_mode != "auto" && depth_mode != "dataset" && depth_mode != "stereo")
    throw UsageError("depth takes auto, dataset or stereo, not '" + depth_mode + "'");
  struct Owner {
    std::optional<io::Dataset> plain;
    std::optional<stereo::StereoDataset> stereo_data;
    std::optional<stereo::StereoDepth> matcher;
  };
  auto owner = std::make_shared<Owner>();
  bool use_stereo = depth_mode == "stereo";
  if (!use_stereo) {
    try {
      owner->plain = io::Dataset::open(root, options.dataset);
    } catch (const io::IoError&) {
      if (depth_mode == "dataset" || stereo::find_calibration_files(root).empty()) throw;
    }
    const auto& plain = owner->plain;
    if (!plain || (!plain->has_depth() && plain->has_right_images() && depth_mode == "auto"))
      use_stereo = true;
    else if (!plain->has_depth())
      throw io::IoError(root, "has no depth maps and no right images for stereo depth");
  }
  RunInput in;
  if (use_stereo) {
    owner->plain.reset();
    owner->stereo_data = stereo::open_stereo_dataset(root, options.dataset,
                                                     options.calibration_files, options.images);
    owner->matcher.emplace(owner->stereo_data->calibration, options.sgbm);
    in.stereo = owner->stereo_data->calibration.description;
  }
  const io::Dataset& dataset = use_stereo ? owner->stereo_data->dataset : *owner->plain;
  // The tool half, when the dataset has kinematics (docs/tools.md).
  in.tool_run = tool::tool_run_for(dataset, options.tool);
  in.source = io::dataset_source(dataset);
  in.name = dataset.root().string();
  in.dataset = &dataset;
  if (use_stereo) {
    in.source.load = [&dataset, o = owner.get(), base = in.source.load](std::size_t i) {
      io::Frame f = base(i);
      o->matcher->process(f, dataset.classes(), dataset.rgb_file(i));
      return f;
    };
  }
  in.owner = owner;
  return in;
}

}  // namespace semsuper::pipeline
