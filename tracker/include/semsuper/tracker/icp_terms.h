// icp_terms: warp + projective data association + point-to-plane residual and Jacobian rows,
// optionally weighted by the JSD of the semantic scores (paper eq. 3-4).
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
#include "semsuper/tracker/params.h"
#include "semsuper/tracker/surfel_map.h"

namespace semsuper::tracker {

struct IcpSettings {
  float max_distance_m = 0.01f;
  float min_normal_cos = 0.7071f;
  float sqrt_weight = 1.0f;
  SemanticIcp semantic = SemanticIcp::none;
  float jsd_scale = 1.0f;  ///< kappa
};

TermRows icp_terms_reference(const CameraIntrinsics& camera, const Rigid& global,
                             std::span<const GpuNode> nodes, const SurfelArrays& surfels,
                             std::span<const glm::vec4> observed_points,
                             std::span<const glm::vec4> observed_normals, std::uint32_t stride,
                             const IcpSettings& settings,
                             std::span<const glm::vec4> observed_scores = {});

/// Semantic scores on the device: class_groups vec4s per surfel and per pixel. Kernels that
/// do not use them (SemanticIcp::none, class_groups 0) bind stand-ins and read nothing.
class IcpTermsKernel {
 public:
  static constexpr std::uint32_t kLocalSize = 256;
  explicit IcpTermsKernel(engine::Context& context);
  std::uint32_t group_count(std::uint32_t rows) const {
    return (rows + kLocalSize - 1) / kLocalSize;
  }
  /// Reads the surfels' positions, normals, skinning (and scores with semantic weighting), the
  /// frame's points and normals (and scores). rows: >= row_count * kIcpRowFloats floats;
  /// partials: >= 2 * group_count floats (cost, count per workgroup).
  void record(engine::Recorder& rec, const CameraIntrinsics& camera, const SurfelBuffers& surfels,
              const NodeTables& nodes, const FrameMaps& frame, std::uint32_t stride,
              const IcpSettings& settings, const engine::Buffer& rows,
              const engine::Buffer& partials) const;
  static std::uint32_t row_count(std::uint32_t surfel_count, std::uint32_t stride) {
    return (surfel_count + stride - 1) / stride;
  }

 private:
  engine::Kernel kernel_, many_;  ///< node tables in uniform / storage buffers
};

}  // namespace semsuper::tracker
