// The point-to-plane ICP term (paper eq. 3), JSD-weighted with semantics (eq. 4): icp_terms.
#include <cmath>

#include "energy_term.h"
#include "semsuper/tracker/icp_terms.h"

namespace semsuper::tracker {

namespace {

class IcpTerm final : public EnergyTerm {
 public:
  IcpTerm(engine::Context& context, const TrackerParams& p)
      : ctx_(context),
        kernel_(context),
        max_samples_(p.solver.max_correspondences),
        mode_(p.semantic.icp) {
    base_.max_distance_m = static_cast<float>(p.solver.icp_max_distance_m);
    base_.min_normal_cos = static_cast<float>(std::cos(p.solver.icp_max_normal_angle_rad));
    base_.sqrt_weight = static_cast<float>(std::sqrt(p.solver.icp_weight));
    base_.jsd_scale = static_cast<float>(p.semantic.jsd_scale);
  }
  const char* name() const override { return "icp_terms"; }
  bool active(const TermFrame&) const override { return true; }  // its pairs decide tracking

  void record(engine::Recorder& rec, const TermFrame& f, const NodeTables& nodes) override {
    const std::uint32_t stride = f.stride_for(max_samples_);
    row_count_ = IcpTermsKernel::row_count(f.surfels.count, stride);
    groups_ = kernel_.group_count(row_count_);
    const engine::Buffer& rows = rows_.next(ctx_, std::size_t{row_count_} * kIcpRowFloats);
    ensure(ctx_, partials_, std::size_t{groups_} * 2);
    IcpSettings s = base_;
    // Semantic weighting only where this frame has scores to weigh by.
    s.semantic = mode_ != SemanticIcp::none && f.maps.class_groups > 0 ? mode_ : SemanticIcp::none;
    rec.begin_stage("icp_terms");
    kernel_.record(rec, f.camera, f.surfels, nodes, f.maps, stride, s, rows, partials_.buffer());
    rec.end_stage();
  }

  TermEvaluation collect() override {
    TermEvaluation e = from_partials(partials_, groups_);
    rows_.collect(e, row_count_);
    return e;
  }

 private:
  engine::Context& ctx_;
  IcpTermsKernel kernel_;
  std::uint32_t max_samples_;
  SemanticIcp mode_;
  IcpSettings base_;
  RowBuffers rows_;
  engine::TypedBuffer<float> partials_;
  std::uint32_t row_count_ = 0, groups_ = 0;
};

}  // namespace

std::unique_ptr<EnergyTerm> make_icp_term(engine::Context& context, const TrackerParams& params) {
  return std::make_unique<IcpTerm>(context, params);
}

}  // namespace semsuper::tracker
