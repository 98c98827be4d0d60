#include "semsuper/tracker/params.h"

#include <cmath>
#include <stdexcept>

namespace semsuper::tracker {

std::string TrackerParams::validate() const {
  auto positive = [](double v) { return std::isfinite(v) && v > 0; };
  if (!(min_depth_m >= 0 && max_depth_m > min_depth_m))
    return "depth range: need 0 <= min_depth_m < max_depth_m";
  if (solver.max_rejections < 1 || solver.max_rejections > 100)
    return "solver.max_rejections must be in 1..100";
  if (graph.max_nodes < 1 || graph.max_nodes > 65536) return "graph.max_nodes must be in 1..65536";
  if (normal_radius_px < 1 || normal_radius_px > 16) return "normal_radius_px must be in 1..16";
  if (solver.max_iterations < 1 || solver.max_iterations > 1000)
    return "solver.max_iterations must be in 1..1000";
  if (!(solver.cg_tolerance > 0 && solver.cg_tolerance < 1))
    return "solver.cg_tolerance must be in (0, 1)";
  if (solver.cg_max_iterations < 1 || solver.cg_max_iterations > 100000)
    return "solver.cg_max_iterations must be in 1..100000";
  if (!(solver.coarse_cell_edges >= 0 && solver.coarse_cell_edges <= 1000))
    return "solver.coarse_cell_edges must be in 0..1000";
  if (!(solver.warm_start >= 0 && solver.warm_start <= 1))
    return "solver.warm_start must be in 0..1";
  if (solver.gn_iterations > 1000)
    return "solver.gn_iterations must be 0 (by the terms) or 1..1000";
  if (solver.large_motion_iterations < 1 || solver.large_motion_iterations > 1000)
    return "solver.large_motion_iterations must be in 1..1000";
  if (!(solver.gn_min_step_m >= 0 && std::isfinite(solver.gn_min_step_m)))
    return "solver.gn_min_step_m must be finite and >= 0";
  if (!(solver.gn_max_growth >= 0 && std::isfinite(solver.gn_max_growth)))
    return "solver.gn_max_growth must be finite and >= 0";
  if (!positive(solver.damping_factor) || solver.damping_factor <= 1)
    return "solver.damping_factor must be > 1";
  if (!positive(solver.initial_damping)) return "solver.initial_damping must be positive";
  if (solver.max_correspondences < 100) return "solver.max_correspondences must be at least 100";
  for (double w : {solver.icp_weight, solver.arap_weight, solver.face_weight, solver.rot_weight})
    if (!(std::isfinite(w) && w >= 0)) return "solver weights must be finite and >= 0";
  if (!positive(solver.icp_max_distance_m)) return "solver.icp_max_distance_m must be positive";
  if (!(solver.icp_max_normal_angle_rad > 0 && solver.icp_max_normal_angle_rad <= 3.1416))
    return "solver.icp_max_normal_angle_rad must be in (0, pi]";
  if (!(std::isfinite(render.weight) && render.weight >= 0)) return "render.weight must be >= 0";
  if (!(render.sigma_px >= 0.2f && render.sigma_px <= 3.0f))
    return "render.sigma_px must be in [0.2, 3]";
  if (!positive(render.depth_window_m)) return "render.depth_window_m must be positive";
  if (!positive(render.curvature)) return "render.curvature must be positive";
  if (render.max_rows < 100) return "render.max_rows must be at least 100";
  if (!(std::isfinite(scene_scale) && scene_scale >= 0))
    return "scene_scale must be >= 0 (0: auto)";
  if (!(std::isfinite(flow.weight) && flow.weight >= 0)) return "flow.weight must be >= 0";
  if (!positive(flow.consistency_px)) return "flow.consistency_px must be positive";
  if (!positive(flow.huber_px)) return "flow.huber_px must be positive";
  if (!(flow.max_depth_gap_rel > 0 && flow.max_depth_gap_rel < 1))
    return "flow.max_depth_gap_rel must be in (0, 1)";
  if (flow.max_samples < 100) return "flow.max_samples must be at least 100";
  if (flow.finest_scale < -1 || flow.finest_scale > 4)
    return "flow.finest_scale must be -1 (the level nearest 320 px wide) or 0 to 4";
  if (flow.refine_iterations < -1 || flow.refine_iterations > 100)
    return "flow.refine_iterations must be -1 (the preset's) or 0 to 100";
  if (flow.patch_stride > 64) return "flow.patch_stride must be 0 (the preset's) to 64";
  if (flow.render_subsample > 16)
    return "flow.render_subsample must be 0 (DIS's finest level: 2^finest_scale) to 16";
  if (!positive(fusion.merge_distance_m)) return "fusion.merge_distance_m must be positive";
  if (!(fusion.merge_normal_angle_rad > 0 && fusion.merge_normal_angle_rad <= 3.1416))
    return "fusion.merge_normal_angle_rad must be in (0, pi]";
  if (!positive(fusion.confidence_cap)) return "fusion.confidence_cap must be positive";
  if (fusion.max_surfels < 1000) return "fusion.max_surfels must be at least 1000";
  if (!(graph.target_edge_length_m > 0 || graph.fixed_step_px > 0))
    return "graph: set target_edge_length_m > 0 or fixed_step_px > 0";
  if (!(std::isfinite(semantic.jsd_scale) && semantic.jsd_scale >= 0))
    return "semantic.jsd_scale must be finite and >= 0";
  if (!(std::isfinite(semantic.skinning_jsd_scale) && semantic.skinning_jsd_scale >= 0 &&
        semantic.skinning_jsd_scale <= 50))
    return "semantic.skinning_jsd_scale must be in [0, 50]";
  if (!(std::isfinite(semantic.graph_jsd_scale) && semantic.graph_jsd_scale >= 0 &&
        semantic.graph_jsd_scale <= 50))
    return "semantic.graph_jsd_scale must be in [0, 50]";
  if (!(std::isfinite(semantic.morph_weight) && semantic.morph_weight >= 0))
    return "semantic.morph_weight must be finite and >= 0";
  if (!(std::isfinite(semantic.morph_dead_zone_px2) && semantic.morph_dead_zone_px2 >= 0))
    return "semantic.morph_dead_zone_px2 must be finite and >= 0";
  if (!(std::isfinite(semantic.morph_max_behind_m) && semantic.morph_max_behind_m >= 0))
    return "semantic.morph_max_behind_m must be finite and >= 0";
  if (!(std::isfinite(semantic.morph_edge_offset_px) && semantic.morph_edge_offset_px >= 0 &&
        semantic.morph_edge_offset_px <= 1))
    return "semantic.morph_edge_offset_px must be in [0, 1]";
  if (!(semantic.morph_max_offset_px > 0 && semantic.morph_max_offset_px <= 1000))
    return "semantic.morph_max_offset_px must be in (0, 1000]";
  if (semantic.max_morph_samples < 100) return "semantic.max_morph_samples must be at least 100";
  return {};
}

float auto_scene_scale(float z) {
  // Outside the tuned range the scene is treated as the tuned scene (10 cm) scaled: the
  // clamped law z / 0.2 tracked worse (docs/flow.md).
  if (!(z > 0) || (z >= kTunedDepthMin && z <= kTunedDepthMax)) return 1.0f;
  return z / kReferenceDepth;
}

TrackerParams scaled_to_scene(const TrackerParams& params, float s) {
  TrackerParams p = params;
  p.scene_scale = s;
  const double d = s;
  p.min_depth_m *= s;
  p.max_depth_m *= s;
  p.max_depth_jump_m *= s;
  p.bilateral_sigma_range_m *= s;
  p.solver.icp_max_distance_m *= d;
  p.solver.gn_min_step_m *= d;
  p.fusion.merge_distance_m *= d;
  p.graph.target_edge_length_m *= d;
  p.semantic.morph_max_behind_m *= d;
  p.render.depth_window_m *= s;
  // Every residual is in metres (ICP, morph, flow, ARAP, face) but the quaternion
  // normalisation's, which has no unit: its weight follows the others' s^2.
  p.solver.rot_weight *= d * d;
  // Depth noise grows with z^2 (stereo, structured light, the synthetic sensor), a pixel's
  // footprint with z: against ICP, a flow target is worth s times more at s times the depth
  // (measured on the room preset: docs/flow.md).
  p.flow.weight *= d;
  return p;
}

std::uint32_t gauss_newton_steps(const TrackerParams& p) {
  if (p.solver.gn_iterations > 0) return p.solver.gn_iterations;
  return p.flow.weight > 0 ? kGaussNewtonStepsWithFlow : kGaussNewtonSteps;
}

TrackerParams method_preset(std::string_view name) {
  TrackerParams p;
  if (name == "super") return p;
  if (name == "nosoftlabel") {
    p.graph.semantic_graph = true;
    p.semantic.icp = SemanticIcp::same_label;
    p.semantic.morph_weight = kPresetMorphWeight;
    return p;
  }
  if (name == "semantic-super") {
    p.semantic.soft_skinning = true;
    p.semantic.icp = SemanticIcp::jsd;
    p.semantic.jsd_scale = kPresetJsdScale;
    p.semantic.skinning_jsd_scale = kPresetJsdScale;
    p.semantic.graph_jsd_scale = kPresetJsdScale;
    p.semantic.morph_weight = kPresetMorphWeight;
    p.semantic.morph_soft_labels = true;
    // Beyond the paper (its reference code's latest version): the flow term, on by measurement
    // (docs/flow.md); `--flow off` gives the paper's method.
    p.flow.weight = kPresetFlowWeight;
    return p;
  }
  throw std::invalid_argument("unknown method '" + std::string(name) +
                              "' (known: super, nosoftlabel, semantic-super)");
}

std::vector<std::string> method_names() {
  return {"super", "nosoftlabel", "semantic-super"};
}

}  // namespace semsuper::tracker
