// The per-frame tracker (REFERENCE.md section 1). A frame reads one way: ingest (FrameInput) ->
// preprocess (points, normals; the terms' per-frame preparation) -> (frame 0) initialise the
// surfels and the ED graph, (later frames) solve for the deformation by LM over the energy terms
// (ICP, morph, render; tracker/src/terms/) and the graph regularisers -> commit it -> fuse the
// frame. Surfels and nodes live on the device between frames.
#pragma once
#include <glm/vec2.hpp>

#include <cstdint>
#include <map>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "semsuper/engine/context.h"
#include "semsuper/tracker/camera.h"
#include "semsuper/tracker/ed_graph.h"
#include "semsuper/tracker/params.h"
#include "semsuper/tracker/solver.h"
#include "semsuper/tracker/surfel_map.h"

namespace semsuper::tracker {

/// One frame's input, at the camera's size.
struct FrameInput {
  std::span<const float> depth_m;  ///< width * height, 0 = missing
  std::span<const float> rgb;      ///< width * height * 3, linear 0-1
  /// Optional: 1 = not tissue (a mask, a tool silhouette); pixels of excluded classes
  /// (Tracker::exclude_classes) are excluded besides.
  std::span<const std::uint8_t> excluded;
  std::span<const std::uint8_t> labels;  ///< optional: class per pixel
  /// Optional: per-pixel class probabilities, class_count planes of width * height (C x H x W).
  /// Without them but with labels, one-hot scores of class_count classes are used.
  std::span<const float> probabilities;
  std::uint32_t class_count = 0;  ///< classes of labels / probabilities (at most 8)
  /// false: the excluded classes (Tracker::exclude_classes) are not applied to this frame, the
  /// caller's `excluded` standing for the tool (`track --tool-mask silhouette`).
  bool class_exclusion = true;
};

enum class FrameStatus {
  initialised,
  tracked,
  too_few_correspondences,
  non_finite,
  no_valid_pixels
};
const char* status_name(FrameStatus s);

/// One energy term of a frame's solve, at the solution (FrameResult::terms).
struct TermReport {
  std::string name;         ///< the component's name ("icp", "morph", "render", "flow"), or
                            ///< a graph regulariser's ("arap", "face", "rotation"; weighted)
  double cost = 0;          ///< weighted cost
  std::uint32_t count = 0;  ///< residuals (ICP: correspondences; morph: surfels outside)
  bool active = false;      ///< the term ran this frame (its weight and inputs allowed it)
};

struct FrameResult {
  FrameStatus status = FrameStatus::tracked;
  /// Per energy term, in the solver's order, then the regularisers one by one: every term by its
  /// name. The regularisers' costs sum to regulariser_cost up to rounding.
  /// (The named fields below are the same figures, kept for readers of summary.json.)
  std::vector<TermReport> terms;
  std::uint32_t lm_iterations = 0;
  std::uint32_t evaluations =
      0;  ///< runs of the ICP (and morph) kernels: iterations + rejected steps + 1
  /// The energy where the frame's solve started (the warm start, solver.warm_start) and ended.
  double cost_before = 0, cost_after = 0;
  std::uint32_t correspondences = 0;
  std::size_t surfels = 0, nodes = 0;
  std::size_t surfels_added = 0, surfels_deleted = 0, surfels_merged = 0;
  std::uint32_t morph_residuals = 0;  ///< surfels outside their class region (last evaluation)
  double icp_cost = 0, morph_cost = 0, regulariser_cost = 0;  ///< at the solution
  double render_cost = 0;            ///< weight x render loss at the solution (0 when off)
  double flow_cost = 0;              ///< flow term at the solution (0 when off)
  std::uint32_t flow_residuals = 0;  ///< surfels with a flow target (last evaluation)
  std::uint32_t flow_pixels = 0;     ///< pixels with a consistent flow this frame
  float flow_class_shift_px = 0;     ///< largest class shift that seeded the flow (0: none)
  std::string flow_problem;          ///< why this frame had no flow (empty: it had)
  /// Which flow ran (FlowMap::used): "fast" (the configured preset), "escalated:global-shift"
  /// (large motion: rerun seeded with the dominant shift), "fast:no-global-shift",
  /// "fast:escalation-not-better"; empty: no flow this frame.
  std::string flow_used;
  /// Share of the flow's start pixels failing the forward-backward check with the configured
  /// flow (above flow.escalate_fail_share it escalated), and with the escalated one (0: not run).
  float flow_fb_fail_share = 0, flow_escalated_fail_share = 0;
  /// The escalation's dominant shift (pixels; 0, 0: none). An escalated frame's solve starts
  /// from the model moved by it (docs/flow.md "Large motion").
  float flow_global_shift_x = 0, flow_global_shift_y = 0;
  float flow_global_shift_px = 0;         ///< its length (0: none)
  std::map<std::string, double> wall_ms;  ///< host wall clock per stage
  std::map<std::string, double> gpu_ms;   ///< GPU timestamps per stage (summed over iterations)
  /// GPU time per kernel (summed over dispatches); only with SEMSUPER_PROFILE_KERNELS=1.
  std::map<std::string, double> kernel_gpu_ms;
  std::uint32_t dispatches = 0;
  /// Every LM trial (or Adam step) of the solve: damping, costs, pairs, accepted
  /// (`semsuper track --trace` prints it).
  std::vector<SolverTrial> trace;
};

class Tracker {
 public:
  Tracker(engine::Context& context, const CameraIntrinsics& camera, const TrackerParams& params);
  ~Tracker();
  Tracker(const Tracker&) = delete;
  Tracker& operator=(const Tracker&) = delete;

