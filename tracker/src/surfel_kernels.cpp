#include "semsuper/tracker/surfel_kernels.h"

#include "kernel_setup.h"

#include <semsuper/kernel_params.h>

#include <stdexcept>
#include <string>

#include "semsuper/shaders/kernel_id.h"

namespace semsuper::tracker {

namespace {
using engine::BindingKind;
using shaders::KernelId;
constexpr BindingKind B = BindingKind::storage_buffer;
constexpr BindingKind I = BindingKind::storage_image;

engine::KernelDesc desc(KernelId id, std::vector<BindingKind> bindings, std::uint32_t push,
                        bool two_d) {
  return detail::kernel_desc(id, std::move(bindings), push, two_d);
}

using detail::camera_params;

gpu::RigidParams rigid_params(const Rigid& r) {
  gpu::RigidParams p{};
  p.q = r.q;
  p.t = glm::vec4(r.t, 0.0f);
  return p;
}

static_assert(sizeof(gpu::IcpParams) <= 128);
static_assert(sizeof(gpu::IcpParams) == 112);
static_assert(sizeof(gpu::WarpParams) == 48);
static_assert(sizeof(gpu::IndexMapParams) == 48);
static_assert(sizeof(gpu::MergeParams) == 32);
static_assert(sizeof(gpu::FrameAttributesParams) == 16);
static_assert(sizeof(GpuNode) == 48);
static_assert(sizeof(GpuNodeAffine) == 48);
}  // namespace

FrameAttributesKernel::FrameAttributesKernel(engine::Context& context)
    : kernel_(context, desc(KernelId::frame_attributes, {I, I, B, I},
                            sizeof(gpu::FrameAttributesParams), true)) {}

void FrameAttributesKernel::record(engine::Recorder& rec, const engine::Image& points,
                                   const engine::Image& normals, const engine::Buffer& excluded,
                                   const engine::Image& attributes, std::uint32_t border_px,
                                   float focal_px) const {
  if (excluded.size_bytes() < std::size_t{points.width()} * points.height() * 4)
    throw std::invalid_argument("frame_attributes: exclusion mask smaller than the image");
  gpu::FrameAttributesParams p{points.width(), points.height(), border_px, focal_px};
  rec.dispatch(kernel_, {points, normals, excluded, attributes}, p, {p.width, p.height, 1});
  rec.barrier();
}

IcpTermsKernel::IcpTermsKernel(engine::Context& context)
    : kernel_(context, desc(KernelId::icp_terms,
                            detail::with_uniform({B, B, B, B, B, I, I, B, B, B, B, B}, {4, 9}),
                            sizeof(gpu::IcpParams), false)),
      many_(context, desc(KernelId::icp_terms_many, {B, B, B, B, B, I, I, B, B, B, B, B},
                          sizeof(gpu::IcpParams), false)) {}

void IcpTermsKernel::record(engine::Recorder& rec, const CameraIntrinsics& camera,
                            const Rigid& global, std::uint32_t surfel_count, std::uint32_t stride,
                            const IcpSettings& s, const engine::Buffer& positions,
                            const engine::Buffer& normals, const engine::Buffer& node_ids,
                            const engine::Buffer& weights, const engine::Buffer& nodes,
                            const engine::Buffer& affines, const engine::Image& observed_points,
                            const engine::Image& observed_normals, const engine::Buffer& rows,
                            const engine::Buffer& partials, const ScoreBuffers& sem) const {
  if (stride == 0) throw std::invalid_argument("icp_terms: stride must be positive");
  const std::uint32_t n = row_count(surfel_count, stride);
  if (rows.size_bytes() < std::size_t{n} * kIcpRowFloats * 4 ||
      partials.size_bytes() < std::size_t{group_count(n)} * 2 * 4)
    throw std::invalid_argument("icp_terms: row or partial buffers too small for " +
                                std::to_string(n) + " rows");
  gpu::IcpParams p{};
  p.camera = camera_params(camera);
  p.global = rigid_params(global);
  p.surfel_count = surfel_count;
  p.stride = stride;
  p.row_count = n;
  p.max_distance_m = s.max_distance_m;
  p.min_normal_cos = s.min_normal_cos;
  p.sqrt_weight = s.sqrt_weight;
  p.jsd_scale = s.jsd_scale;
  p.semantic_mode = static_cast<std::uint32_t>(s.semantic);
  p.class_groups = sem.class_groups;
  if (s.semantic != SemanticIcp::none &&
      (sem.class_groups == 0 || sem.class_groups > 2 || !sem.surfel_scores || !sem.frame_scores))
    throw std::invalid_argument(
        "icp_terms: semantic weighting needs 1 or 2 class groups of scores");
  // Unused semantic bindings still need a buffer: the positions stand in (never read).
  const engine::Buffer& ss = sem.surfel_scores ? *sem.surfel_scores : positions;
  const engine::Buffer& fs = sem.frame_scores ? *sem.frame_scores : positions;
  rec.dispatch(detail::nodes_in_uniform(affines) ? kernel_ : many_,
               {positions, normals, node_ids, weights, nodes, observed_points, observed_normals,
                rows, partials, affines, ss, fs},
               p, {group_count(n) * kLocalSize, 1, 1});
  rec.barrier();
}

WarpSurfelsKernel::WarpSurfelsKernel(engine::Context& context)
    : kernel_(context, desc(KernelId::warp_surfels, detail::with_uniform({B, B, B, B, B}, {4}),
                            sizeof(gpu::WarpParams), false)),
      many_(context,
            desc(KernelId::warp_surfels_many, {B, B, B, B, B}, sizeof(gpu::WarpParams), false)) {}

void WarpSurfelsKernel::record(engine::Recorder& rec, const Rigid& global,
                               std::uint32_t surfel_count, const engine::Buffer& positions,
                               const engine::Buffer& normals, const engine::Buffer& node_ids,
                               const engine::Buffer& weights, const engine::Buffer& affines) const {
  gpu::WarpParams p{};
  p.global = rigid_params(global);
  p.surfel_count = surfel_count;
  rec.dispatch(detail::nodes_in_uniform(affines) ? kernel_ : many_,
               {positions, normals, node_ids, weights, affines}, p, {surfel_count, 1, 1});
  rec.barrier();
}

FusionIndexMapKernel::FusionIndexMapKernel(engine::Context& context)
    : kernel_(context,
              desc(KernelId::fusion_index_map, {B, B, B}, sizeof(gpu::IndexMapParams), false)) {}

void FusionIndexMapKernel::record(engine::Recorder& rec, const CameraIntrinsics& camera,
                                  std::uint32_t surfel_count, const engine::Buffer& positions,
                                  const engine::Buffer& depth_map,
                                  const engine::Buffer& index_map) const {
  rec.fill(depth_map, 0xffffffffu);
  rec.fill(index_map, 0xffffffffu);
  rec.barrier();
  gpu::IndexMapParams p{};
  p.camera = camera_params(camera);
  p.surfel_count = surfel_count;
  for (std::uint32_t pass = 0; pass < 2; ++pass) {
    p.pass_index = pass;
    rec.dispatch(kernel_, {positions, depth_map, index_map}, p, {surfel_count, 1, 1});
    rec.barrier();
  }
}

FusionMergeKernel::FusionMergeKernel(engine::Context& context)
    : kernel_(context, desc(KernelId::fusion_merge, {I, I, I, B, B, B, B, B, B, B, B},
                            sizeof(gpu::MergeParams), true)) {}

void FusionMergeKernel::record(engine::Recorder& rec, std::uint32_t width, std::uint32_t height,
                               std::uint32_t frame, const MergeSettings& s,
                               const engine::Image& points, const engine::Image& normals,
                               const engine::Image& attributes, const engine::Buffer& colours,
                               const engine::Buffer& index_map, const engine::Buffer& positions,
                               const engine::Buffer& surfel_normals,
                               const engine::Buffer& surfel_colours, const engine::Buffer& flags,
                               const ScoreBuffers& sem) const {
  gpu::MergeParams p{};
  p.width = width;
  p.height = height;
  p.frame = frame;
  p.merge_distance_m = s.merge_distance_m;
  p.merge_normal_cos = s.merge_normal_cos;
  p.confidence_cap = s.confidence_cap;
  p.same_label_only = s.same_label_only ? 1u : 0u;
  p.class_groups = sem.class_groups;
  if (sem.class_groups > 2 || (sem.class_groups > 0 && (!sem.surfel_scores || !sem.frame_scores)))
    throw std::invalid_argument("fusion_merge: scores need 1 or 2 class groups and both buffers");
  const engine::Buffer& ss = sem.surfel_scores ? *sem.surfel_scores : colours;  // stand-ins,
  const engine::Buffer& fs = sem.frame_scores ? *sem.frame_scores : colours;    // never read
  rec.dispatch(kernel_,
               {points, normals, attributes, colours, index_map, positions, surfel_normals,
                surfel_colours, flags, fs, ss},
               p, {width, height, 1});
  rec.barrier();
}

}  // namespace semsuper::tracker
