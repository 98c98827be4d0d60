// The tool half's options on the command line (the stage itself: tracker/tool, tool_run.h).
#pragma once
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "cli.h"
#include "semsuper/io/dataset.h"
#include "semsuper/tool/tool_run.h"
#include "semsuper/tracker/surfel_map.h"

namespace semsuper::tools {

using tool::exclude_tool;
using tool::tool_run_for;
using tool::ToolMask;
using tool::ToolMaskOptions;
using tool::ToolRun;

/// --tool-mask, --tool-mask-dilate (track only).
std::vector<cli::Option> tool_mask_options();
ToolMaskOptions tool_mask_from(const cli::Args& args);
/// --tool-particles, --tool-seed, --tool-depth.
std::vector<cli::Option> tool_options();
tool::ToolFilterParams tool_params_from(const cli::Args& args);

}  // namespace semsuper::tools
