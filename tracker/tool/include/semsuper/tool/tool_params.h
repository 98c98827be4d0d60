// The tool half's parameters as tables (io/param_table.h): the options of `semsuper track`,
// `tools` and `check` (--tool-particles, ..., --tool-mask), the ROS node's private parameters
// (~tool/particles, ...) and their help lines are generated from them.
#pragma once
#include "semsuper/io/param_table.h"
#include "semsuper/tool/particle_filter.h"
#include "semsuper/tool/tool_run.h"

namespace semsuper::tool {

/// The ToolFilterParams that are options, by key "tool.FIELD": particles, seed, use_depth,
/// bias_joints ("roll,wrist"; "none": no biases). ToolFilterParams::validate checks them together.
const io::param::Table<ToolFilterParams>& tool_filter_table();
/// What `track` excludes as the tool: tool.mask (auto|segmentation|silhouette|both) and
/// tool.mask_dilate_px. Options of `track` only (the ROS node excludes by ToolMaskOptions{}).
const io::param::Table<ToolMaskOptions>& tool_mask_table();

}  // namespace semsuper::tool
