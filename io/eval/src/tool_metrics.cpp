#include "semsuper/eval/tool_metrics.h"

#include <cmath>
#include <map>
#include <stdexcept>

namespace semsuper::eval {

namespace {

ErrorStats stats(const std::vector<double>& v) {
  ErrorStats s;
  s.count = v.size();
  if (v.empty()) return s;
  double sum = 0;
  for (const double x : v) sum += x;
  s.mean = sum / static_cast<double>(v.size());
  double var = 0;
  for (const double x : v) var += (x - s.mean) * (x - s.mean);
  s.stddev = std::sqrt(var / static_cast<double>(v.size()));
  return s;
}

const tool::ToolPose& truth_of(const tool::ToolFrame& f) {
  const auto it = f.estimates.find("truth");
  if (it != f.estimates.end()) return it->second;
  if (f.estimates.empty())
    throw std::runtime_error("ground-truth frame " + std::to_string(f.frame) + " has no pose");
  return f.estimates.begin()->second;
}

}  // namespace

ToolTipScore score_tool_tips(const tool::ToolTrack& gt, const tool::ToolTrack& pred,
                             const std::string& estimate, std::size_t after_return_frames) {
  ToolTipScore s;
  s.estimate = estimate;
  std::map<std::int64_t, const tool::ToolFrame*> by_id;
  for (const auto& f : pred.frames) by_id[f.frame] = &f;
  bool any = false;
  for (const auto& f : pred.frames) any = any || f.estimates.count(estimate);
  if (!any) throw std::runtime_error("the prediction has no '" + estimate + "' estimate");
  std::vector<double> mm, px, mm_back, px_back;
  bool was_out = false;
  std::size_t since_return = 0;
  for (const auto& g : gt.frames) {
    const bool visible = g.tool_pixels != 0;
    if (!visible) {
      was_out = true;
      since_return = 0;
    }
    const auto it = by_id.find(g.frame);
    if (it == by_id.end() || !it->second->estimates.count(estimate)) {
      ++s.missing;
      continue;
    }
    const auto& t = truth_of(g);
    const auto& p = it->second->estimates.at(estimate);
    ToolTipError e;
    e.frame = g.frame;
    e.visible = visible;
    e.mm = 1000 * (p.tip_camera_m - t.tip_camera_m).norm();
    e.px = (p.tip_px - t.tip_px).norm();
    s.frames.push_back(e);
    if (!visible) continue;
    mm.push_back(e.mm);
    px.push_back(e.px);
    if (was_out && since_return < after_return_frames) {
      mm_back.push_back(e.mm);
      px_back.push_back(e.px);
      ++since_return;
    }
  }
  s.mm = stats(mm);
  s.px = stats(px);
  s.mm_after_return = stats(mm_back);
  s.px_after_return = stats(px_back);
  return s;
}

}  // namespace semsuper::eval
