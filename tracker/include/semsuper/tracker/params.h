// Every tracker parameter, with units in the names and the defaults used by `semsuper track`.
#pragma once
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

namespace semsuper::tracker {

/// The solver's parameters and energy weights (REFERENCE.md sections 4-5). The Gauss-Newton /
/// LM formulation needs its own weights (the paper's lambda_m = 10, lambda_s = 1, lambda_r = 10
/// are for its SGD): these were tuned on the synthetic presets.
struct SolverParams {
  std::uint32_t max_iterations = 10;  ///< LM iterations per frame (SuPer: 10)
  double initial_damping = 1e-3;      ///< Marquardt mu, relative to diag(J^T J)
  double damping_factor = 7.5;        ///< fixed: mu *= factor on reject, /= on accept (SuPer)
  /// How mu changes: "gain" (Nielsen: by the ratio of actual to predicted decrease, doubling
  /// steps on reject; fewer rejected steps) or "fixed" (SuPer's factor).
  enum class Damping { gain, fixed } damping = Damping::gain;
  double min_relative_decrease = 1e-4;     ///< stop when the cost falls by less than this
  std::uint32_t max_rejections = 5;        ///< rejected trials in a row that end a frame
  std::uint32_t min_correspondences = 50;  ///< fewer: the frame is reported, the model kept
  /// ICP rows per iteration (surfels are strided). 20000 rather than 30000: as accurate over
  /// three draws of each preset and a third less ICP work (docs/results.md, "Tuning values").
  std::uint32_t max_correspondences = 20000;
  double icp_weight = 1.0;
  double arap_weight = 10.0;                 ///< as-rigid-as-possible between graph neighbours
  double face_weight = 1.0;                  ///< (A - A0) / sqrt(A0) per graph triangle
  double rot_weight = 1.0;                   ///< (1 - q.q) per node
  double icp_max_distance_m = 0.0025;        ///< reject correspondences farther than this
  double icp_max_normal_angle_rad = 0.7854;  ///< reject when the normals differ by more (45 deg)
  /// Each trial's quaternions are scaled to unit length. The warp rotates by q/|q|, so this
  /// changes no data term or ARAP residual, only the rotation term, whose linear model misses
  /// the |dq|^2 a rotation step adds to |q|: without it LM rejected good steps for that growth
  /// alone (docs/performance.md, "Unit rotations").
  bool unit_rotations = true;
  /// Solve for the global rigid transform T_g beside the nodes. The nodes alone can express
  /// any rigid motion (ARAP does not see one), so T_g makes the normal equations singular but
  /// for the damping.
  bool global_transform = true;
  /// lm: Levenberg-Marquardt, every trial re-evaluated and accepted when the cost falls (the
  /// re-associated pairs make that test noisy); gauss_newton: a fixed number of damped steps
  /// (SurfelWarp, DynamicFusion), one evaluation each, a step undone only when the cost grows
  /// by more than gn_max_growth. Gauss-Newton is the default since trials keep unit
  /// quaternions (unit_rotations): as accurate as LM over three draws of each preset at 6
  /// evaluations a frame instead of ~15 (docs/performance.md); `lm` is SuPer's solver.
  enum class Optimiser { lm, adam, gauss_newton } optimiser = Optimiser::gauss_newton;
  /// LM accepts a trial when the cost falls: over every pair each evaluation found (all), or
  /// over the residuals both evaluations have (same_pairs: pairs entering or leaving at the
  /// association thresholds do not decide).
  enum class Accept { all, same_pairs } accept = Accept::all;
  /// Gauss-Newton steps a frame (at most); 0: by the terms (gauss_newton_steps): 4 with the
  /// flow term, whose warm start begins each frame near its motion, 5 without (from identity).
  std::uint32_t gn_iterations = 0;
  /// Gauss-Newton steps (at most) on a frame whose flow escalated to a dominant shift (large
  /// motion, docs/flow.md): the shift seeds the solve, the steps pull the non-rigid rest in.
  std::uint32_t large_motion_iterations = 10;
  /// gauss_newton stops early when no translation step (T_g, nodes) exceeds this (a length,
  /// scaled with the scene; 0: always gn_iterations steps).
  double gn_min_step_m = 0.0;
  /// The step's linear solve (preconditioned conjugate gradients): relative residual
  /// tolerance and iteration cap. A damped step needs descent, not exactness; but at 1e-4 the
  /// paper's SuPer row tracked worse (docs/performance.md, "CG tolerance").
  double cg_tolerance = 1e-5;
  std::uint32_t cg_max_iterations = 200;
  /// Two-level preconditioner: graph nodes grouped in cubes of this many mean edge lengths move
  /// as rigid bodies in a coarse solve added to block-Jacobi (0: Jacobi alone). Halves the CG
  /// iterations on lab (84 -> 41 a solve) at equal accuracy (docs/performance.md).
  double coarse_cell_edges = 6.0;
  /// The step's linear solve (NormalEquations::set_linear_solver): CG preconditioned by Jacobi,
  /// by the 7x7 diagonal blocks, or two-level (block-Jacobi plus the coarse solve above: Jacobi
  /// alone at coarse_cell_edges 0); or direct, a sparse Cholesky factorisation (no
  /// iterations, exact, ~8x slower on lab). Compared in docs/performance.md ("The step's
  /// linear solve").
  enum class Linear {
    cg_jacobi,
    cg_block_jacobi,
    cg_two_level,
    direct
  } linear = Linear::cg_two_level;
  double gn_max_growth = 0.5;  ///< relative
  /// With the flow term on, a frame's solve starts from this share of the last frame's
  /// deformation (its T_g and node steps again, rotations by that share of their angle) instead
  /// of from identity (0). Tissue moves smoothly, so five steps from there end nearer: at 0.5,
  /// three draws of each preset 1.37 -> 1.29 px (lab), 2.86 -> 2.75, 2.38 -> 2.30; at 1
  /// (constant velocity) lab diverged. Without flow the start's motion along the surface is
  /// seen by no term and stays: SuPer's lab 3.92 -> 5.17 px, so it is not used there
  /// (docs/performance.md).
  double warm_start = 0.5;
  double adam_learning_rate = 2e-4;  ///< adam mode (the paper used SGD on autograd)
};

struct FusionParams {
  double merge_distance_m = 0.003;         ///< SurfelWarp: 3 mm
  double merge_normal_angle_rad = 0.6435;  ///< cos 0.8 (SurfelWarp)
  double confidence_cap = 2400.0;          ///< SurfelWarp
  double stable_confidence = 10.0;         ///< surfels at or above never expire
  std::uint32_t unseen_frames_before_delete = 30;
  std::uint32_t max_surfels = 2'000'000;
  double node_reach_factor = 3.0;  ///< no node within factor x node radius: not added
  /// A surfel keeps the colour it was born with instead of averaging every later view in: the
  /// flow term's model rendering then shows drift instead of absorbing it (docs/flow.md).
  bool keep_colour = true;
};

struct GraphParams {
  double target_edge_length_m = 0.005;  ///< paper: about 5 mm; 0 = use fixed_step_px
  std::uint32_t fixed_step_px = 0;      ///< grid step in pixels when non-zero
  double max_edge_stretch = 2.5;        ///< no edge when the 3-D length exceeds this x the median
  /// Hard semantic skinning (the paper's NoSoftLabel variant): nodes take the class of their
  /// pixel, surfels skin only to nodes of their own class, and edges join only nodes of one
  /// class. Needs per-pixel labels in the frames.
  bool semantic_graph = false;
  /// New nodes for tissue no node reaches (first seen after frame 0), up to max_nodes.
  bool grow = true;
  std::uint32_t max_nodes = 4096;
};

/// How the semantic scores weight an ICP pair (REFERENCE.md section 4); the values are the
/// icp_terms kernel's semantic_mode.
enum class SemanticIcp : std::uint32_t {
  none = 0,        ///< rho = 1 (SuPer)
  jsd = 1,         ///< rho = exp(-kappa JSD(s_i || s_o)) (Semantic-SuPer)
  same_label = 2,  ///< pairs whose labels differ are rejected (NoSoftLabel)
};

/// The semantic terms of Semantic-SuPer (REFERENCE.md sections 2-4). All off: SuPer.
struct SemanticParams {
  SemanticIcp icp = SemanticIcp::none;  ///< ICP weighting by the semantic scores
  double jsd_scale = 1.0;  ///< kappa (Python-SuPer ships 0.1, which makes rho almost 1)
  /// Soft semantic skinning: skinning weights times exp(-JSD(surfel, node)), renormalised.
  bool soft_skinning = false;
  /// kappa_s of the soft skinning factor exp(-kappa_s JSD(s_i || s_j)) (the paper: 1, which
  /// leaves a node of another class half its weight; docs/method.md "Why kappa = 10").
  double skinning_jsd_scale = 1.0;
  /// kappa_g: graph regulariser edges weighted by exp(-kappa_g JSD) of their nodes' scores
  /// (0: off, every edge 1 as in the paper; docs/method.md "Semantic terms").
  double graph_jsd_scale = 0.0;
  /// Morphing loss weight (0: off). Residuals are pixel offsets converted to metres at the
  /// surfel's depth, so 1 weighs a pixel like ICP weighs the same lateral distance.
  double morph_weight = 0.0;
  double morph_dead_zone_px2 = 0.0;  ///< Python-SuPer ignores offsets under 15 px^2
  /// A surfel farther than this behind the observed surface at its pixel is occluded by another
  /// layer, not misregistered: no morph term (docs/method.md "Semantic terms").
  double morph_max_behind_m = 0.001;
  /// Weight each morph term by s_i(y) (1 - s_o(y)) (the soft labels of Semantic-SuPer).
  bool morph_soft_labels = false;
  /// The morph target lies this far beyond the boundary pixel's centre (0.5: on the region's
  /// edge; 0: the pixel centre, which pulls correctly placed surfels by up to a pixel).
  double morph_edge_offset_px = 0.5;
  /// A surfel farther than this from its class region is mislabelled (a misclassified blob
  /// made it), not misregistered: no morph term. The morph loss's ICP-style rejection.
  double morph_max_offset_px = 5.0;
  std::uint32_t max_morph_samples = 30000;  ///< surfels sampled (strided) per evaluation
  /// Fusion merges a measurement only into a surfel of the same label (docs/method.md).
  bool same_label_fusion = false;
  bool any() const { return icp != SemanticIcp::none || soft_skinning || morph_weight > 0; }
};

/// The render loss (paper eq. 5, render_loss.h): SSIM between the input image and a
/// differentiable splat rendering of the warped model. Off by default.
struct RenderParams {
  double weight = 0.0;            ///< 0: off
  float sigma_px = 0.7f;          ///< a surfel's contribution footprint
  float depth_window_m = 0.003f;  ///< blend surfels this close to the nearest at a pixel
  /// Gauss-Newton curvature per squared pixel along the gradient (how it was chosen:
  /// docs/results.md "Tuning values").
  double curvature = 0.1;
  std::uint32_t max_rows = 30000;  ///< surfels (strided) that give the solver a row
};

/// The optical-flow correspondence term (beyond the paper, like Python-SuPer's latest version):
/// dense flow from the previous frame's image to this one moves each surfel's previous
/// projection to a 2-D target, and a robust residual (pixels x z / f, metres like the morph
/// term) pulls the surfel's projection there. It sees the tangential motion that point-to-plane
/// ICP cannot. On in the semantic-super preset (kPresetFlowWeight), off in the paper's others.
struct FlowParams {
  double weight = 0.0;  ///< 0: off
  enum class Method { dis, farneback } method = Method::dis;
  enum class Preset { ultrafast, fast, medium } preset = Preset::fast;  ///< DIS only
  /// DIS: the finest pyramid level it matches on (0: the full image, 1: half, 2: a quarter);
  /// -1: the level nearest 320 px wide (640x480: 1, 1280x1024: 2). Half of a 640 px image with
  /// `fast` tracks as `medium` does and far better than `fast`'s own quarter, at ~2.5x its time
  /// (docs/flow.md).
  int finest_scale = -1;
  /// DIS: variational refinement iterations at each level (-1: the preset's, 5 for `fast`).
  int refine_iterations = -1;
  /// DIS: pixels between the patches it matches (0: the preset's, 4 for `fast`).
  std::uint32_t patch_stride = 0;
  /// Flow from the model splat-rendered in its last pose (its fused colours; a drifted model
  /// is pulled back), or from the previous frame's image (errors add up over frames); measured
  /// in docs/results.md.
  enum class Source { model, frame } source = Source::model;
  /// flow.source model: the model is rendered at 1/N of the frame's width and height and each
  /// rendered pixel stands for N x N; 0: N = 2^finest_scale, the level DIS matches at (2 at 640
  /// px, 4 at 1280). At N = 1 the surfels are splatted as discs; at N > 1 their centres are
  /// binned and the front layer averaged (point_splat: a box filter, as DIS's pyramid filters a
  /// full-size image; discs at half size aliased and tracked lab 0.07 px worse, docs/flow.md).
  std::uint32_t render_subsample = 0;
  /// Forward-backward check: |f(p) + b(p + f(p))| above this (pixels) gives no target.
  float consistency_px = 1.0f;
  /// Residuals beyond this many pixels are down-weighted (Huber, by IRLS weights); 6 rather
  /// than 2 lets a model that lags in fast motion be pulled back (docs/flow.md).
  float huber_px = 6.0f;
  /// A surfel is visible in the previous frame when its depth is within this fraction of the
  /// previous depth at its previous pixel (scale-free: relative).
  float max_depth_gap_rel = 0.02f;
  std::uint32_t max_samples = 8000;  ///< surfels (strided) that give 2 rows each
  /// A class region that moved at least this far (pixels; phase correlation at ~160 px width)
  /// seeds the flow with its shift, where that matches the images better; 0: off.
  float class_shift_px = 4.0f;
  /// Large motion: when more than this share of the pixels the flow starts from (with depth, not
  /// excluded) fail the forward-backward check, the flow is computed again seeded with the
  /// whole image's dominant shift (phase correlation), kept unless clearly less consistent.
  /// DIS misses ~100 px on real texture; >= 1: never (docs/flow.md "Large motion").
  float escalate_fail_share = 0.35f;
};

/// Every length parameter (the *_m ones: depth range, ICP / merge / depth-jump thresholds, ED
/// edge length, morph and render depth windows) is given for tissue 5-20 cm away, where the
/// defaults were tuned, and multiplied by the scene scale s at the first frame with depth:
/// scene_scale 0 (auto) takes s = 1 for a median depth z in [0.05, 0.2] m (endoscopic scenes keep
/// the tuned values) and s = z / 0.1 outside (the tuned 10 cm scene scaled: a room at 1.5 m gets
/// 15x); a number > 0 is s itself (1: the lengths as written). Tracker::params() has the result.

struct TrackerParams {
  /// 0: auto from the first frame's median depth; else the factor for every length (see above).
  float scene_scale = 0.0f;
  float min_depth_m = 0.01f;
  float max_depth_m = 1.0f;
  std::uint32_t border_px = 4;      ///< image border band treated as invalid
  float max_depth_jump_m = 0.003f;  ///< no normal across depth edges (flying pixels)
  /// Normals from the 8 neighbours this many pixels away (paper: 1). Wider rings average the
  /// depth noise down but tracked lab worse (docs/method.md "Normals").
  std::uint32_t normal_radius_px = 1;
  /// Bilateral depth smoothing before points and normals (radius 0: off). Off by default: on
  /// the synthetic presets it helps short and large-motion sequences and hurts the long lab
  /// one (docs/results.md "Accuracy history").
  int bilateral_radius_px = 0;
  float bilateral_sigma_space_px = 1.5f;
  float bilateral_sigma_range_m = 0.0015f;
  bool exclude_tool = true;  ///< pixels of tool-role classes are not tissue
  SolverParams solver;
  FusionParams fusion;
  GraphParams graph;
  SemanticParams semantic;
  RenderParams render;
  FlowParams flow;
  bool fuse = true;

