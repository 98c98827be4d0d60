#include "segmentation_options.h"

#include <stdexcept>

namespace semsuper::tools {

std::vector<cli::Option> segmentation_options() {
  return {{"segmentation-model", "M.onnx",
           "segment every frame with this network (trained by `semsuper segment train`); its "
           "probabilities replace the dataset's semantics, classes mapped by name onto "
           "classes.json",
           ""},
          {"segmentation-backend", "cpu|opencl",
           "where OpenCV's DNN module runs the network (opencl: an OpenCL device OpenCV finds)",
           "cpu"}};
}

std::shared_ptr<SegmentationStage> segmentation_from(const cli::Args& args,
                                                     const io::ClassTable& classes) {
  const auto model = args.get("segmentation-model");
  const auto backend_name = args.get_or("segmentation-backend", "cpu");
  segmentation::Backend backend;
  try {
    backend = segmentation::backend_from_name(backend_name);
  } catch (const std::invalid_argument&) {
    throw cli::UsageError("--segmentation-backend takes cpu or opencl, not '" + backend_name + "'");
  }
  if (!model) {
    if (args.get("segmentation-backend"))
      throw cli::UsageError("--segmentation-backend needs --segmentation-model");
    return nullptr;
  }
  return std::make_shared<SegmentationStage>(*model, backend, classes);
}

}  // namespace semsuper::tools
