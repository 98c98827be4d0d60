#include "tool_tracking.h"

#include <algorithm>
#include <cstdio>

namespace semsuper::tools {

ToolRun::ToolRun(tool::Kinematics kinematics, const io::CameraInfo& camera,
                 const io::ClassTable& classes, const tool::ToolFilterParams& params)
    : kinematics_(std::move(kinematics)), filter_(kinematics_.model, camera, params) {
  for (const auto& c : classes.classes) {
    if (c.id >= tool_class_.size()) tool_class_.resize(c.id + 1u, false);
    tool_class_[c.id] = c.role == io::ClassRole::tool;
  }
  track_ = tool::tool_track_for(kinematics_.model, camera);
}

void ToolRun::add_readings(std::int64_t id, std::vector<double> values) {
  kinematics_.readings.frame_ids.push_back(id);
  kinematics_.readings.values.push_back(std::move(values));
}

void ToolRun::frame(const io::Frame& f) {
  const auto row = kinematics_.readings.row(f.id);
  if (row < 0) {
    if (skipped_++ == 0)
      std::fprintf(stderr,
                   "semsuper: frame %lld has no joint readings; the tool is not tracked "
                   "there\n",
                   static_cast<long long>(f.id));
    return;
  }
  std::vector<std::uint8_t> mask(f.labels.size(), 0);
  for (std::size_t i = 0; i < mask.size(); ++i)
    mask[i] = f.labels[i] < tool_class_.size() && tool_class_[f.labels[i]];
  const auto& q = kinematics_.readings.values[static_cast<std::size_t>(row)];
  tool::ToolFilterUpdate u;
  if (mask.empty())
    u = filter_.update(q, kinematics_.T_camera_base, nullptr);
  else
    u = filter_.update(q, kinematics_.T_camera_base, mask, f.depth_m);
  tool::ToolFrame out;
  out.frame = f.id;
  out.tool_pixels = mask.empty() ? -1 : std::count(mask.begin(), mask.end(), std::uint8_t{1});
  out.observed = u.observed;
  out.spread_mm = u.spread_mm;
  out.filter_ms = u.ms;
  out.filter_cpu_ms = u.cpu_ms;
  out.estimates["filtered"] = u.filtered;
  out.estimates["raw"] = u.raw;
  track_.frames.push_back(std::move(out));
}

std::string ToolRun::summary() const {
  std::vector<double> ms, cpu;
  std::size_t observed = 0;
  for (const auto& f : track_.frames) {
    ms.push_back(f.filter_ms);
    cpu.push_back(f.filter_cpu_ms);
    observed += f.observed;
  }
  std::sort(ms.begin(), ms.end());
  std::sort(cpu.begin(), cpu.end());
  char buf[240];
  std::snprintf(buf, sizeof buf,
                "%zu frames (%zu with the tool seen), %d particles, filter %.1f ms wall, %.1f ms "
                "CPU per frame (median)",
                track_.frames.size(), observed, filter_.params().particles,
                ms.empty() ? 0.0 : ms[ms.size() / 2], cpu.empty() ? 0.0 : cpu[cpu.size() / 2]);
  std::string s = buf;
  if (skipped_) s += ", " + std::to_string(skipped_) + " frames without readings";
  return s;
}

std::optional<ToolRun> tool_run_for(const io::Dataset& dataset,
                                    const tool::ToolFilterParams& params) {
  auto k = tool::read_dataset_kinematics(dataset.root());
  if (!k) return std::nullopt;
  return std::optional<ToolRun>(std::in_place, std::move(*k), dataset.camera(), dataset.classes(),
                                params);
}

std::vector<cli::Option> tool_options() {
  return {{"tool-particles", "N", "tool tracking (datasets with kinematics/): particles", "300"},
          {"tool-seed", "N", "tool tracking: the particle filter's random seed", "1"},
          {"tool-depth", "on|off", "tool tracking: the depth term of the likelihood", "on"}};
}

tool::ToolFilterParams tool_params_from(const cli::Args& args) {
  tool::ToolFilterParams p;
  p.particles = static_cast<int>(args.get_int("tool-particles", p.particles));
  p.seed = static_cast<std::uint64_t>(args.get_int("tool-seed", static_cast<long long>(p.seed)));
  const auto depth = args.get_or("tool-depth", "on");
  if (depth != "on" && depth != "off") throw cli::UsageError("--tool-depth takes on or off");
  p.use_depth = depth == "on";
  if (const auto why = p.validate(); !why.empty()) throw cli::UsageError("--tool-*: " + why);
  return p;
}

}  // namespace semsuper::tools
