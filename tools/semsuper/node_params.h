// The ROS node's private parameters (docs/ros.md): tracker parameters by their dotted keys,
// the tool filter's as tool.* and the stereo matcher's as stereo.* (~tool/particles,
// ~stereo/num_disparities), each table's own keys. Apart from the node (no ROS here), so that
// the unit tests reach it.
#pragma once
#include <map>
#include <string>

#include "semsuper/stereo/stereo.h"
#include "semsuper/tool/particle_filter.h"
#include "semsuper/tracker/params.h"

namespace semsuper::tools {

/// Applies `ros` (the node's private parameters, flattened: "stereo.block_size" -> "7") over
/// the command line's values: tool.* to `tool`, stereo.* to `sgbm`, the rest to `tracker`; then
/// validates each. Throws cli::UsageError "ROS parameter ~KEY: ..." naming the parameter, or
/// "ROS parameters: ..." for values that do not go together.
void apply_node_parameters(const std::map<std::string, std::string>& ros,
                           tracker::TrackerParams& tracker, tool::ToolFilterParams& tool,
                           stereo::SgbmParams& sgbm);

}  // namespace semsuper::tools
