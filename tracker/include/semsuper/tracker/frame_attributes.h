// frame_attributes: validity, surfel radius and confidence of a preprocessed frame.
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

struct FrameAttributesReference {
  std::vector<glm::vec4> points, normals;  ///< with w = 0 where invalid
  std::vector<glm::vec4> attributes;       ///< radius, confidence, 0, 0
};
FrameAttributesReference frame_attributes_reference(std::span<const glm::vec4> points,
                                                    std::span<const glm::vec4> normals,
                                                    std::span<const std::uint32_t> excluded,
                                                    std::uint32_t width, std::uint32_t height,
                                                    std::uint32_t border_px, float focal_px);

class FrameAttributesKernel {
 public:
  explicit FrameAttributesKernel(engine::Context& context);
  void record(engine::Recorder& rec, const engine::Image& points, const engine::Image& normals,
              const engine::Buffer& excluded, const engine::Image& attributes,
              std::uint32_t border_px, float focal_px) const;

 private:
  engine::Kernel kernel_;
};

}  // namespace semsuper::tracker
