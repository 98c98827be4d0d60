#include "energy_term.h"

#include <algorithm>

#include "semsuper/tracker/partial_sums.h"

namespace semsuper::tracker {

std::uint32_t TermFrame::stride_for(std::uint32_t max_samples) const {
  return static_cast<std::uint32_t>(
      std::max<std::size_t>(1, (std::size_t{surfels.count} + max_samples - 1) / max_samples));
}

TermEvaluation from_partials(const engine::TypedBuffer<float>& partials, std::uint32_t groups) {
  const auto part = partials.download();
  const auto sums = sum_rows(std::span<const float>(part).first(std::size_t{2} * groups), 2);
  TermEvaluation e;
  e.cost = sums[0];
  e.count = static_cast<std::uint32_t>(sums[1]);
  return e;
}

const engine::Buffer& RowBuffers::next(engine::Context& context, std::size_t floats) {
  current_.reset();
  std::size_t i = 0;  // the first buffer that only the pool holds
  while (i < pool_.size() && pool_[i].use_count() > 1) ++i;
  if (i == pool_.size()) pool_.emplace_back();
  auto& b = pool_[i];
  if (!b || b->count() < floats)
    b = std::make_shared<engine::TypedBuffer<float>>(
        context, std::max(floats, b ? b->count() * 3 / 2 : std::size_t{0}));
  current_ = b;
  return current_->buffer();
}

void RowBuffers::collect(TermEvaluation& e, std::uint32_t row_count) const {
  const std::size_t floats = std::size_t{row_count} * kIcpRowFloats;
  e.row_count = row_count;
  const std::span<const float> view = current_->host_view();
  if (!view.empty()) {
    e.in_place = view.first(floats);
    e.keep = current_;
    return;
  }
  e.rows.resize(floats);  // only the rows written, not the buffer's spare capacity
  current_->buffer().download_bytes(std::as_writable_bytes(std::span<float>(e.rows)));
}

}  // namespace semsuper::tracker
