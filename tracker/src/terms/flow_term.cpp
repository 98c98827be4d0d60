// The optical-flow correspondence term (FlowParams): per frame the dense flow (optical_flow.h, on
// the host) to this frame from the model rendered in its last pose (flow.source model) or from
// the previous frame's image (frame); per evaluation flow_terms.
#include <algorithm>
#include <chrono>
#include <cmath>

#include "../surfel_model.h"
#include "energy_term.h"
#include "semsuper/tracker/flow_terms.h"
#include "semsuper/tracker/optical_flow.h"
#include "semsuper/tracker/point_splat.h"
#include "semsuper/tracker/splat_renderer.h"

namespace semsuper::tracker {

namespace {

class FlowTerm final : public EnergyTerm {
 public:
  FlowTerm(engine::Context& context, const TrackerParams& p)
      : ctx_(context), kernel_(context), params_(p.flow), flow_(p.flow) {
    settings_.sqrt_weight = static_cast<float>(std::sqrt(p.flow.weight));
    settings_.huber_px = p.flow.huber_px;
    settings_.max_depth_gap_rel = p.flow.max_depth_gap_rel;
  }
  const char* name() const override { return "flow_terms"; }
  bool active(const TermFrame&) const override { return params_.weight > 0 && has_map_; }

  // flow.source model: the reference image, the model as it was left by the last commit.
  void prepare(engine::Recorder&, const TermFrame& f, FrameResult& r) override {
    expand_rendered(f);  // one prepare_host did not reach (it threw)
    has_map_ = false;
    if (params_.weight <= 0) return;
    if (params_.source == FlowParams::Source::model && f.index > 0 && f.surfels.count > 0) {
      const auto t0 = std::chrono::steady_clock::now();
      render_model(f);
      collect_gpu(*own_, r);
      r.wall_ms["flow_render"] =
          std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    }
  }

  // The flow from the reference image (the rendered model, or the previous frame) to this one,
  // from host images only, while the device preprocesses; this frame becomes the previous one.
  void prepare_host(const TermFrame& f, FrameResult& r) override {
    if (params_.weight <= 0) return;
    expand_rendered(f);
    const auto& in = *f.input;
    const std::size_t pixels = std::size_t{f.camera.width} * f.camera.height;
    std::vector<float> grey(pixels);
    for (std::size_t i = 0; i < pixels; ++i)
      grey[i] = (in.rgb[3 * i] + in.rgb[3 * i + 1] + in.rgb[3 * i + 2]) / 3.0f;
    std::vector<std::uint8_t> labels(f.labels.size());  // class ids < kMaxClasses
    std::transform(f.labels.begin(), f.labels.end(), labels.begin(),
                   [](std::uint32_t l) { return static_cast<std::uint8_t>(l); });
    if (!prev_grey_.empty()) {
      const auto t0 = std::chrono::steady_clock::now();
      const FlowMap map =
          flow_.compute(prev_grey_, grey, f.camera.width, f.camera.height, prev_depth_,
                        prev_excluded_, in.excluded, prev_labels_, labels);
      r.wall_ms["flow"] =
          std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
      r.flow_pixels = static_cast<std::uint32_t>(map.valid);
      r.flow_problem = map.problem;
      r.flow_used = map.used;
      r.flow_fb_fail_share = map.fb_fail_share;
      r.flow_escalated_fail_share = map.escalated_fail_share;
      r.flow_global_shift_x = map.global_dx;
      r.flow_global_shift_y = map.global_dy;
      r.flow_global_shift_px = std::hypot(map.global_dx, map.global_dy);
      // An escalated frame starts from the model moved by the dominant shift (Tracker), and
      // what is left of a non-rigid jump is still tens of pixels: robust only beyond a quarter
      // of the shift (a 107 px jump: 7.7 px tracked against 11.4 at 6 px; docs/flow.md).
      settings_.huber_px = params_.huber_px;
      if (map.used == "escalated:global-shift")
        settings_.huber_px =
            std::max(params_.huber_px, 0.25f * std::hypot(map.global_dx, map.global_dy));
      if (map.escalation_ms > 0) r.wall_ms["flow_escalation"] = map.escalation_ms;
      for (const auto& shift : map.shifts)
        r.flow_class_shift_px = std::max(r.flow_class_shift_px, std::hypot(shift.dx, shift.dy));
      if (map.problem.empty() && map.valid > 0) {
        if (!map_)
          map_ = std::make_unique<engine::Image>(ctx_, f.camera.width, f.camera.height,
                                                 engine::ImageFormat::rgba32f);
        if (!map_staging_.valid()) map_staging_ = engine::Buffer(ctx_, map_->size_bytes());
        map_->upload<glm::vec4>(map.texels, map_staging_);
        has_map_ = true;
      }
    }
    prev_grey_ = std::move(grey);
    prev_depth_.assign(in.depth_m.begin(), in.depth_m.end());
    prev_excluded_.assign(in.excluded.begin(), in.excluded.end());
    prev_labels_ = std::move(labels);
  }

