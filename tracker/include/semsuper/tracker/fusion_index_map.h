// fusion_index_map: which surfel each pixel sees (deterministic, two passes).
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

/// Per pixel, the nearest surfel projecting there (lowest index on equal depth), or kNoSurfel.
std::vector<std::uint32_t> fusion_index_map_reference(const CameraIntrinsics& camera,
                                                      std::span<const glm::vec4> positions);

class FusionIndexMapKernel {
 public:
  explicit FusionIndexMapKernel(engine::Context& context);
  /// Clears both maps and runs both passes (with the barriers between them).
  void record(engine::Recorder& rec, const CameraIntrinsics& camera, const SurfelBuffers& surfels,
              const engine::Buffer& depth_map, const engine::Buffer& index_map) const;

 private:
  engine::Kernel kernel_;
};

}  // namespace semsuper::tracker
