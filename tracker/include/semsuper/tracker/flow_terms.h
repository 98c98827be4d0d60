// flow_terms: the optical-flow correspondence term's rows (beyond the paper; see FlowParams).
// The flow map comes from optical_flow.h: per pixel of the previous frame, the forward flow,
// the previous depth and a validity flag; this kernel turns it into 2-D targets for the
// surfels visible in the previous frame and writes 2 residual rows per sampled surfel.
#pragma once
#include <glm/vec4.hpp>

#include <cstdint>
#include <span>
#include <vector>

#include "semsuper/engine/buffer.h"
#include "semsuper/engine/image.h"
#include "semsuper/engine/kernel.h"
#include "semsuper/engine/recorder.h"
#include "semsuper/tracker/camera.h"
#include "semsuper/tracker/surfel_map.h"

namespace semsuper::tracker {

struct FlowSettings {
  float sqrt_weight = 1.0f;
  float huber_px = 2.0f;            ///< IRLS Huber threshold on the pixel offset
  float max_depth_gap_rel = 0.02f;  ///< visible in the previous frame: |z - z_prev| <= this * z
};

/// Rows of the flow term, 2 per sample (u then v; both invalid, i.e. zero, where the sample has
/// no target), icp_terms' layout. `flow_map`: width * height vec4 (flow x, flow y, previous
/// depth, valid) of the previous frame; the surfels are in the previous frame's camera frame.
TermRows flow_terms_reference(const CameraIntrinsics& camera, const Rigid& global,
                              std::span<const GpuNode> nodes, const SurfelArrays& surfels,
                              std::span<const glm::vec4> flow_map, std::uint32_t stride,
                              const FlowSettings& settings);

class FlowTermsKernel {
 public:
  static constexpr std::uint32_t kLocalSize = 256;
  explicit FlowTermsKernel(engine::Context& context);
  static std::uint32_t sample_count(std::uint32_t surfel_count, std::uint32_t stride) {
    return (surfel_count + stride - 1) / stride;
  }
  std::uint32_t group_count(std::uint32_t samples) const {
    return (samples + kLocalSize - 1) / kLocalSize;
  }
  /// Reads the surfels' positions and skinning and the flow map (rgba32f). rows: >= 2 * samples
  /// * kIcpRowFloats floats; partials: >= 2 * group_count floats (cost, count per workgroup).
  void record(engine::Recorder& rec, const CameraIntrinsics& camera, const SurfelBuffers& surfels,
              const NodeTables& nodes, const engine::Image& flow_map, std::uint32_t stride,
              const FlowSettings& settings, const engine::Buffer& rows,
              const engine::Buffer& partials) const;

 private:
  engine::Kernel kernel_, many_;  ///< node tables in uniform / storage buffers
};

}  // namespace semsuper::tracker