  // flow.source model: the "previous image" is the model rendered from the tracking camera
  // (its own submission: the preprocessing is still being recorded), with the rendered depth,
  // and pixels no surfel covers excluded; at 1/d of the frame's size (flow.render_subsample; 0:
  // 2^finest_scale, the level DIS matches at), each rendered pixel repeated over the d x d frame
  // pixels it stands for. At full size the surfels are splatted as discs; smaller, their centres
  // are binned (point_splat: the box filter DIS's pyramid would make of the full-size image;
  // one disc a pixel aliased and tracked worse, docs/flow.md).
  void render_model(const TermFrame& f) {
    const std::uint32_t W = f.camera.width, H = f.camera.height;
    // A rendered pixel j stands for frame pixels d j ... d j + d - 1, its centre at
    // d j + (d - 1) / 2.
    const std::uint32_t d =
        params_.render_subsample > 0
            ? params_.render_subsample
            : 1u << static_cast<std::uint32_t>(std::max(params_.finest_scale, 0));
    CameraIntrinsics cam = f.camera;
    cam.width = (W + d - 1) / d;
    cam.height = (H + d - 1) / d;
    cam.fx /= d;
    cam.fy /= d;
    cam.cx = (cam.cx + 0.5f) / d - 0.5f;
    cam.cy = (cam.cy + 0.5f) / d - 0.5f;
    const std::uint32_t w = cam.width, h = cam.height;
    if (!own_) own_ = std::make_unique<engine::Recorder>(ctx_);
    const engine::Buffer* scores = f.surfels.class_groups > 0 ? f.surfels.scores : nullptr;
    own_->begin();
    own_->begin_stage("flow_render");
    if (d == 1) {
      if (!renderer_) renderer_ = std::make_unique<SplatRenderer>(ctx_, w, h);
      // The renderer's default discs: 2 px ones cost less (115 -> 70 ms) but tracked the whole
      // of lab worse (1.73 -> 1.85 px; docs/flow.md). Only colour, label and depth are used.
      SplatSettings settings;
      settings.colour_only = true;
      renderer_->record(*own_, RenderView{cam}, settings, f.surfels.count, *f.surfels.positions,
                        *f.surfels.normals, *f.surfels.colours, scores, f.surfels.class_groups,
                        Palette{});
    } else {
      if (!points_) points_ = std::make_unique<PointSplatKernel>(ctx_, w, h);
      PointSplatSettings settings;
      settings.layer_depth_rel = params_.max_depth_gap_rel;
      points_->record(*own_, cam, settings, f.surfels.count, *f.surfels.positions,
                      *f.surfels.colours, scores, f.surfels.class_groups);
    }
    own_->end_stage();
    own_->submit_and_wait();
    // (grey, depth, label, covered) per rendered pixel; expanded by prepare_host, on the host
    // while the device preprocesses.
    rendered_.clear();
    if (d == 1) {
      const SplatImages img = renderer_->download();
      rendered_.resize(std::size_t{w} * h);
      for (std::size_t i = 0; i < rendered_.size(); ++i) {
        const glm::vec4& c = img.colour[i];
        if (c.a >= 0.5f)
          rendered_[i] =
              glm::vec4((c.r + c.g + c.b) / 3.0f, img.depth[i], img.attributes[i].x, 1.0f);
      }
    } else {
      rendered_ = points_->download();
    }
    rendered_d_ = d;
    rendered_w_ = w;
  }