  /// Empty when valid, else one line naming the parameter.
  std::string validate() const;
};

inline constexpr float kTunedDepthMin = 0.05f, kTunedDepthMax = 0.2f, kReferenceDepth = 0.1f;
/// The scale auto picks for a median depth.
float auto_scene_scale(float median_depth_m);
/// `params` with every length multiplied by s, the rotation weight by s^2 and the flow weight by s
/// (scene_scale set to s).
TrackerParams scaled_to_scene(const TrackerParams& params, float s);

/// The paper's methods by name (Tables I-II): "super" (SuPer: ICP rho = 1, distance skinning,
/// no morph), "nosoftlabel" (hard semantic skinning and graph, ICP only between pairs of one
/// label, morph), "semantic-super" (soft semantic skinning, JSD-weighted ICP, morph). Throws
/// std::invalid_argument for other names.
TrackerParams method_preset(std::string_view name);
/// The names method_preset knows, in the order of the paper's tables.
std::vector<std::string> method_names();
/// Morph weight of the semantic presets (Python-SuPer's 0.1; docs/results.md "Tuning values").
inline constexpr double kPresetMorphWeight = 0.1;
/// kappa of semantic-super's three JSD factors (ICP pairs, skinning, graph edges). The paper's
/// exp(-JSD) (kappa 1) leaves a pair of disjoint classes half its weight, which in a
/// Gauss-Newton solve still couples a layer sliding over another (docs/method.md).
inline constexpr double kPresetJsdScale = 10.0;
/// Render-loss weight of `--render-loss on` (docs/results.md "Tuning values").
inline constexpr double kPresetRenderWeight = 0.3;
/// Flow-term weight of semantic-super and `--flow on` (docs/results.md "Tuning values").
inline constexpr double kPresetFlowWeight = 0.3;
/// Gauss-Newton steps a frame at solver.gn_iterations 0: kGaussNewtonSteps from identity (and
/// in solve_deformation, which does not know the terms), kGaussNewtonStepsWithFlow from the
/// flow term's warm start, which begins each frame near its motion (three draws of lab,
/// large-deformation and room as good with four as with five: docs/findings.md, 2026-12-24).
inline constexpr std::uint32_t kGaussNewtonSteps = 5, kGaussNewtonStepsWithFlow = 4;
/// solver.gn_iterations as the tracker runs it: the parameter, or at 0 by the terms.
std::uint32_t gauss_newton_steps(const TrackerParams& params);

}  // namespace semsuper::tracker

