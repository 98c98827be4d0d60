#include <cmath>
#include <limits>
#include <numeric>
#include <unordered_map>

#include "semsuper/eval/metrics.h"

namespace semsuper::eval {

namespace {

// For every point of gt, the index of the prediction's point with the same id, or -1.
std::vector<std::int64_t> pair_points(const io::Tracks& gt, const io::Tracks& pred) {
  std::unordered_map<std::int64_t, std::int64_t> by_id;
  for (std::size_t q = 0; q < pred.point_count; ++q)
    by_id.emplace(pred.point_id(q), static_cast<std::int64_t>(q));
  std::vector<std::int64_t> pair(gt.point_count, -1);
  for (std::size_t p = 0; p < gt.point_count; ++p)
    if (const auto it = by_id.find(gt.point_id(p)); it != by_id.end()) pair[p] = it->second;
  return pair;
}

// Calls f(frame index in gt, point, error) for every scored entry.
template <class F>
void for_each_scored(const io::Tracks& gt, const io::Tracks& pred, const std::vector<bool>* points,
                     const ScoreRule& rule, F&& f, std::size_t* missing = nullptr) {
  const auto pair = pair_points(gt, pred);
  for (std::size_t p = 0; p < gt.point_count; ++p) {
    if (points && (p >= points->size() || !(*points)[p])) continue;
    const std::int64_t q = pair[p];
    bool first = !rule.include_first_frame;
    for (std::size_t fi = 0; fi < gt.frame_ids.size(); ++fi) {
      const auto& g = gt.at(fi, p);
      if (!g.visible) continue;
      if (first) {  // by default the frame where the point is handed to the tracker is not scored
        first = false;
        continue;
      }
      const auto pf = pred.frame_index(gt.frame_ids[fi]);
      if (pf < 0 || q < 0 ||
          is_missing(pred.at(static_cast<std::size_t>(pf), static_cast<std::size_t>(q)))) {
        if (missing) ++*missing;
        continue;
      }
      const auto& e = pred.at(static_cast<std::size_t>(pf), static_cast<std::size_t>(q));
      f(fi, p, std::hypot(static_cast<double>(e.x) - g.x, static_cast<double>(e.y) - g.y));
    }
  }
}

ErrorStats stats_of(const std::vector<double>& e) {
  ErrorStats s;
  s.count = e.size();
  if (e.empty()) return s;  // no value: NaN, written as null
  s.mean = std::accumulate(e.begin(), e.end(), 0.0) / static_cast<double>(e.size());
  double var = 0;
  for (double v : e) var += (v - s.mean) * (v - s.mean);
  s.stddev = std::sqrt(var / static_cast<double>(e.size()));
  return s;
}

}  // namespace

const char* ScoreRule::describe() const {
  return include_first_frame
             ? "every visible ground-truth entry, each point's first visible frame included "
               "(--include-first-frame); predictions invisible at (0, 0) are missing (not scored)"
             : "visible ground-truth entries after each point's first visible frame; "
               "predictions invisible at (0, 0) are missing (not scored)";
}

bool is_missing(const io::TrackPoint& q) {
  return !q.visible && q.x == 0.0f && q.y == 0.0f;
}

ErrorStats reprojection_error(const io::Tracks& gt, const io::Tracks& pred,
                              const std::vector<bool>* points, const ScoreRule& rule) {
  std::vector<double> e;
  for_each_scored(gt, pred, points, rule,
                  [&](std::size_t, std::size_t, double d) { e.push_back(d); });
  return stats_of(e);
}

std::vector<double> per_frame_reprojection_error(const io::Tracks& gt, const io::Tracks& pred,
                                                 std::vector<std::size_t>* counts,
                                                 const std::vector<bool>* points,
                                                 const ScoreRule& rule) {
  std::vector<double> sum(gt.frame_ids.size(), 0.0);
  std::vector<std::size_t> n(gt.frame_ids.size(), 0);
  for_each_scored(gt, pred, points, rule, [&](std::size_t f, std::size_t, double d) {
    sum[f] += d;
    ++n[f];
  });
  for (std::size_t f = 0; f < sum.size(); ++f)
    sum[f] = n[f] ? sum[f] / static_cast<double>(n[f]) : 0.0;
  if (counts) *counts = n;
  return sum;
}

std::vector<ErrorStats> per_point_reprojection_error(const io::Tracks& gt, const io::Tracks& pred,
                                                     const ScoreRule& rule) {
  std::vector<std::vector<double>> e(gt.point_count);
  for_each_scored(gt, pred, nullptr, rule,
                  [&](std::size_t, std::size_t p, double d) { e[p].push_back(d); });
  std::vector<ErrorStats> out;
  for (const auto& v : e) out.push_back(stats_of(v));
  return out;
}

std::size_t missing_predictions(const io::Tracks& gt, const io::Tracks& pred,
                                const ScoreRule& rule) {
  std::size_t missing = 0;
  for_each_scored(
      gt, pred, nullptr, rule, [](std::size_t, std::size_t, double) {}, &missing);
  return missing;
}

std::vector<std::int64_t> unmatched_point_ids(const io::Tracks& gt, const io::Tracks& pred) {
  const auto pair = pair_points(gt, pred);
  std::vector<std::int64_t> out;
  for (std::size_t p = 0; p < gt.point_count; ++p)
    if (pair[p] < 0) out.push_back(gt.point_id(p));
  return out;
}

std::vector<bool> near_boundary_points(const io::Tracks& gt, double threshold_px) {
  std::vector<bool> near;
  if (gt.boundary_distance_px.size() != gt.point_count) return near;
  for (float d : gt.boundary_distance_px) near.push_back(d < threshold_px);
  return near;
}

}  // namespace semsuper::eval
