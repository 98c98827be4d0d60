// Stereo-depth options shared by `semsuper depth`, `track`, `check` and the ROS node: the
// matcher's from its table (tracker/stereo, stereo_params.h), --calibration by hand (a path).
#include "stereo_options.h"

#include <sstream>

#include "param_options.h"
#include "semsuper/stereo/stereo_params.h"

namespace semsuper::tools {

std::vector<cli::Option> stereo_options() {
  std::vector<cli::Option> options = {
      {"calibration", "FILE[,FILE]",
       "stereo calibration (OpenCV YAML/XML/JSON: M1 D1 M2 D2 R T, P1 P2, Q, or fx cx cy baseline)",
       "DATA/stereo.yml, else the camera file's baseline_m"}};
  for (auto& o : options_of(stereo::image_state_table())) options.push_back(o);
  for (auto& o : options_of(stereo::sgbm_param_table())) options.push_back(o);
  return options;
}

stereo::SgbmParams sgbm_params_from(const cli::Args& args) {
  stereo::SgbmParams p;
  apply_options(stereo::sgbm_param_table(), args, p);
  if (const auto problem = p.validate(); !problem.empty()) throw cli::UsageError(problem);
  return p;
}

stereo::ImageState image_state_from(const cli::Args& args) {
  auto state = stereo::ImageState::automatic;
  apply_options(stereo::image_state_table(), args, state);
  return state;
}

std::vector<std::filesystem::path> calibration_files_from(const cli::Args& args) {
  std::vector<std::filesystem::path> files;
  if (const auto v = args.get("calibration")) {
    std::stringstream s(*v);
    std::string part;
    while (std::getline(s, part, ','))
      if (!part.empty()) files.emplace_back(part);
    if (files.empty()) throw cli::UsageError("--calibration needs a file");
  }
  return files;
}

}  // namespace semsuper::tools
