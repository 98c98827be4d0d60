#include "semsuper/tool/tool_run.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "semsuper/io/error.h"

namespace semsuper::tool {

ToolRun::ToolRun(Kinematics kinematics, const io::CameraInfo& camera,
                 const io::ClassTable& classes, const ToolFilterParams& params)
    : kinematics_(std::move(kinematics)),
      filter_(kinematics_.model, camera, params),
      camera_(camera) {
  for (const auto& c : classes.classes) {
    if (c.id >= tool_class_.size()) tool_class_.resize(c.id + 1u, false);
    tool_class_[c.id] = c.role == io::ClassRole::tool;
    if (tool_label_ < 0 && c.role == io::ClassRole::tool) tool_label_ = static_cast<int>(c.id);
  }
  track_ = tool_track_for(kinematics_.model, camera);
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
  ToolFilterUpdate u;
  if (mask.empty())
    u = filter_.update(q, kinematics_.T_camera_base, nullptr);
  else
    u = filter_.update(q, kinematics_.T_camera_base, mask, f.depth_m);
  ToolFrame out;
  out.frame = f.id;
  out.tool_pixels = mask.empty() ? -1 : std::count(mask.begin(), mask.end(), std::uint8_t{1});
  out.observed = u.observed;
  out.spread_mm = u.spread_mm;
  out.filter_ms = u.ms;
  out.filter_cpu_ms = u.cpu_ms;
  out.estimates["filtered"] = u.filtered;
  out.estimates["raw"] = u.raw;
  const auto& bias_joints = filter_.params().bias_joints;
  for (std::size_t b = 0; b < u.joint_bias_rad.size() && b < bias_joints.size(); ++b)
    out.joint_bias_rad[bias_joints[b]] = u.joint_bias_rad[b];
  track_.frames.push_back(std::move(out));
}

const ToolPose* ToolRun::filtered_pose(std::int64_t id) const {
  if (track_.frames.empty() || track_.frames.back().frame != id) return nullptr;
  const auto& e = track_.frames.back().estimates;
  const auto it = e.find("filtered");
  return it == e.end() ? nullptr : &it->second;
}

tracker::SurfelArrays ToolRun::surfels(std::int64_t id, std::uint32_t class_groups) const {
  tracker::SurfelArrays s;
  const auto* pose = filtered_pose(id);
  if (!pose) return s;
  // About 1.2 px between samples at the tip's depth: the discs close up there and nearer; the
  // shaft's far end, smaller on screen, is oversampled.
  SurfaceSampling sampling;
  const double z = std::max(pose->tip_camera_m.z(), 0.01);
  sampling.spacing_m = 1.2 * z / std::max(camera_.fx, 1.0);
  const auto samples = sample_tool_surface(kinematics_.model, pose->T_camera_joint, sampling);
  s.class_groups = std::min(class_groups, tracker::kMaxClassGroups);
  glm::vec4 score[tracker::kMaxClassGroups] = {glm::vec4(0), glm::vec4(0)};
  if (tool_label_ >= 0 && static_cast<std::uint32_t>(tool_label_) < 4 * s.class_groups)
    score[tool_label_ / 4][tool_label_ % 4] = 1.0f;
  for (const auto& q : samples) {
    if (q.position_m.z() <= 0) continue;
    s.positions.emplace_back(static_cast<float>(q.position_m.x()),
                             static_cast<float>(q.position_m.y()),
                             static_cast<float>(q.position_m.z()), static_cast<float>(q.radius_m));
    s.normals.emplace_back(static_cast<float>(q.normal.x()), static_cast<float>(q.normal.y()),
                           static_cast<float>(q.normal.z()), 1.0f);
    // Steel grey, lit from the tracking camera (the model view shows colours unshaded).
    const auto lit =
        static_cast<float>(0.35 + 0.65 * std::abs(q.normal.dot(q.position_m.normalized())));
    s.colours.emplace_back(0.62f * lit, 0.64f * lit, 0.68f * lit, 0.0f);
    s.node_ids.emplace_back(0u);
    s.weights.emplace_back(1.0f, 0.0f, 0.0f, 0.0f);
    for (std::uint32_t g = 0; g < s.class_groups; ++g) s.scores.push_back(score[g]);
  }
  return s;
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
                                    const ToolFilterParams& params) {
  auto k = read_dataset_kinematics(dataset.root());
  if (!k) return std::nullopt;
  const auto model_file = k->model_file;
  try {
    return std::optional<ToolRun>(std::in_place, std::move(*k), dataset.camera(), dataset.classes(),
                                  params);
  } catch (const std::invalid_argument& e) {  // a bias joint the model lacks
    throw UsageError(std::string("--tool-biases: ") + e.what() + " (" + model_file.string() +
                          ")");
  }
}

void exclude_tool(const ToolRun& run, const io::Frame& f, const ToolMaskOptions& options,
                  std::vector<std::uint8_t>& excluded, bool& by_class) {
  // auto: a frame without segmentation has only the rendered silhouette to keep the tool out.
  const bool segmented = !f.labels.empty() || !f.probabilities.empty();
  if (options.mode == ToolMask::segmentation || (options.mode == ToolMask::automatic && segmented))
    return;
  const auto* pose = run.filtered_pose(f.id);
  if (!pose) return;  // no readings here: the segmentation's
  const auto& cam = run.camera();
  double dilate_px = options.dilate_px;
  if (options.mode == ToolMask::automatic && !run.track().frames.empty()) {
    // Unobserved (no segmentation), the pose is the kinematics' with their error: the silhouette
    // grows by the filter's spread of the tip, projected at the tip's depth.
    const double z = pose->tip_camera_m.z();
    if (z > 0)
      dilate_px =
          std::min(100.0, dilate_px + cam.fx * run.track().frames.back().spread_mm * 1e-3 / z);
  }
  const auto sil =
      tool_exclusion_mask(run.kinematics().model, pose->T_camera_joint, cam, dilate_px);
  if (options.mode != ToolMask::both) {  // the silhouette instead of the tool classes
    by_class = false;
    excluded.clear();
    if (!f.mask.empty())
      for (const auto v : f.mask) excluded.push_back(v != 0);
  }
  if (excluded.empty()) excluded.assign(sil.size(), 0);
  for (std::size_t i = 0; i < excluded.size() && i < sil.size(); ++i) excluded[i] |= sil[i];
}

}  // namespace semsuper::tool
