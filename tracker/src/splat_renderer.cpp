// Wrappers of splat_depth.comp / splat_depth64.comp and splat_shade.comp.
#include <semsuper/kernel_params.h>

#include <bit>
#include <stdexcept>
#include <string>

#include "kernel_setup.h"
#include "semsuper/shaders/kernel_id.h"
#include "semsuper/tracker/splat_renderer.h"

namespace semsuper::tracker {

namespace {
using detail::B;
using shaders::KernelId;

void set_view(const RenderView& v, glm::vec4& r0, glm::vec4& r1, glm::vec4& r2) {
  auto row = [&](int r) {
    return glm::vec4(v.rotation[0][r], v.rotation[1][r], v.rotation[2][r], v.translation[r]);
  };
  r0 = row(0);
  r1 = row(1);
  r2 = row(2);
}
static_assert(sizeof(gpu::SplatParams) == 96 && sizeof(gpu::SplatShadeParams) == 96);
}  // namespace

SplatRenderer::SplatRenderer(engine::Context& context, std::uint32_t width, std::uint32_t height,
                             bool one_pass)
    : context_(&context),
      width_(width),
      height_(height),
      one_pass_(one_pass && context.info().limits.buffer_int64_atomics),
      depth_kernel_(context, one_pass_
                                 ? detail::kernel_desc(KernelId::splat_depth64, {B, B, B, B, B},
                                                       sizeof(gpu::SplatParams), false)
                                 : detail::kernel_desc(KernelId::splat_depth, {B, B, B, B},
                                                       sizeof(gpu::SplatParams), false)),
      shade_kernel_(context,
                    detail::kernel_desc(KernelId::splat_shade, {B, B, B, B, B, B, B, B, B, B, B},
                                        sizeof(gpu::SplatShadeParams), true)),
      depth_map_(context, std::size_t{width} * height),
      index_map_(context, std::size_t{width} * height),
      packed_(context, one_pass_ ? std::size_t{width} * height : 1),
      palette_(context, 9),
      colour_(context, std::size_t{width} * height),
      semantic_(context, std::size_t{width} * height),
      normal_depth_(context, std::size_t{width} * height),
      attributes_(context, std::size_t{width} * height) {
  if (width == 0 || height == 0) throw std::invalid_argument("SplatRenderer: empty image");
}

void SplatRenderer::record(engine::Recorder& rec, const RenderView& view,
                           const SplatSettings& settings, std::uint32_t surfel_count,
                           const engine::Buffer& positions, const engine::Buffer& normals,
                           const engine::Buffer& colours, const engine::Buffer* scores,
                           std::uint32_t class_groups, const Palette& palette) {
  if (view.camera.width != width_ || view.camera.height != height_)
    throw std::invalid_argument("SplatRenderer: the view is " + std::to_string(view.camera.width) +
                                "x" + std::to_string(view.camera.height) + ", the renderer " +
                                std::to_string(width_) + "x" + std::to_string(height_));
  if (class_groups > 2 || (class_groups > 0 && !scores))
    throw std::invalid_argument("SplatRenderer: scores need 1 or 2 class groups and a buffer");
  palette_.upload(palette);
  if (one_pass_) {
    rec.fill(packed_.buffer(), 0xffffffffu);  // all ones: no surfel, farthest depth
  } else {
    rec.fill(depth_map_.buffer(), kNoSurfel);
    rec.fill(index_map_.buffer(), kNoSurfel);
  }
  rec.barrier();
  gpu::SplatParams p{};
  p.camera = detail::camera_params(view.camera);
  set_view(view, p.view_row0, p.view_row1, p.view_row2);
  p.surfel_count = surfel_count;
  p.max_splat_px = settings.max_splat_px;
  p.near_m = settings.near_m;
  if (one_pass_) {
    for (std::uint32_t pass = 0; pass < 2; ++pass) {  // splat (if any surfel), then unpack
      p.pass_index = pass;
      if (pass == 0 && surfel_count == 0) continue;
      rec.dispatch(depth_kernel_,
                   {positions, normals, depth_map_.buffer(), index_map_.buffer(), packed_.buffer()},
                   p, {pass == 0 ? surfel_count : width_ * height_, 1, 1});
      rec.barrier();
    }
  } else if (surfel_count > 0) {
    for (std::uint32_t pass = 0; pass < 2; ++pass) {
      p.pass_index = pass;
      rec.dispatch(depth_kernel_, {positions, normals, depth_map_.buffer(), index_map_.buffer()}, p,
                   {surfel_count, 1, 1});
      rec.barrier();
    }
  }
  gpu::SplatShadeParams q{};
  q.camera = p.camera;
  q.view_row0 = p.view_row0;
  q.view_row1 = p.view_row1;
  q.view_row2 = p.view_row2;
  q.class_groups = class_groups;
  q.colour_only = settings.colour_only ? 1u : 0u;
  colour_only_ = settings.colour_only;
  const engine::Buffer& sc = scores ? *scores : colours;  // unread without class groups
  rec.dispatch(
      shade_kernel_,
      {positions, normals, colours, sc, palette_.buffer(), depth_map_.buffer(), index_map_.buffer(),
       colour_.buffer(), semantic_.buffer(), normal_depth_.buffer(), attributes_.buffer()},
      q, {width_, height_, 1});
  rec.barrier();
}

SplatImages SplatRenderer::download() const {
  SplatImages out;
  out.width = width_;
  out.height = height_;
  out.index = index_map_.download();
  out.colour = colour_.download();
  out.attributes = attributes_.download();
  out.depth.resize(out.index.size());
  if (colour_only_) {  // the depth from the visibility pass: the same floats as normal_depth.w
    const auto bits = depth_map_.download();
    for (std::size_t i = 0; i < out.depth.size(); ++i)
      out.depth[i] = out.index[i] == kNoSurfel ? 0.0f : std::bit_cast<float>(bits[i]);
    return out;
  }
  out.semantic = semantic_.download();
  out.normal_depth = normal_depth_.download();
  for (std::size_t i = 0; i < out.depth.size(); ++i)
    out.depth[i] = out.index[i] == kNoSurfel ? 0.0f : out.normal_depth[i].w;
  return out;
}

SplatImages SplatRenderer::render(const SurfelArrays& surfels, const RenderView& view,
                                  const Palette& palette, const SplatSettings& settings) {
  const std::size_t n = std::max<std::size_t>(surfels.size(), 1);
  auto ensure = [&](engine::TypedBuffer<glm::vec4>& b, std::size_t count) {
    if (b.count() < count) b = engine::TypedBuffer<glm::vec4>(*context_, count);
  };
  ensure(positions_, n);
  ensure(normals_, n);
  ensure(colours_, n);
  const std::uint32_t G = surfels.class_groups;
  if (G > 0) ensure(scores_, n * G);
  if (surfels.size() > 0) {
    positions_.upload(surfels.positions);
    normals_.upload(surfels.normals);
    colours_.upload(surfels.colours);
    if (G > 0) scores_.upload(surfels.scores);
  }
  engine::Recorder rec(*context_);
  rec.begin();
  record(rec, view, settings, static_cast<std::uint32_t>(surfels.size()), positions_.buffer(),
         normals_.buffer(), colours_.buffer(), G > 0 ? &scores_.buffer() : nullptr, G, palette);
  rec.submit_and_wait();
  return download();
}

}  // namespace semsuper::tracker