  FrameResult track(const FrameInput& frame);

  /// Surfels as they are now (downloaded).
  SurfelArrays snapshot() const;
  /// The stable id of every surfel, in snapshot() order (ascending; what bind() returns).
  std::vector<std::int64_t> surfel_ids() const;
  const EdGraph& graph() const;
  /// The parameters in use: scene_scale resolved (after the first frame with depth, when it
  /// was auto) and every length scaled by it.
  const TrackerParams& params() const;
  std::size_t frame_count() const;

  /// Pixels labelled with a class marked here are not tissue while params().exclude_tool holds
  /// (the tool-role classes of a class table; labels beyond the list are tissue). Default: none.
  void exclude_classes(std::vector<bool> per_class);
  /// The last frame's exclusion as the tracker applied it (FrameInput::excluded and the excluded
  /// classes; width * height, 1 = not tissue); empty before the first frame.
  std::span<const std::uint8_t> excluded() const;

  /// Binds pixels of the last frame to the nearest surfel in 3-D (via the frame's depth at the
  /// pixel; or, without depth there, the surfel projecting nearest within 8 px). Returns stable
  /// surfel ids, or -1 where nothing is in reach.
  std::vector<std::int64_t> bind(std::span<const glm::vec2> pixels, float max_distance_m) const;
  /// Current pixel positions of bound surfels; nullopt where the surfel was deleted.
  std::vector<std::optional<glm::vec2>> project(std::span<const std::int64_t> ids) const;
  /// Camera-frame points (m) as pixels through the tracker's camera; nullopt stays nullopt.
  std::vector<std::optional<glm::vec2>> project(
      std::span<const std::optional<glm::vec3>> points) const;
  /// Current camera-frame positions (m) of surfels; nullopt where the surfel was deleted.
  std::vector<std::optional<glm::vec3>> positions(std::span<const std::int64_t> ids) const;
  /// The surfel nearest each point in 3-D within max_distance_m (stable ids, -1: none).
  std::vector<std::int64_t> nearest_surfels(std::span<const glm::vec3> points,
                                            float max_distance_m) const;

  struct Impl;

 private:
  std::unique_ptr<Impl> impl_;
};

}  // namespace semsuper::tracker
