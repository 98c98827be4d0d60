#include "semsuper/tracker/fusion_compact.h"

#include <semsuper/kernel_params.h>

#include <bit>
#include <stdexcept>

#include "kernel_setup.h"
#include "semsuper/shaders/kernel_id.h"

namespace semsuper::tracker {

namespace {
using detail::B;
using detail::I;
using shaders::KernelId;
static_assert(sizeof(gpu::CompactParams) == 48);
// Elements per invocation: long runs keep the invocations few (the scan pass is sequential),
// short ones keep both lavapipe threads busy.
constexpr std::uint32_t kRun = 64;

gpu::CompactParams surfel_params(const SurfelBuffers& s, const CompactSettings& c) {
  gpu::CompactParams p{};
  p.count = s.count;
  p.run_count = FusionCompactKernel::run_count(s.count);
  p.run_length = kRun;
  p.frame = c.frame;
  p.unseen_frames_before_delete = c.unseen_frames_before_delete;
  p.stable_confidence = c.stable_confidence;
  p.class_groups = s.class_groups;
  return p;
}
}  // namespace

FusionCompactKernel::FusionCompactKernel(engine::Context& context)
    : surfels_(context, detail::kernel_desc(KernelId::fusion_compact_surfels,
                                            {B, B, B, B, B, B, B, B, B, B, B, B, B, B},
                                            sizeof(gpu::CompactParams), false)),
      pixels_(context, detail::kernel_desc(KernelId::fusion_compact_pixels, {B, I, I, I, B, B},
                                           sizeof(gpu::CompactParams), false)) {}

std::uint32_t FusionCompactKernel::run_count(std::uint32_t n) {
  return (n + kRun - 1) / kRun;
}

void FusionCompactKernel::record_surfel_count(engine::Recorder& rec, const SurfelBuffers& s,
                                              const CompactSettings& settings,
                                              const engine::Buffer& offsets) const {
  gpu::CompactParams p = surfel_params(s, settings);
  const auto& normals = detail::need(s.normals, "fusion_compact", "normals");
  const auto& colours = detail::need(s.colours, "fusion_compact", "colours");
  // Passes 0 and 1 read only the normals and colours; the other slots take stand-ins.
  for (std::uint32_t pass = 0; pass < 2; ++pass) {
    p.pass_index = pass;
    rec.dispatch(surfels_,
                 {colours, normals, colours, colours, colours, colours, colours, colours, colours,
                  colours, colours, colours, offsets, offsets},
                 p, {pass == 0 ? p.run_count : 1u, 1, 1});
    rec.barrier();
  }
}

void FusionCompactKernel::record_surfel_scatter(engine::Recorder& rec, const SurfelBuffers& s,
                                                const SurfelBuffers& out,
                                                const CompactSettings& settings,
                                                const engine::Buffer& offsets,
                                                const engine::Buffer& deleted) const {
  if (out.class_groups != s.class_groups || (s.class_groups > 0 && (!s.scores || !out.scores)))
    throw std::invalid_argument("fusion_compact: input and output need the same score groups");
  gpu::CompactParams p = surfel_params(s, settings);
  p.pass_index = 2;
  const char* k = "fusion_compact";
  const auto& colours = detail::need(s.colours, k, "colours");
  rec.dispatch(
      surfels_,
      {detail::need(s.positions, k, "positions"), detail::need(s.normals, k, "normals"), colours,
       detail::need(s.node_ids, k, "node ids"), detail::need(s.weights, k, "weights"),
       s.class_groups ? *s.scores : colours, detail::need(out.positions, k, "output positions"),
       detail::need(out.normals, k, "output normals"),
       detail::need(out.colours, k, "output colours"),
       detail::need(out.node_ids, k, "output node ids"),
       detail::need(out.weights, k, "output weights"),
       out.class_groups ? *out.scores : *out.colours, offsets, deleted},
      p, {s.count, 1, 1});
  rec.barrier();
}

void FusionCompactKernel::record_pixels(engine::Recorder& rec, std::uint32_t width,
                                        std::uint32_t height, const engine::Buffer& flags,
                                        const FrameMaps& maps, const engine::Buffer& offsets,
                                        const engine::Buffer& candidates) const {
  gpu::CompactParams p{};
  p.count = width * height;
  p.run_count = run_count(p.count);
  p.run_length = kRun;
  p.width = width;
  const char* k = "fusion_compact";
  for (std::uint32_t pass = 0; pass < 3; ++pass) {
    p.pass_index = pass;
    rec.dispatch(pixels_,
                 {flags, detail::need(maps.points, k, "frame points"),
                  detail::need(maps.normals, k, "frame normals"),
                  detail::need(maps.attributes, k, "frame attributes"), offsets, candidates},
                 p, {pass == 1 ? 1u : p.run_count, 1, 1});
    rec.barrier();
  }
}

CompactedPixels FusionCompactKernel::read_pixels(
    std::uint32_t pixels, const engine::TypedBuffer<std::uint32_t>& pixel_offsets,
    const engine::TypedBuffer<glm::vec4>& candidates) {
  const std::uint32_t g = run_count(pixels);
  std::vector<std::uint32_t> totals(1);
  CompactedPixels out;
  pixel_offsets.buffer().download_bytes(std::as_writable_bytes(std::span(totals)),
                                        std::size_t{g} * sizeof(std::uint32_t));
  const std::uint32_t count = totals[0];
  pixel_offsets.buffer().download_bytes(std::as_writable_bytes(std::span(totals)),
                                        (2 * std::size_t{g} + 1) * sizeof(std::uint32_t));
  out.merged = totals[0];
  if (count > pixels) throw std::runtime_error("fusion_compact: candidate count out of range");
  std::vector<glm::vec4> packed(4 * std::size_t{count});
  if (count) candidates.buffer().download_bytes(std::as_writable_bytes(std::span(packed)));
  out.candidates.resize(count);
  for (std::size_t c = 0; c < count; ++c)
    out.candidates[c] = {packed[4 * c], packed[4 * c + 1], packed[4 * c + 2],
                         std::bit_cast<std::uint32_t>(packed[4 * c + 3].x)};
  return out;
}

}  // namespace semsuper::tracker
