// The tool tables (tool_params.h). Option names, value names, help and defaults are those the
// hand-written options had; the defaults come from the structs.
#include "semsuper/tool/tool_params.h"

namespace semsuper::tool {

namespace p = io::param;

namespace {

// tool.bias_joints: a comma-separated list of joint names, "none" for none.
p::Entry<ToolFilterParams> bias_joints() {
  p::Entry<ToolFilterParams> e;
  e.key = "tool.bias_joints";
  e.type = "text";
  e.help =
      "tool tracking: estimate a constant bias of these revolute joints' readings in the "
      "filter (e.g. roll,wrist for the synthetic grasper)";
  e.get = [](const ToolFilterParams& s) {
    std::string out;
    for (const auto& j : s.bias_joints) out += (out.empty() ? "" : ",") + j;
    return out.empty() ? std::string("none") : out;
  };
  e.set = [key = e.key](ToolFilterParams& s, std::string_view v) {
    s.bias_joints.clear();
    if (v == "none") return;
    std::string item;
    for (std::size_t k = 0; k <= v.size(); ++k)
      if (k == v.size() || v[k] == ',') {
        if (item.empty()) throw std::invalid_argument(key + ": an empty joint name");
        s.bias_joints.push_back(item);
        item.clear();
      } else {
        item += v[k];
      }
  };
  return p::with_option(std::move(e), "tool-biases", "JOINT,...|none");
}

}  // namespace

const p::Table<ToolFilterParams>& tool_filter_table() {
  using S = ToolFilterParams;
  static const p::Table<ToolFilterParams> t{
      "tool",
      {
          p::with_option(
              p::number("tool.particles", &S::particles,
                        "tool tracking (datasets with kinematics/): particles", {1, 1000000}),
              "tool-particles", "N"),
          p::with_option(
              p::number("tool.seed", &S::seed, "tool tracking: the particle filter's random seed"),
              "tool-seed", "N"),
          p::with_option(p::boolean("tool.use_depth", &S::use_depth,
                                    "tool tracking: the depth term of the likelihood"),
                         "tool-depth"),
          bias_joints(),
      }};
  return t;
}

const p::Table<ToolMaskOptions>& tool_mask_table() {
  using S = ToolMaskOptions;
  static const p::Table<ToolMaskOptions> t{
      "tool",
      {
          p::with_option(
              p::choice("tool.mask", &S::mode,
                        {{"auto", ToolMask::automatic},
                         {"segmentation", ToolMask::segmentation},
                         {"silhouette", ToolMask::silhouette},
                         {"both", ToolMask::both}},
                        "tool tracking: what the tissue tracker excludes as the tool: the tool "
                        "classes of the segmentation, the filtered tool's silhouette (grown by "
                        "--tool-mask-dilate), or both (silhouette and both need kinematics/; "
                        "frames without readings use the segmentation); auto: the "
                        "segmentation, or the silhouette on frames that have no segmentation"),
              "tool-mask"),
          p::with_option(p::number("tool.mask_dilate_px", &S::dilate_px,
                                   "the silhouette as a tool mask: grow it by PX", {0, 100, "px"}),
                         "tool-mask-dilate", "PX"),
      }};
  return t;
}

}  // namespace semsuper::tool
