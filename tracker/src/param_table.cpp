// The table of every tracker parameter (params.h: param_entries, set_param, get_param).
#include <algorithm>
#include <charconv>
#include <cmath>
#include <functional>
#include <stdexcept>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "semsuper/io/param_table.h"
#include "semsuper/tracker/params.h"

namespace semsuper::tracker {

namespace {

// The entries, their parsing and their errors are io's (param_table.h), shared with the tool's,
// the stereo matcher's and the dataset's tables.
using Entry = io::param::Entry<TrackerParams>;
using io::param::boolean;
using io::param::choice;
using io::param::integer;
using io::param::number;
using io::param::number_text;
using io::param::parse_number;

const std::vector<Entry>& table() {
  using S = SolverParams;
  using F = FusionParams;
  using G = GraphParams;
  using M = SemanticParams;
  using P = TrackerParams;
  using R = RenderParams;
  using W = FlowParams;
  static const std::vector<Entry> t = {
      number("scene_scale", &P::scene_scale,
             "lengths (*_m) are for tissue at 5-20 cm, times this (0: auto from the first "
             "frame's median depth; 1: as written)"),
      number("min_depth_m", &P::min_depth_m, "depths below are missing"),
      number("max_depth_m", &P::max_depth_m, "depths above are missing"),
      integer("border_px", &P::border_px, "image border band treated as invalid"),
      number("max_depth_jump_m", &P::max_depth_jump_m, "no normal across depth edges"),
      integer("normal_radius_px", &P::normal_radius_px,
              "normals from the 8 neighbours this many pixels away (paper: 1)"),
      integer("bilateral_radius_px", &P::bilateral_radius_px,
              "bilateral depth smoothing radius (0: off)"),
      number("bilateral_sigma_space_px", &P::bilateral_sigma_space_px, "bilateral: space sigma"),
      number("bilateral_sigma_range_m", &P::bilateral_sigma_range_m, "bilateral: depth sigma"),
      boolean("exclude_tool", &P::exclude_tool, "pixels of tool-role classes are not tissue"),
      boolean("fuse", &P::fuse, "fuse frames into the model"),
      number("solver.max_iterations", &P::solver, &S::max_iterations,
             "LM iterations per frame; Gauss-Newton, the default, takes --steps"),
      number("solver.initial_damping", &P::solver, &S::initial_damping,
             "Marquardt mu relative to diag(J^T J)"),
      number("solver.damping_factor", &P::solver, &S::damping_factor, "mu change on reject/accept"),
      number("solver.max_rejections", &P::solver, &S::max_rejections,
             "rejected LM trials in a row that end a frame's iterations"),
      number("solver.min_relative_decrease", &P::solver, &S::min_relative_decrease,
             "stop when the cost falls by less"),
      number("solver.min_correspondences", &P::solver, &S::min_correspondences,
             "fewer: the frame is reported, the model kept"),
      number("solver.max_correspondences", &P::solver, &S::max_correspondences,
             "ICP rows per iteration (surfels strided)"),
      number("solver.icp_weight", &P::solver, &S::icp_weight, "point-to-plane ICP (0: off)"),
      number("solver.arap_weight", &P::solver, &S::arap_weight, "as-rigid-as-possible (0: off)"),
      number("solver.face_weight", &P::solver, &S::face_weight, "face-area term (0: off)"),
      number("solver.rot_weight", &P::solver, &S::rot_weight, "quaternion normalisation (0: off)"),
      boolean("solver.unit_rotations", &P::solver, &S::unit_rotations,
              "scale each trial's quaternions to unit length (the warp uses q/|q|)"),
      number("solver.icp_max_distance_m", &P::solver, &S::icp_max_distance_m,
             "reject correspondences farther"),
      number("solver.icp_max_normal_angle_rad", &P::solver, &S::icp_max_normal_angle_rad,
             "reject when normals differ more"),
      boolean("solver.global_transform", &P::solver, &S::global_transform,
              "solve for the global rigid transform beside the nodes (off: the nodes alone)"),
      choice("solver.optimiser", &P::solver, &S::optimiser,
             {{"lm", S::Optimiser::lm},
              {"adam", S::Optimiser::adam},
              {"gauss-newton", S::Optimiser::gauss_newton}},
             "Levenberg-Marquardt, Adam on the same gradients, or a fixed Gauss-Newton schedule"),
      choice("solver.accept", &P::solver, &S::accept,
             {{"all", S::Accept::all}, {"same-pairs", S::Accept::same_pairs}},
             "LM accept test over every pair found, or over the residuals both evaluations have"),
      number("solver.cg_tolerance", &P::solver, &S::cg_tolerance,
             "relative residual at which the step's conjugate gradients stop"),
      number("solver.cg_max_iterations", &P::solver, &S::cg_max_iterations,
             "conjugate-gradient iterations per step at most"),
      number("solver.coarse_cell_edges", &P::solver, &S::coarse_cell_edges,
             "CG preconditioner: nodes in cubes of this many edge lengths solved as rigid "
             "groups, added to Jacobi (0: Jacobi alone)"),
      choice("solver.linear", &P::solver, &S::linear,
             {{"cg-jacobi", S::Linear::cg_jacobi},
              {"cg-block-jacobi", S::Linear::cg_block_jacobi},
              {"cg-two-level", S::Linear::cg_two_level},
              {"direct", S::Linear::direct}},
             "the step's linear solve: CG with a Jacobi, 7x7 block-Jacobi or two-level "
             "preconditioner, or a sparse Cholesky factorisation"),
      number("solver.gn_iterations", &P::solver, &S::gn_iterations,
             "gauss-newton: steps per frame, one evaluation each (0: 4 with the flow term, "
             "5 without)"),
      number("solver.large_motion_iterations", &P::solver, &S::large_motion_iterations,
             "Gauss-Newton steps (at most) on a frame whose flow escalated to a dominant shift "
             "(large motion)"),
      number("solver.gn_min_step_m", &P::solver, &S::gn_min_step_m,
             "gauss-newton: stop when no node's translation step is larger (0: never)"),
      number("solver.warm_start", &P::solver, &S::warm_start,
             "with the flow term, start each frame from this share of the last frame's "
             "deformation (0: identity)"),
      number("solver.gn_max_growth", &P::solver, &S::gn_max_growth,
             "gauss-newton: a step raising the cost by more than this share is undone"),
      choice("solver.damping", &P::solver, &S::damping,
             {{"gain", S::Damping::gain}, {"fixed", S::Damping::fixed}},
             "LM damping update: by the gain ratio (Nielsen) or SuPer's fixed factor"),
      number("solver.adam_learning_rate", &P::solver, &S::adam_learning_rate, "Adam step size"),
      number("fusion.merge_distance_m", &P::fusion, &F::merge_distance_m, "merge radius"),
      number("fusion.merge_normal_angle_rad", &P::fusion, &F::merge_normal_angle_rad,
             "merge normal angle"),
      number("fusion.confidence_cap", &P::fusion, &F::confidence_cap, "surfel confidence cap"),
      boolean("fusion.keep_colour", &P::fusion, &F::keep_colour,
              "a surfel keeps the colour it was born with (else views are averaged in)"),
      number("fusion.stable_confidence", &P::fusion, &F::stable_confidence,
             "surfels at or above never expire"),
      number("fusion.unseen_frames_before_delete", &P::fusion, &F::unseen_frames_before_delete,
             "unstable surfels unseen this long are deleted"),
      number("fusion.max_surfels", &P::fusion, &F::max_surfels, "surfel count bound"),
      number("fusion.node_reach_factor", &P::fusion, &F::node_reach_factor,
             "new surfels farther than this x node radius from nodes are not added"),
      number("graph.target_edge_length_m", &P::graph, &G::target_edge_length_m,
             "mean ED edge length (0: fixed_step_px)"),
      number("graph.fixed_step_px", &P::graph, &G::fixed_step_px, "grid step in pixels"),
      number("graph.max_edge_stretch", &P::graph, &G::max_edge_stretch,
             "no edge longer than this x the median"),
      boolean("graph.grow", &P::graph, &G::grow,
              "new nodes for tissue no node reaches (first seen after frame 0)"),
      number("graph.max_nodes", &P::graph, &G::max_nodes, "graph growth stops at this many nodes"),
      boolean("graph.semantic_graph", &P::graph, &G::semantic_graph,
              "hard semantic skinning and class-restricted edges"),
      choice("semantic.icp", &P::semantic, &M::icp,
             {{"none", SemanticIcp::none},
              {"jsd", SemanticIcp::jsd},
              {"same_label", SemanticIcp::same_label}},
             "ICP pair weighting by the semantic scores"),
      number("semantic.jsd_scale", &P::semantic, &M::jsd_scale, "kappa of the JSD weight"),
      number("semantic.skinning_jsd_scale", &P::semantic, &M::skinning_jsd_scale,
             "kappa_s of the soft skinning factor exp(-kappa_s JSD) (paper: 1)"),
      number("semantic.graph_jsd_scale", &P::semantic, &M::graph_jsd_scale,
             "kappa_g: ARAP / face terms weighted by exp(-kappa_g JSD) of the nodes (0: off)"),
      boolean("semantic.soft_skinning", &P::semantic, &M::soft_skinning,
              "skinning weights times exp(-JSD)"),
      number("semantic.morph_weight", &P::semantic, &M::morph_weight, "morphing loss (0: off)"),
      number("semantic.morph_dead_zone_px2", &P::semantic, &M::morph_dead_zone_px2,
             "ignore morph offsets under this"),
      number("semantic.morph_max_behind_m", &P::semantic, &M::morph_max_behind_m,
             "no morph term this far behind the observation"),
      boolean("semantic.morph_soft_labels", &P::semantic, &M::morph_soft_labels,
              "weight morph terms by the soft labels"),
      number("semantic.morph_edge_offset_px", &P::semantic, &M::morph_edge_offset_px,
             "morph target past the boundary pixel"),
      number("semantic.morph_max_offset_px", &P::semantic, &M::morph_max_offset_px,
             "no morph term farther than this (mislabelled)"),
      number("semantic.max_morph_samples", &P::semantic, &M::max_morph_samples,
             "surfels sampled per evaluation"),
      boolean("semantic.same_label_fusion", &P::semantic, &M::same_label_fusion,
              "fuse only into surfels of the same label"),
      number("render.weight", &P::render, &R::weight, "render loss (SSIM, 0: off)"),
      number("render.sigma_px", &P::render, &R::sigma_px, "render loss: splat footprint"),
      number("render.depth_window_m", &P::render, &R::depth_window_m,
             "render loss: blend surfels this close to the nearest"),
      number("render.curvature", &P::render, &R::curvature,
             "render loss: curvature per squared pixel in the solver"),
      number("render.max_rows", &P::render, &R::max_rows, "render loss: solver rows (strided)"),
      number("flow.weight", &P::flow, &W::weight, "optical-flow correspondence term (0: off)"),
      choice("flow.method", &P::flow, &W::method,
             {{"dis", FlowParams::Method::dis}, {"farneback", FlowParams::Method::farneback}},
             "dense flow: OpenCV DIS or Farneback"),
      choice("flow.preset", &P::flow, &W::preset,
             {{"ultrafast", FlowParams::Preset::ultrafast},
              {"fast", FlowParams::Preset::fast},
              {"medium", FlowParams::Preset::medium}},
             "DIS preset"),
      number("flow.finest_scale", &P::flow, &W::finest_scale,
             "DIS: finest pyramid level matched (0 full, 1 half, 2 quarter; -1 nearest 320 px)"),
      number("flow.refine_iterations", &P::flow, &W::refine_iterations,
             "DIS: variational refinement iterations per level (-1: the preset's)"),
      number("flow.patch_stride", &P::flow, &W::patch_stride,
             "DIS: pixels between matched patches (0: the preset's)"),
      choice("flow.source", &P::flow, &W::source,
             {{"model", FlowParams::Source::model}, {"frame", FlowParams::Source::frame}},
             "flow from the model rendered in its last pose, or from the previous frame"),
      number("flow.render_subsample", &P::flow, &W::render_subsample,
             "flow.source model: render the model at 1/N of the frame's size (0: at DIS's "
             "finest level, 2^finest_scale; 1: full size, discs)"),
      number("flow.consistency_px", &P::flow, &W::consistency_px,
             "forward-backward check threshold"),
      number("flow.huber_px", &P::flow, &W::huber_px, "flow residuals beyond this are robust"),
      number("flow.max_depth_gap_rel", &P::flow, &W::max_depth_gap_rel,
             "visible in the previous frame: depth within this fraction"),
      number("flow.max_samples", &P::flow, &W::max_samples, "surfels sampled per evaluation"),
      number("flow.class_shift_px", &P::flow, &W::class_shift_px,
             "a class region moved this far seeds the flow with its shift (0: off)"),
      number("flow.escalate_fail_share", &P::flow, &W::escalate_fail_share,
             "share of pixels failing the forward-backward check that reruns the flow seeded "
             "with the dominant shift (>= 1: never)"),
  };
  return t;
}

const Entry& find(std::string_view key) {
  for (const auto& e : table())
    if (e.key == key) return e;
  // The closest keys by shared suffix / prefix, so a typo gets a useful hint.
  std::string hint;
  const auto dot = key.rfind('.');
  const std::string_view leaf = dot == std::string_view::npos ? key : key.substr(dot + 1);
  for (const auto& e : table())
    if (e.key.find(std::string(leaf.substr(0, std::min<std::size_t>(leaf.size(), 4)))) !=
        std::string::npos)
      hint += (hint.empty() ? "" : ", ") + e.key;
  throw std::invalid_argument("unknown parameter '" + std::string(key) + "'" +
                              (hint.empty()
                                   ? std::string(" (semsuper track --help-params lists them)")
                                   : " (did you mean " + hint + "?)"));
}

}  // namespace

const std::vector<ParamEntry>& param_entries() {
  static const std::vector<ParamEntry> entries = [] {
    std::vector<ParamEntry> out;
    for (const auto& e : table()) out.push_back({e.key, e.type, e.help});
    return out;
  }();
  return entries;
}

void set_param(TrackerParams& params, std::string_view key, std::string_view value) {
  find(key).set(params, value);
}

std::string get_param(const TrackerParams& params, std::string_view key) {
  return find(key).get(params);
}

std::string params_json(const TrackerParams& params, std::string_view method) {
  nlohmann::ordered_json out = nlohmann::ordered_json::object();
  if (!method.empty()) out["method"] = std::string(method);
  for (const auto& e : table()) {
    const auto dot = e.key.find('.');
    auto& slot =
        dot == std::string::npos ? out[e.key] : out[e.key.substr(0, dot)][e.key.substr(dot + 1)];
    const std::string v = e.get(params);
    // Numbers and booleans as their text (the shortest that reads back exactly), names quoted.
    slot = e.type.find('|') != std::string::npos ? nlohmann::ordered_json(v)
                                                 : nlohmann::ordered_json::parse(v);
  }
  return out.dump(2) + "\n";
}

const std::vector<ParamAlias>& param_aliases() {
  // The named options of `semsuper track`, `bench` and `demo` that set one parameter each
  // (composite switches such as --morph or --flow are the commands' own).
  static const std::vector<ParamAlias> aliases = [] {
    std::vector<ParamAlias> a = {
        {"iterations", "solver.max_iterations", "N"},
        {"steps", "solver.gn_iterations", "N"},
        {"max-correspondences", "solver.max_correspondences", "N"},
        {"arap", "solver.arap_weight", "W"},
        {"face", "solver.face_weight", "W"},
        {"rot", "solver.rot_weight", "W"},
        {"optimiser", "solver.optimiser", ""},
        {"edge-mm", "graph.target_edge_length_m", "MM", 1000.0, "mm"},
        {"bilateral-px", "bilateral_radius_px", "R"},
        {"jsd-scale", "semantic.jsd_scale", "K"},
        {"soft-skinning", "semantic.soft_skinning", ""},
        {"same-label-fusion", "semantic.same_label_fusion", ""},
        {"morph-soft-labels", "semantic.morph_soft_labels", ""},
        {"morph-edge-offset", "semantic.morph_edge_offset_px", "PX"},
        {"morph-max-offset", "semantic.morph_max_offset_px", "PX"},
        {"morph-dead-zone", "semantic.morph_dead_zone_px2", "PX2"},
        {"morph-max-behind-mm", "semantic.morph_max_behind_m", "MM", 1000.0, "mm"},
    };
    for (auto& alias : a) {
      const auto& type = find(alias.key).type;
      if (type == "boolean")
        alias.value_name = "on|off";
      else if (type.find('|') != std::string::npos)
        alias.value_name = type;
    }
    return a;
  }();
  return aliases;
}

std::string alias_value(const ParamAlias& alias, const TrackerParams& params) {
  const std::string v = get_param(params, alias.key);
  const auto& type = find(alias.key).type;
  if (type == "boolean") return v == "true" ? "on" : "off";
  if (alias.scale == 1.0) return v;
  // Nine digits: the float parameters' own precision, without the float's binary tail.
  char buf[64];
  const auto r = std::to_chars(buf, buf + sizeof buf, parse_number(alias.key, v) * alias.scale,
                               std::chars_format::general, 9);
  return std::string(buf, r.ptr);
}

void set_alias(TrackerParams& params, const ParamAlias& alias, std::string_view value) {
  try {
    if (alias.scale == 1.0) return set_param(params, alias.key, value);
    double d = 0;
    const auto r = std::from_chars(value.data(), value.data() + value.size(), d);
    if (r.ec != std::errc() || r.ptr != value.data() + value.size() || !std::isfinite(d))
      throw std::invalid_argument("'" + std::string(value) + "' is not a number");
    set_param(params, alias.key, number_text(d / alias.scale));
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument("--" + alias.option + ": " + e.what());
  }
}

}  // namespace semsuper::tracker
