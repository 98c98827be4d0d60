// Wrappers of the semantic kernels (tracker/include/semsuper/tracker/semantics.h).
#include <semsuper/kernel_params.h>

#include <algorithm>
#include <bit>
#include <stdexcept>
#include <string>

#include "kernel_setup.h"
#include "semsuper/shaders/kernel_id.h"
#include "semsuper/tracker/semantics.h"

namespace semsuper::tracker {

namespace {
using engine::BindingKind;
using shaders::KernelId;
constexpr BindingKind B = BindingKind::storage_buffer;
constexpr BindingKind I = BindingKind::storage_image;

static_assert(sizeof(gpu::MorphParams) == 112);
static_assert(sizeof(gpu::BoundaryParams) == 16);
static_assert(sizeof(gpu::JumpFloodParams) == 16);
}  // namespace

NearestBoundaryKernel::NearestBoundaryKernel(engine::Context& context, std::uint32_t width,
                                             std::uint32_t height, std::uint32_t max_distance_px)
    : seeds_kernel_(context, detail::kernel_desc(KernelId::class_boundaries, {B, I},
                                                 sizeof(gpu::BoundaryParams), true)),
      flood_kernel_(context, detail::kernel_desc(KernelId::jump_flood, {I, I},
                                                 sizeof(gpu::JumpFloodParams), true)),
      width_(width),
      height_(height),
      steps_(jump_flood_steps(width, height, max_distance_px)) {
  if (width == 0 || height == 0 || width > 65535 || height > 65534)
    throw std::invalid_argument("nearest boundary maps: image size " + std::to_string(width) + "x" +
                                std::to_string(height) + " outside 1..65535");
  for (auto& group : images_)
    for (auto& img : group)
      img = engine::Image(context, width, height, engine::ImageFormat::rgba32ui);
}

void NearestBoundaryKernel::record(engine::Recorder& rec, const engine::Buffer& labels,
                                   std::uint32_t class_count) {
  if (class_count == 0 || class_count > kMaxClasses)
    throw std::invalid_argument("nearest boundary maps: " + std::to_string(class_count) +
                                " classes (1.." + std::to_string(kMaxClasses) + " supported)");
  if (labels.size_bytes() < std::size_t{width_} * height_ * 4)
    throw std::invalid_argument("nearest boundary maps: label buffer smaller than the image");
  for (std::uint32_t g = 0; g < class_groups_for(class_count); ++g) {
    gpu::BoundaryParams bp{width_, height_, 4 * g, class_count};
    rec.dispatch(seeds_kernel_, {labels, images_[g][0]}, bp, {width_, height_, 1});
    rec.barrier();
    for (std::size_t k = 0; k < steps_.size(); ++k) {
      gpu::JumpFloodParams jp{width_, height_, steps_[k], 0};
      rec.dispatch(flood_kernel_, {images_[g][k % 2], images_[g][(k + 1) % 2]}, jp,
                   {width_, height_, 1});
      rec.barrier();
    }
  }
}

const engine::Image& NearestBoundaryKernel::result(std::uint32_t group) const {
  if (group >= kMaxClassGroups) throw std::out_of_range("nearest boundary maps: class group");
  return images_[group][steps_.size() % 2];
}

MorphTermsKernel::MorphTermsKernel(engine::Context& context)
    : kernel_(context,
              detail::kernel_desc(
                  KernelId::morph_terms,
                  detail::with_uniform({B, B, B, B, B, B, B, B, I, I, B, B, I, B, B}, {3, 4}),
                  sizeof(gpu::MorphParams), false)),
      many_(context, detail::kernel_desc(KernelId::morph_terms_many,
                                         {B, B, B, B, B, B, B, B, I, I, B, B, I, B, B},
                                         sizeof(gpu::MorphParams), false)) {}

void MorphTermsKernel::record(engine::Recorder& rec, const CameraIntrinsics& camera,
                              const Rigid& global, std::uint32_t surfel_count, std::uint32_t stride,
                              std::uint32_t class_groups, const MorphSettings& s,
                              const engine::Buffer& positions, const engine::Buffer& node_ids,
                              const engine::Buffer& weights, const engine::Buffer& nodes,
                              const engine::Buffer& affines, const engine::Buffer& surfel_scores,
                              const engine::Buffer& labels, const engine::Buffer& excluded,
                              const engine::Buffer& frame_scores,
                              const engine::Image& observed_points, const engine::Image& nearest0,
                              const engine::Image& nearest1, const engine::Buffer& rows,
                              const engine::Buffer& partials,
                              const engine::Buffer& row_pairs) const {
  if (stride == 0) throw std::invalid_argument("morph_terms: stride must be positive");
  if (class_groups == 0 || class_groups > kMaxClassGroups)
    throw std::invalid_argument("morph_terms: 1 or 2 class groups of scores needed");
  const std::uint32_t n = sample_count(surfel_count, stride);
  if (rows.size_bytes() < std::size_t{2} * n * kIcpRowFloats * 4 ||
      partials.size_bytes() < std::size_t{group_count(n)} * 2 * 4)
    throw std::invalid_argument("morph_terms: row or partial buffers too small for " +
                                std::to_string(n) + " samples");
  gpu::MorphParams p{};
  p.camera = detail::camera_params(camera);
  p.global.q = global.q;
  p.global.t = glm::vec4(global.t, 0.0f);
  p.surfel_count = surfel_count;
  p.stride = stride;
  p.row_count = n;
  p.class_groups = class_groups;
  p.sqrt_weight = s.sqrt_weight;
  p.dead_zone_px2 = s.dead_zone_px2;
  p.max_behind_m = s.max_behind_m;
  p.edge_offset_px = s.edge_offset_px;
  p.soft_labels = s.soft_labels ? 1u : 0u;
  p.max_offset_px = s.max_offset_px;
  if (row_pairs.size_bytes() < 4) throw std::invalid_argument("morph_terms: no row counter");
  rec.fill(row_pairs, 0u);
  rec.barrier();
  rec.dispatch(detail::nodes_in_uniform(affines) ? kernel_ : many_,
               {positions, node_ids, weights, nodes, affines, surfel_scores, labels, excluded,
                nearest0, nearest1, rows, partials, observed_points, frame_scores, row_pairs},
               p, {group_count(n) * kLocalSize, 1, 1});
  rec.barrier();
}

std::vector<float> MorphTermsKernel::sorted_rows(std::vector<float> rows, std::uint32_t row_pairs) {
  const std::size_t pair = 2 * kIcpRowFloats;
  if (rows.size() < row_pairs * pair)
    throw std::invalid_argument("morph_terms: fewer rows than the counter says");
  std::vector<std::uint32_t> order(row_pairs);
  for (std::uint32_t k = 0; k < row_pairs; ++k) order[k] = k;
  auto index = [&](std::uint32_t k) { return std::bit_cast<std::uint32_t>(rows[k * pair + 2]); };
  std::sort(order.begin(), order.end(),
            [&](std::uint32_t a, std::uint32_t b) { return index(a) < index(b); });
  std::vector<float> out(row_pairs * pair);
  for (std::uint32_t k = 0; k < row_pairs; ++k)
    std::copy_n(&rows[order[k] * pair], pair, &out[k * pair]);
  return out;
}

}  // namespace semsuper::tracker
