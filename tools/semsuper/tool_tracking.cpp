// The tool half's options, generated from its tables (tracker/tool, tool_params.h).
#include "tool_tracking.h"

#include "param_options.h"
#include "semsuper/tool/tool_params.h"

namespace semsuper::tools {

std::vector<cli::Option> tool_options() {
  return options_of(tool::tool_filter_table());
}

std::vector<cli::Option> tool_mask_options() {
  return options_of(tool::tool_mask_table());
}

ToolMaskOptions tool_mask_from(const cli::Args& args) {
  ToolMaskOptions o;
  apply_options(tool::tool_mask_table(), args, o);
  return o;
}

tool::ToolFilterParams tool_params_from(const cli::Args& args) {
  tool::ToolFilterParams p;
  apply_options(tool::tool_filter_table(), args, p);
  if (const auto why = p.validate(); !why.empty()) throw cli::UsageError("--tool-*: " + why);
  return p;
}

}  // namespace semsuper::tools
