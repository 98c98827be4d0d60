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

}  // namespace semsuper::tracker