  // The rendered model as the previous image (render_model).
  void expand_rendered(const TermFrame& f) {
    if (rendered_.empty()) return;
    const std::uint32_t W = f.camera.width, H = f.camera.height, d = rendered_d_, w = rendered_w_;
    const std::vector<glm::vec4> texels = std::move(rendered_);
    rendered_.clear();
    const std::size_t n = std::size_t{W} * H;
    prev_grey_.assign(n, 0.5f);
    prev_depth_.assign(n, 0.0f);
    prev_excluded_.assign(n, 1);
    prev_labels_.assign(n, 255);
    // Each rendered pixel repeated over the d x d frame pixels it stands for.
    for (std::uint32_t y = 0; y < H; ++y)
      for (std::uint32_t x = 0; x < W; ++x) {
        const std::size_t o = std::size_t{y} * W + x, i = std::size_t{y / d} * w + x / d;
        const glm::vec4& t = texels[i];
        if (t.w < 0.5f) continue;
        prev_labels_[o] = static_cast<std::uint8_t>(std::min(t.z, 255.0f));
        prev_grey_[o] = t.x;
        prev_depth_[o] = t.y;
        prev_excluded_[o] = 0;
      }
  }

  void record(engine::Recorder& rec, const TermFrame& f, const NodeTables& nodes) override {
    const std::uint32_t stride = f.stride_for(params_.max_samples);
    const std::uint32_t samples = FlowTermsKernel::sample_count(f.surfels.count, stride);
    row_count_ = 2 * samples;
    groups_ = kernel_.group_count(samples);
    const engine::Buffer& rows = rows_.next(ctx_, std::size_t{row_count_} * kIcpRowFloats);
    ensure(ctx_, partials_, std::size_t{groups_} * 2);
    rec.begin_stage("flow_terms");
    kernel_.record(rec, f.camera, f.surfels, nodes, *map_, stride, settings_, rows,
                   partials_.buffer());
    rec.end_stage();
  }

  TermEvaluation collect() override {
    TermEvaluation e = from_partials(partials_, groups_);
    rows_.collect(e, row_count_);
    return e;
  }

 private:
  engine::Context& ctx_;
  FlowTermsKernel kernel_;
  FlowParams params_;
  OpticalFlow flow_;
  FlowSettings settings_;
  std::unique_ptr<engine::Image> map_;
  engine::Buffer map_staging_;       // map_'s uploads, every frame
  std::vector<glm::vec4> rendered_;  // render_model's, until expand_rendered
  std::uint32_t rendered_d_ = 1, rendered_w_ = 0;
  std::unique_ptr<SplatRenderer> renderer_;   // flow.source model at full size
  std::unique_ptr<PointSplatKernel> points_;  // flow.source model at 1/render_subsample
  std::unique_ptr<engine::Recorder> own_;
  bool has_map_ = false;
  std::vector<float> prev_grey_, prev_depth_;
  std::vector<std::uint8_t> prev_excluded_, prev_labels_;
  RowBuffers rows_;
  engine::TypedBuffer<float> partials_;
  std::uint32_t row_count_ = 0, groups_ = 0;
};

}  // namespace

std::unique_ptr<EnergyTerm> make_flow_term(engine::Context& context, const TrackerParams& params) {
  return std::make_unique<FlowTerm>(context, params);
}

}  // namespace semsuper::tracker
