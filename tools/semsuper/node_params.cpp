#include "node_params.h"

#include "cli.h"
#include "param_options.h"
#include "semsuper/stereo/stereo_params.h"
#include "semsuper/tool/tool_params.h"

namespace semsuper::tools {

void apply_node_parameters(const std::map<std::string, std::string>& ros,
                           tracker::TrackerParams& tracker, tool::ToolFilterParams& tool,
                           stereo::SgbmParams& sgbm) {
  if (ros.count("method"))
    throw cli::UsageError(
        "ROS parameter ~method: the method is --method (ROS parameters set "
        "tracker parameters)");
  for (const auto& [key, value] : ros) {
    if (apply_ros_parameter(tool::tool_filter_table(), key, value, tool) ||
        apply_ros_parameter(stereo::sgbm_param_table(), key, value, sgbm))
      continue;
    try {
      tracker::set_param(tracker, key, value);
    } catch (const std::invalid_argument& e) {
      throw cli::UsageError("ROS parameter ~" + key + ": " + e.what());
    }
  }
  if (const auto why = tracker.validate(); !why.empty())
    throw cli::UsageError("ROS parameters: " + why);
  if (const auto why = tool.validate(); !why.empty())
    throw cli::UsageError("ROS parameters: tool: " + why);
  if (const auto why = sgbm.validate(); !why.empty())
    throw cli::UsageError("ROS parameters: stereo: " + why);
}

}  // namespace semsuper::tools
