// One energy term = one component (STYLE.md 2): it owns its kernels' buffers, builds its settings
// once from TrackerParams, and per evaluation records its kernels into the solver's one
// submission and then hands its rows to the normal equations. The solver loop
// (solve_deformation) sees only the rows; the graph regularisers stay on the host.
//
// The shape the next terms fit into: prepare() runs once per frame before the solve (the morph
// term's boundary maps), prepare_host() after it on the host while the device preprocesses (a
// flow term's flow field from host images), record() may run several kernels (the render term
// warps, renders and differentiates), and collect() is where a term that reduces its
// normal-equation blocks on the device would return them instead of rows.
#pragma once
#include <cstdint>
#include <memory>
#include <span>
#include <vector>

#include "semsuper/engine/context.h"
#include "semsuper/engine/recorder.h"
#include "semsuper/tracker/camera.h"
#include "semsuper/tracker/params.h"
#include "semsuper/tracker/solver.h"
#include "semsuper/tracker/surfel_map.h"
#include "semsuper/tracker/tracker.h"

namespace semsuper::tracker {

class WarpSurfelsKernel;

/// What the terms see of the frame being solved: the model and the frame on the device.
struct TermFrame {
  CameraIntrinsics camera;
  SurfelBuffers surfels;  ///< the model before this frame's deformation, scores bound if any
  FrameMaps maps;         ///< this frame; maps.class_groups 0 when it has no semantics
  std::uint32_t class_count = 0;      ///< the model's classes (0: none)
  const FrameInput* input = nullptr;  ///< the host input of this frame
  /// This frame's class per pixel (its labels, or the most probable class of its scores, as
  /// the kernels got them); empty for a frame without semantics.
  std::span<const std::uint32_t> labels;
  std::size_t index = 0;  ///< frame number (0 = the first)
  /// Samples every `stride` surfels so that at most `max_samples` are used.
  std::uint32_t stride_for(std::uint32_t max_samples) const;
};

class EnergyTerm {
 public:
  virtual ~EnergyTerm() = default;
  virtual const char* name() const = 0;
  /// Whether the term contributes to this frame (its weight, and what it needs is there).
  virtual bool active(const TermFrame& frame) const = 0;
  /// Once per frame, recorded with the preprocessing (after the frame's maps are written);
  /// device work of the term's own that the host work below needs may run here too, in its own
  /// submission (the flow term renders its model), and report into `result`.
  virtual void prepare(engine::Recorder&, const TermFrame&, FrameResult&) {}
  /// Once per frame after every prepare(), while the preprocessing runs on the device: host
  /// work that reads no device result of this frame (the flow field from host images). It may
  /// upload into the term's own resources, not into anything the preprocessing uses.
  virtual void prepare_host(const TermFrame&, FrameResult&) {}
  /// One evaluation at `nodes`: records the term's kernels (the caller submits once for all).
  virtual void record(engine::Recorder& rec, const TermFrame& frame, const NodeTables& nodes) = 0;
  /// After the submission: the term's cost, count and rows at this evaluation.
  virtual TermEvaluation collect() = 0;
};

std::unique_ptr<EnergyTerm> make_icp_term(engine::Context& context, const TrackerParams& params);
std::unique_ptr<EnergyTerm> make_morph_term(engine::Context& context, const TrackerParams& params);
std::unique_ptr<EnergyTerm> make_flow_term(engine::Context& context, const TrackerParams& params);
std::unique_ptr<EnergyTerm> make_render_term(engine::Context& context, const TrackerParams& params,
                                             const WarpSurfelsKernel& warp);

/// A term's cost and count from its kernel's per-workgroup partials (cost, count per group),
/// summed in double in group order (deterministic).
TermEvaluation from_partials(const engine::TypedBuffer<float>& partials, std::uint32_t groups);

/// A term's row buffers. Where the host reads the device's memory in place (lavapipe, UMA) an
/// evaluation's rows are not copied: it keeps the buffer they are in, and the next evaluation
/// records into one that no live evaluation holds (the solver keeps two or three alive: the
/// current one, a trial, the LM's same-pairs test). Elsewhere one buffer, downloaded.
class RowBuffers {
 public:
  /// The buffer to record this evaluation's rows into, at least `floats` long.
  const engine::Buffer& next(engine::Context& context, std::size_t floats);
  /// The rows recorded into the last next(), after the submission: `row_count` rows.
  void collect(TermEvaluation& e, std::uint32_t row_count) const;

 private:
  std::vector<std::shared_ptr<engine::TypedBuffer<float>>> pool_;
  std::shared_ptr<engine::TypedBuffer<float>> current_;
};

/// Grows a device buffer to at least `count` elements (by 1.5x, so buffers settle quickly).
template <class T>
void ensure(engine::Context& c, engine::TypedBuffer<T>& b, std::size_t count) {
  if (b.count() < count)
    b = engine::TypedBuffer<T>(c, std::max<std::size_t>(count, b.count() * 3 / 2));
}

}  // namespace semsuper::tracker
