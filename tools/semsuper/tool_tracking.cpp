#include "tool_tracking.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace semsuper::tools {

std::vector<cli::Option> tool_options() {
  return {{"tool-particles", "N", "tool tracking (datasets with kinematics/): particles", "300"},
          {"tool-seed", "N", "tool tracking: the particle filter's random seed", "1"},
          {"tool-depth", "on|off", "tool tracking: the depth term of the likelihood", "on"},
          {"tool-biases", "JOINT,...|none",
           "tool tracking: estimate a constant bias of these revolute joints' readings in the "
           "filter (e.g. roll,wrist for the synthetic grasper)",
           "none"}};
}

std::vector<cli::Option> tool_mask_options() {
  return {{"tool-mask", "auto|segmentation|silhouette|both",
           "tool tracking: what the tissue tracker excludes as the tool: the tool classes of the "
           "segmentation, the filtered tool's silhouette (grown by --tool-mask-dilate), or both "
           "(silhouette and both need kinematics/; frames without readings use the segmentation); "
           "auto: the segmentation, or the silhouette on frames that have no segmentation",
           "auto"},
          {"tool-mask-dilate", "PX", "the silhouette as a tool mask: grow it by PX", "4"}};
}

ToolMaskOptions tool_mask_from(const cli::Args& args) {
  ToolMaskOptions o;
  const auto mode = args.get_or("tool-mask", "auto");
  if (mode == "auto")
    o.mode = ToolMask::automatic;
  else if (mode == "segmentation")
    o.mode = ToolMask::segmentation;
  else if (mode == "silhouette")
    o.mode = ToolMask::silhouette;
  else if (mode == "both")
    o.mode = ToolMask::both;
  else
    throw cli::UsageError("--tool-mask takes auto, segmentation, silhouette or both, not '" + mode +
                          "'");
  o.dilate_px = args.get_double("tool-mask-dilate", o.dilate_px);
  if (!(o.dilate_px >= 0 && o.dilate_px <= 100))
    throw cli::UsageError("--tool-mask-dilate must be in 0..100 px");
  return o;
}

tool::ToolFilterParams tool_params_from(const cli::Args& args) {
  tool::ToolFilterParams p;
  p.particles = static_cast<int>(args.get_int("tool-particles", p.particles));
  p.seed = static_cast<std::uint64_t>(args.get_int("tool-seed", static_cast<long long>(p.seed)));
  const auto depth = args.get_or("tool-depth", "on");
  if (depth != "on" && depth != "off") throw cli::UsageError("--tool-depth takes on or off");
  p.use_depth = depth == "on";
  const auto biases = args.get_or("tool-biases", "none");
  if (biases != "none") {
    std::string item;
    for (std::size_t k = 0; k <= biases.size(); ++k)
      if (k == biases.size() || biases[k] == ',') {
        if (item.empty()) throw cli::UsageError("--tool-biases: an empty joint name");
        p.bias_joints.push_back(item);
        item.clear();
      } else {
        item += biases[k];
      }
  }
  if (const auto why = p.validate(); !why.empty()) throw cli::UsageError("--tool-*: " + why);
  return p;
}

}  // namespace semsuper::tools
