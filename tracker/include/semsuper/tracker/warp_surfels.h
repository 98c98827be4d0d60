// warp_surfels: the commit of a deformation to the surfels (eqs. 1-2).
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

void warp_surfels_reference(const Rigid& global, std::span<const GpuNode> nodes,
                            SurfelArrays& surfels);

class WarpSurfelsKernel {
 public:
  explicit WarpSurfelsKernel(engine::Context& context);
  /// Warps surfels.positions and surfels.normals in place by T_g and the node affines.
  void record(engine::Recorder& rec, const SurfelBuffers& surfels, const NodeTables& nodes) const;

 private:
  engine::Kernel kernel_, many_;  ///< node tables in uniform / storage buffers
};

}  // namespace semsuper::tracker
