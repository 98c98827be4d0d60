// Stereo-depth options shared by `semsuper depth` and `semsuper track` (for datasets with right
// images and no depth).
#pragma once
#include <filesystem>
#include <vector>

#include "cli.h"
#include "semsuper/stereo/stereo.h"

namespace semsuper::tools {

std::vector<cli::Option> stereo_options();
stereo::SgbmParams sgbm_params_from(const cli::Args& args);
stereo::ImageState image_state_from(const cli::Args& args);
/// --calibration FILE[,FILE...]; empty when not given.
std::vector<std::filesystem::path> calibration_files_from(const cli::Args& args);

}  // namespace semsuper::tools
