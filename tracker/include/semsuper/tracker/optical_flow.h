// Dense optical flow between two frames on the host (OpenCV DIS or Farneback), with a
// forward-backward consistency check: the flow map the flow term (flow_terms.h) reads.
#pragma once
#include <glm/vec4.hpp>

#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "semsuper/tracker/params.h"

namespace semsuper::tracker {

/// A class region's shift between the two images (phase correlation), when it seeded the flow.
struct ClassShift {
  std::uint8_t label = 0;
  float dx = 0, dy = 0;  ///< pixels
  float response = 0;    ///< phase-correlation peak (0-1)
};

struct FlowMap {
  /// Per pixel of the first frame: flow x, flow y (pixels), the first frame's depth (m), valid
  /// (1: consistent, both pixels tissue, depth present; else 0).
  std::vector<glm::vec4> texels;
  std::size_t valid = 0;  ///< pixels with w = 1
  std::string problem;    ///< why there is no flow (e.g. a blank image); empty when computed
  std::vector<ClassShift> shifts;  ///< classes that moved flow.class_shift_px or more
  /// Which flow the texels hold: the configured one ("fast", "medium", "ultrafast",
  /// "farneback"), or "escalated:global-shift" (rerun seeded with the dominant shift); the
  /// configured one tried escalation without effect: "<preset>:no-global-shift" (no shift
  /// found), "<preset>:escalation-not-better" (the rerun passed the check on < 90 % as many
  /// pixels).
  std::string used;
  /// Share of the pixels the flow starts from (depth, not excluded) whose configured flow failed
  /// the forward-backward check (or left the image); above flow.escalate_fail_share it escalates.
  float fb_fail_share = 0;
  float escalated_fail_share = 0;      ///< the same for the escalated flow (0: not run)
  float global_dx = 0, global_dy = 0;  ///< the escalation's dominant shift, pixels (0: none)
  double escalation_ms = 0;            ///< wall time of the escalation (0: not run)
};

/// Flow from `prev` to `cur` (grey 0-1, width * height). `excluded`: 1 = not tissue (tool,
/// mask), may be empty. Pixels without depth in `prev_depth_m` are invalid. With class labels
/// of both images (255: none) and `params.class_shift_px` > 0, a class whose region moved that
/// far seeds the flow with its shift (flow.class_shift_px). When the forward-backward check
/// fails on more than flow.escalate_fail_share of the pixels, the whole image's dominant shift
/// seeds a second flow (FlowMap::used).
///
/// Keeps its DIS estimator between calls of one image size (a fresh one allocates its buffers
/// on its first call), so a tracker holds one for the run.
class OpticalFlow {
 public:
  explicit OpticalFlow(const FlowParams& params);
  ~OpticalFlow();
  OpticalFlow(const OpticalFlow&) = delete;
  OpticalFlow& operator=(const OpticalFlow&) = delete;

  FlowMap compute(std::span<const float> prev, std::span<const float> cur, std::uint32_t width,
                  std::uint32_t height, std::span<const float> prev_depth_m,
                  std::span<const std::uint8_t> prev_excluded,
                  std::span<const std::uint8_t> cur_excluded,
                  std::span<const std::uint8_t> prev_labels = {},
                  std::span<const std::uint8_t> cur_labels = {});

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// FlowParams::finest_scale with -1 resolved for images `width` pixels wide: the pyramid level
/// whose width is nearest 320 px (640: 1, 1280: 2), where the default was measured.
int finest_scale_for(const FlowParams& params, std::uint32_t width);

/// One call of OpticalFlow::compute with a fresh estimator.
FlowMap compute_flow_map(std::span<const float> prev, std::span<const float> cur,
                         std::uint32_t width, std::uint32_t height,
                         std::span<const float> prev_depth_m,
                         std::span<const std::uint8_t> prev_excluded,
                         std::span<const std::uint8_t> cur_excluded, const FlowParams& params,
                         std::span<const std::uint8_t> prev_labels = {},
                         std::span<const std::uint8_t> cur_labels = {});

}  // namespace semsuper::tracker
