// The fusion stage (implementation detail of tracker/): the model from frame 0, and every tracked
// frame fused into it (merge, deletion and the new-surfel candidates on the device; skinning of
// the new surfels and graph growth on the host, which uploads only the new surfels).
// Deterministic: new surfels are appended in pixel order.
#pragma once
#include <cstdint>
#include <span>
#include <vector>

#include "semsuper/engine/recorder.h"
#include "semsuper/tracker/camera.h"
#include "semsuper/tracker/fusion_compact.h"
#include "semsuper/tracker/fusion_index_map.h"
#include "semsuper/tracker/fusion_merge.h"
#include "semsuper/tracker/params.h"
#include "surfel_model.h"

namespace semsuper::tracker {

class Fusion {
 public:
  Fusion(engine::Context& context, const CameraIntrinsics& camera, const TrackerParams& params);
  /// New parameters (the scene scale resolved): its kernels and buffers do not depend on them.
  void set_params(const TrackerParams& params) { params_ = params; }

  /// Frame 0: the ED graph on the frame's points and one skinned surfel per valid pixel.
  void initialise(SurfelModel& model, const FrameMaps& maps, const FrameSemantics& semantics,
                  std::uint32_t class_count, std::span<const float> rgb,
                  std::span<const std::uint8_t> labels);
  /// A tracked frame into the (already warped) model.
  void fuse(engine::Recorder& rec, SurfelModel& model, const FrameMaps& maps,
            const FrameSemantics& semantics, std::uint32_t class_count, std::span<const float> rgb,
            std::span<const std::uint8_t> labels, std::size_t frame, FrameResult& r);

 private:
  struct PixelContext;  // the frame's host data the skinning reads
  Skinning skin_surfel(const NodeIndex& index, const SurfelModel& model, const PixelContext& px,
                       const glm::vec3& p, std::size_t i) const;
  bool grow_graph(SurfelModel& model, const PixelContext& px,
                  std::span<const std::size_t> candidates, std::span<const Skinning> skins,
                  std::span<const glm::vec4> points) const;
  int label_at(std::span<const std::uint8_t> labels, std::size_t i) const;

  CameraIntrinsics cam_;
  TrackerParams params_;
  std::size_t pixels_;
  FusionIndexMapKernel index_map_kernel_;
  FusionMergeKernel merge_;
  FusionCompactKernel compact_;
  engine::Context& ctx_;
  engine::TypedBuffer<std::uint32_t> depth_map_, index_map_, flags_;
  engine::TypedBuffer<std::uint32_t> surfel_offsets_, pixel_offsets_, deleted_;
  engine::TypedBuffer<glm::vec4> candidates_;  ///< 4 per pixel: fusion_compact's candidates
};

}  // namespace semsuper::tracker
