#include "semsuper/rosio/sync.h"

#include <algorithm>
#include <cmath>
#include <numeric>

namespace semsuper::rosio {

std::optional<std::size_t> nearest(const std::vector<double>& sorted, double t) {
  if (sorted.empty()) return std::nullopt;
  const auto it = std::lower_bound(sorted.begin(), sorted.end(), t);
  if (it == sorted.begin()) return 0;
  if (it == sorted.end()) return sorted.size() - 1;
  const auto hi = static_cast<std::size_t>(it - sorted.begin());
  return (t - sorted[hi - 1] <= sorted[hi] - t) ? hi - 1 : hi;
}

namespace {
// The permutation that sorts `v` (stable: equal stamps keep their record order).
std::vector<std::size_t> sorted_order(const std::vector<double>& v) {
  std::vector<std::size_t> order(v.size());
  std::iota(order.begin(), order.end(), std::size_t{0});
  std::stable_sort(order.begin(), order.end(),
                   [&](std::size_t a, std::size_t b) { return v[a] < v[b]; });
  return order;
}
}  // namespace

MatchResult match_frames(const std::vector<double>& reference_s,
                         const std::vector<StampStream>& others, double tolerance_s) {
  struct Sorted {
    std::vector<double> stamps;
    std::vector<std::size_t> order;
  };
  std::vector<Sorted> streams;
  for (const auto& s : others) {
    Sorted x;
    x.order = sorted_order(s.stamps_s);
    for (const auto i : x.order) x.stamps.push_back(s.stamps_s[i]);
    streams.push_back(std::move(x));
  }
  MatchResult result;
  const auto ref = sorted_order(reference_s);
  for (std::size_t rank = 0; rank < ref.size(); ++rank) {
    MatchedFrame f;
    f.id = static_cast<std::int64_t>(rank);
    f.reference = ref[rank];
    f.stamp_s = reference_s[ref[rank]];
    bool keep = true;
    for (std::size_t k = 0; k < others.size(); ++k) {
      const auto n = nearest(streams[k].stamps, f.stamp_s);
      const double gap = n ? std::abs(streams[k].stamps[*n] - f.stamp_s) : -1.0;
      if (n && gap <= tolerance_s) {
        f.others.push_back(streams[k].order[*n]);
        continue;
      }
      f.others.push_back(std::nullopt);
      result.reports.push_back({f.id, f.stamp_s, others[k].name, gap, others[k].required});
      keep = keep && !others[k].required;
    }
    if (keep) result.frames.push_back(std::move(f));
  }
  return result;
}

}  // namespace semsuper::rosio
