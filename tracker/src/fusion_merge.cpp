#include "semsuper/tracker/fusion_merge.h"

#include <semsuper/kernel_params.h>

#include <stdexcept>
#include <string>

#include "kernel_setup.h"
#include "semsuper/shaders/kernel_id.h"

namespace semsuper::tracker {

namespace {
using detail::B;
using detail::I;
using shaders::KernelId;
static_assert(sizeof(gpu::MergeParams) == 36);
}  // namespace

FusionMergeKernel::FusionMergeKernel(engine::Context& context)
    : kernel_(context,
              detail::kernel_desc(KernelId::fusion_merge, {I, I, I, B, B, B, B, B, B, B, B},
                                  sizeof(gpu::MergeParams), true)) {}

void FusionMergeKernel::record(engine::Recorder& rec, std::uint32_t width, std::uint32_t height,
                               std::uint32_t frame_index, const MergeSettings& s,
                               const FrameMaps& frame, const SurfelBuffers& surfels,
                               const engine::Buffer& index_map, const engine::Buffer& flags) const {
  gpu::MergeParams p{};
  p.width = width;
  p.height = height;
  p.frame = frame_index;
  p.merge_distance_m = s.merge_distance_m;
  p.merge_normal_cos = s.merge_normal_cos;
  p.confidence_cap = s.confidence_cap;
  p.same_label_only = s.same_label_only ? 1u : 0u;
  p.keep_colour = s.keep_colour ? 1u : 0u;
  p.class_groups = frame.class_groups;
  const bool semantic = frame.class_groups > 0;
  if (frame.class_groups > kMaxClassGroups ||
      (semantic &&
       (surfels.class_groups != frame.class_groups || !surfels.scores || !frame.scores)))
    throw std::invalid_argument("fusion_merge: scores need 1 or 2 class groups and both buffers");
  const auto& colours = detail::need(frame.colours, "fusion_merge", "frame colours");
  const engine::Buffer& ss = semantic ? *surfels.scores : colours;  // stand-ins, never read
  const engine::Buffer& fs = semantic ? *frame.scores : colours;
  rec.dispatch(kernel_,
               {detail::need(frame.points, "fusion_merge", "frame points"),
                detail::need(frame.normals, "fusion_merge", "frame normals"),
                detail::need(frame.attributes, "fusion_merge", "frame attributes"), colours,
                index_map, detail::need(surfels.positions, "fusion_merge", "positions"),
                detail::need(surfels.normals, "fusion_merge", "normals"),
                detail::need(surfels.colours, "fusion_merge", "colours"), flags, fs, ss},
               p, {width, height, 1});
  rec.barrier();
}

}  // namespace semsuper::tracker
