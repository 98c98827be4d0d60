// The semantic morphing loss (paper eq. 6): per frame the nearest boundary pixel of every class
// present in the frame (nearest_boundary), per evaluation morph_terms: the frame's first evaluation
// marks the samples that are not deep inside their region, the later ones visit only those.
#include <algorithm>
#include <cmath>

#include "energy_term.h"
#include "semsuper/tracker/morph_terms.h"
#include "semsuper/tracker/nearest_boundary.h"

namespace semsuper::tracker {

namespace {

class MorphTerm final : public EnergyTerm {
 public:
  MorphTerm(engine::Context& context, const TrackerParams& p)
      : ctx_(context),
        kernel_(context),
        weight_(p.semantic.morph_weight),
        max_samples_(p.semantic.max_morph_samples),
        reach_px_(static_cast<std::uint32_t>(std::ceil(p.semantic.morph_max_offset_px)) + 1),
        row_pairs_(context, 1) {
    settings_ = {static_cast<float>(std::sqrt(p.semantic.morph_weight)),
                 static_cast<float>(p.semantic.morph_dead_zone_px2),
                 static_cast<float>(p.semantic.morph_max_behind_m),
                 static_cast<float>(p.semantic.morph_edge_offset_px),
                 p.semantic.morph_soft_labels,
                 static_cast<float>(p.semantic.morph_max_offset_px)};
  }
  const char* name() const override { return "morph_terms"; }
  bool active(const TermFrame& f) const override { return weight_ > 0 && f.maps.class_groups > 0; }

  void prepare(engine::Recorder& rec, const TermFrame& f, FrameResult&) override {
    listed_ = false;  // this frame's candidates are marked by its first evaluation
    if (!active(f) || f.index == 0) return;  // frame 0 initialises: nothing to solve
    if (!nearest_)
      nearest_ =
          std::make_unique<NearestBoundaryKernel>(ctx_, f.camera.width, f.camera.height, reach_px_);
    // Maps only for the classes the frame's labels hold (an absent class has no boundary).
    slots_ = f.labels.empty() ? ClassSlots::all(f.class_count)
                              : ClassSlots::present(f.labels, f.class_count);
    settings_.class_slots = slots_.packed;
    rec.begin_stage("nearest_boundary");
    nearest_->record(rec, *f.maps.labels, slots_);
    rec.end_stage();
  }

  void record(engine::Recorder& rec, const TermFrame& f, const NodeTables& nodes) override {
    const std::uint32_t stride = f.stride_for(max_samples_);
    samples_ = MorphTermsKernel::sample_count(f.surfels.count, stride);
    MorphSamples visit;
    if (listed_) {
      visit.list = &list_.buffer();
      visit.listed = listed_count_;
    } else {
      ensure(ctx_, marks_, samples_);
      visit.mark = &marks_.buffer();
    }
    marking_ = !listed_;
    const std::uint32_t n = listed_ ? listed_count_ : samples_;
    groups_ = kernel_.group_count(n);
    ensure(ctx_, rows_, std::size_t{2} * std::max(n, 1u) * kIcpRowFloats);
    ensure(ctx_, partials_, std::size_t{std::max(groups_, 1u)} * 2);
    rec.begin_stage("morph_terms");
    kernel_.record(rec, f.camera, f.surfels, nodes, f.maps, nearest_->result(0),
                   nearest_->result(slots_.groups > 1 ? 1 : 0), stride, settings_, rows_.buffer(),
                   partials_.buffer(), row_pairs_.buffer(), visit);
    rec.end_stage();
  }

  TermEvaluation collect() override {
    if (marking_) {  // the candidates for the frame's later evaluations, in sample order
      const auto marks = marks_.download();
      std::vector<std::uint32_t> list;
      for (std::uint32_t k = 0; k < samples_; ++k)
        if (marks[k] != 0) list.push_back(k);
      listed_count_ = static_cast<std::uint32_t>(list.size());
      ensure(ctx_, list_, std::max<std::size_t>(list.size(), 1));
      if (!list.empty()) list_.upload(list);
      listed_ = true;
      marking_ = false;
    }
    TermEvaluation e = from_partials(partials_, groups_);
    // Only the pairs written, sorted by sample: deterministic whatever the atomic order.
    const std::uint32_t pairs = row_pairs_.download()[0];
    std::vector<float> written(std::size_t{2} * pairs * kIcpRowFloats);
    rows_.buffer().download_bytes(std::as_writable_bytes(std::span<float>(written)));
    e.rows = MorphTermsKernel::sorted_rows(std::move(written), pairs);
    e.row_count = 2 * pairs;
    e.key = TermEvaluation::RowKey::sample;
    return e;
  }

 private:
  engine::Context& ctx_;
  MorphTermsKernel kernel_;
  double weight_;
  std::uint32_t max_samples_, reach_px_;
  MorphSettings settings_;
  std::unique_ptr<NearestBoundaryKernel> nearest_;  // sized by the first frame it prepares
  ClassSlots slots_;                                // this frame's classes in the maps
  engine::TypedBuffer<float> rows_, partials_;
  engine::TypedBuffer<std::uint32_t> row_pairs_, marks_, list_;
  std::uint32_t groups_ = 0, samples_ = 0, listed_count_ = 0;
  bool listed_ = false, marking_ = false;  // the list holds this frame's candidates; marks due
};

}  // namespace

std::unique_ptr<EnergyTerm> make_morph_term(engine::Context& context, const TrackerParams& params) {
  return std::make_unique<MorphTerm>(context, params);
}

}  // namespace semsuper::tracker
