// The render loss (paper eq. 5): the model warped by the trial deformation (a copy: the model
// changes only on commit), splat-rendered and compared with the frame by SSIM; its gradient
// becomes Gauss-Newton rows (render_rows).
#include <cmath>

#include "energy_term.h"
#include "semsuper/tracker/render_loss.h"
#include "semsuper/tracker/warp_surfels.h"

namespace semsuper::tracker {

namespace {

class RenderTerm final : public EnergyTerm {
 public:
  RenderTerm(engine::Context& context, const TrackerParams& p, const WarpSurfelsKernel& warp)
      : ctx_(context),
        warp_(warp),
        rows_kernel_(context),
        weight_(p.render.weight),
        max_rows_(p.render.max_rows),
        sqrt_curvature_(static_cast<float>(std::sqrt(p.render.curvature))),
        settings_{p.render.sigma_px, p.render.depth_window_m} {}
  const char* name() const override { return "render_loss"; }
  bool active(const TermFrame&) const override { return weight_ > 0; }

  // The loss compares grey values: the frame's, once per frame.
  void prepare(engine::Recorder&, const TermFrame& f, FrameResult&) override {
    if (!active(f)) return;
    const std::size_t pixels = std::size_t{f.camera.width} * f.camera.height;
    const auto& rgb = f.input->rgb;
    std::vector<float> grey(pixels);
    for (std::size_t i = 0; i < pixels; ++i)
      grey[i] = (rgb[3 * i] + rgb[3 * i + 1] + rgb[3 * i + 2]) / 3.0f;
    ensure(ctx_, grey_, pixels);
    grey_.upload(grey);
  }

  void record(engine::Recorder& rec, const TermFrame& f, const NodeTables& nodes) override {
    const std::uint32_t n = f.surfels.count;
    if (!loss_) loss_ = std::make_unique<RenderLossKernels>(ctx_, f.camera.width, f.camera.height);
    ensure(ctx_, positions_, n);
    ensure(ctx_, normals_, n);
    rec.begin_stage("render_loss");
    rec.copy(*f.surfels.positions, positions_.buffer(), n * sizeof(glm::vec4));
    rec.copy(*f.surfels.normals, normals_.buffer(), n * sizeof(glm::vec4));
    rec.barrier();
    SurfelBuffers warped = f.surfels;
    warped.positions = &positions_.buffer();
    warped.normals = &normals_.buffer();
    warp_.record(rec, warped, nodes);
    loss_->record(rec, f.camera, settings_, n, positions_.buffer(), *f.surfels.colours,
                  grey_.buffer());
    rec.end_stage();
    // The rows at alpha = 1, in the same submission: a row scales with sqrt(alpha) as a whole
    // (render_rows.comp), so collect() applies alpha = weight * stride / N once N is read.
    stride_ = f.stride_for(max_rows_);
    row_count_ = RenderRowsKernel::row_count(n, stride_);
    ensure(ctx_, rows_, std::size_t{row_count_} * kIcpRowFloats);
    rec.begin_stage("render_rows");
    rows_kernel_.record(rec, f.camera, f.surfels, nodes, stride_, 1.0f, sqrt_curvature_,
                        loss_->gradients(), rows_.buffer());
    rec.end_stage();
  }

  TermEvaluation collect() override {
    TermEvaluation e;
    e.key = TermEvaluation::RowKey::none;  // its rows linearise an SSIM loss, not r^2 terms
    const auto [loss, scored] = loss_->loss();
    e.cost = weight_ * loss;
    e.count = static_cast<std::uint32_t>(scored);
    if (scored > 0) {
      e.rows = rows_.download();
      e.rows.resize(std::size_t{row_count_} * kIcpRowFloats);
      scale_rows(e.rows,
                 static_cast<float>(std::sqrt(weight_ * stride_ / static_cast<double>(scored))));
      e.row_count = row_count_;
    }
    return e;
  }

 private:
  engine::Context& ctx_;
  const WarpSurfelsKernel& warp_;
  RenderRowsKernel rows_kernel_;
  double weight_;
  std::uint32_t max_rows_;
  float sqrt_curvature_;
  RenderLossSettings settings_;
  std::unique_ptr<RenderLossKernels> loss_;             // created on first use
  engine::TypedBuffer<glm::vec4> positions_, normals_;  // the warped model of an evaluation
  engine::TypedBuffer<float> grey_, rows_;
  std::uint32_t stride_ = 1, row_count_ = 0;
};

}  // namespace

std::unique_ptr<EnergyTerm> make_render_term(engine::Context& context, const TrackerParams& params,
                                             const WarpSurfelsKernel& warp) {
  return std::make_unique<RenderTerm>(context, params, warp);
}

}  // namespace semsuper::tracker