namespace semsuper::tracker {

/// Every TrackerParams field by a dotted name ("solver.arap_weight"), for configuration files,
/// `--set key=value`, and the effective configuration saved with every run.
struct ParamEntry {
  std::string key;
  std::string type;  ///< "number", "integer", "boolean" or "a|b|c" (a choice)
  std::string help;
};
const std::vector<ParamEntry>& param_entries();
/// Sets one parameter from text ("0.003", "true" / "on", "jsd"). Throws std::invalid_argument
/// naming the key: unknown keys (with the closest known ones), values of the wrong type.
void set_param(TrackerParams& params, std::string_view key, std::string_view value);
/// The parameter's value as text (numbers in their shortest exact form).
std::string get_param(const TrackerParams& params, std::string_view key);
/// All parameters as a nested JSON object ({"min_depth_m": .., "solver": {..}, ...}), which
/// set_param reads back to the same TrackerParams.
std::string params_json(const TrackerParams& params, std::string_view method = {});

/// A command-line option that sets one parameter (`--arap 5` sets solver.arap_weight), in
/// `unit`s: the option's value is the parameter's times `scale` (`--edge-mm 5`:
/// graph.target_edge_length_m = 0.005, scale 1000). The option's help and default come from the
/// parameter, so neither can drift from it.
struct ParamAlias {
  std::string option;      ///< without the dashes
  std::string key;         ///< dotted parameter key
  std::string value_name;  ///< "W", "N", "MM"; booleans "on|off", choices their names
  double scale = 1.0;
  std::string unit;  ///< of the option when scale != 1 ("mm")
};
const std::vector<ParamAlias>& param_aliases();
/// The option's value for `params` ("10", "on", "lm", "5" for 5 mm): its help default.
std::string alias_value(const ParamAlias& alias, const TrackerParams& params);
/// Sets the alias's parameter from the option's text. Throws std::invalid_argument naming the
/// option: a value that is not a number (scaled options) or does not suit the parameter.
void set_alias(TrackerParams& params, const ParamAlias& alias, std::string_view value);

}  // namespace semsuper::tracker
