#include "semsuper/tracker/optical_flow.h"

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <future>
#include <limits>
#include <optional>
#include <thread>

namespace semsuper::tracker {

namespace {

cv::Mat grey8(std::span<const float> grey, std::uint32_t w, std::uint32_t h) {
  cv::Mat m(static_cast<int>(h), static_cast<int>(w), CV_8UC1);
  // lround(255 clamp(g, 0, 1)) for g >= 0, as a truncation the compiler vectorises.
  for (std::size_t i = 0; i < grey.size(); ++i)
    m.data[i] =
        static_cast<std::uint8_t>(std::min(255.0f, std::max(0.0f, 255.0f * grey[i])) + 0.5f);
  return m;
}

// A frame with (almost) no texture gives no flow worth trusting: report it instead.
bool blank(const cv::Mat& m) {
  cv::Scalar mean, stddev;
  cv::meanStdDev(m, mean, stddev);
  return stddev[0] < 1.0;
}

// `flow` non-empty: the initial flow (DIS refines it; Farneback starts from it). `dis`: the
// caller's DIS estimator (its buffers are reused), null for Farneback.
cv::Mat flow_of(const cv::Mat& a, const cv::Mat& b, cv::DISOpticalFlow* dis, cv::Mat flow = {}) {
  if (!dis) {
    cv::calcOpticalFlowFarneback(a, b, flow, 0.5, 4, 15, 3, 5, 1.1,
                                 flow.empty() ? 0 : cv::OPTFLOW_USE_INITIAL_FLOW);
  } else {
    dis->calc(a, b, flow);
  }
  return flow;
}

// Class shifts are measured on images about this wide (640 px: 1/4; why not 1/8: docs/flow.md).
constexpr int kShiftWidth = 160;

// Per class, the shift of its region from `a` to `b` by phase correlation of the class's
// mean-subtracted pixels on images ~160 px wide (classes by `la` / `lb`, 255 = none).
// Coarse-to-fine flow misses a region that jumps farther than its own structures between frames (a
// band sliding 60 px along itself: DIS and Farneback both return ~0 there); one global shift per
// class does not, and seeds the dense flow.
std::vector<ClassShift> class_shifts(const cv::Mat& a, const cv::Mat& b,
                                     std::span<const std::uint8_t> la,
                                     std::span<const std::uint8_t> lb, float min_px) {
  std::vector<ClassShift> out;
  const int w = a.cols, h = a.rows;
  const int factor = std::max(1, (w + kShiftWidth / 2) / kShiftWidth);
  const cv::Size small(std::max(8, w / factor), std::max(8, h / factor));
  cv::Mat a4, b4;
  cv::resize(a, a4, small, 0, 0, cv::INTER_AREA);
  cv::resize(b, b4, small, 0, 0, cv::INTER_AREA);
  a4.convertTo(a4, CV_32F);
  b4.convertTo(b4, CV_32F);
  const cv::Mat label_a(h, w, CV_8UC1, const_cast<std::uint8_t*>(la.data()));
  const cv::Mat label_b(h, w, CV_8UC1, const_cast<std::uint8_t*>(lb.data()));
  cv::Mat la4, lb4;
  cv::resize(label_a, la4, small, 0, 0, cv::INTER_NEAREST);
  cv::resize(label_b, lb4, small, 0, 0, cv::INTER_NEAREST);
  cv::Mat window;
  cv::createHanningWindow(window, small, CV_32F);
  const int min_pixels = small.area() / 50;
  // Only classes with enough pixels in both images (counted once, not one mask per label).
  std::array<int, 256> count_a{}, count_b{};
  for (const std::uint8_t* p = la4.datastart; p != la4.dataend; ++p) ++count_a[*p];
  for (const std::uint8_t* p = lb4.datastart; p != lb4.dataend; ++p) ++count_b[*p];
  for (int c = 0; c < 255; ++c) {
    if (count_a[c] < min_pixels || count_b[c] < min_pixels) continue;
    const cv::Mat ma = la4 == c, mb = lb4 == c;
    cv::Mat ga(small, CV_32F, cv::Scalar(0)), gb(small, CV_32F, cv::Scalar(0));
    cv::subtract(a4, cv::mean(a4, ma), ga, ma);
    cv::subtract(b4, cv::mean(b4, mb), gb, mb);
    double response = 0;
    const cv::Point2d d = cv::phaseCorrelate(ga, gb, window, &response);
    const ClassShift shift{static_cast<std::uint8_t>(c), static_cast<float>(d.x * w / small.width),
                           static_cast<float>(d.y * h / small.height),
                           static_cast<float>(response)};
    if (std::hypot(shift.dx, shift.dy) < min_px) continue;
    // Kept when the class's pixels match better shifted than in place (a region that changed
    // shape, such as the background behind a moving tool, gives a spurious peak).
    auto mismatch = [&](double sx, double sy) {
      double sum = 0;
      int n = 0;
      for (int y = 0; y < small.height; ++y)
        for (int x = 0; x < small.width; ++x) {
          if (!ma.at<std::uint8_t>(y, x)) continue;
          const int qx = static_cast<int>(std::lround(x + sx)),
                    qy = static_cast<int>(std::lround(y + sy));
          if (qx < 0 || qy < 0 || qx >= small.width || qy >= small.height) continue;
          sum += std::abs(a4.at<float>(y, x) - b4.at<float>(qy, qx));
          ++n;
        }
      return n > min_pixels ? sum / n : std::numeric_limits<double>::infinity();
    };
    if (mismatch(d.x, d.y) < 0.8 * mismatch(0, 0)) out.push_back(shift);
  }
  return out;
}

// Per pixel the candidate flow whose warped `b` matches `a` best (absolute difference over a
// 9x9 window); a tie keeps the earlier candidate.
cv::Mat best_of(const cv::Mat& a, const cv::Mat& b, const std::vector<cv::Mat>& candidates) {
  cv::Mat af;
  a.convertTo(af, CV_32F);
  auto cost = [&](const cv::Mat& f) {
    cv::Mat map(f.size(), CV_32FC2);
    for (int y = 0; y < f.rows; ++y)
      for (int x = 0; x < f.cols; ++x) {
        const cv::Vec2f v = f.at<cv::Vec2f>(y, x);
        map.at<cv::Vec2f>(y, x) =
            cv::Vec2f(static_cast<float>(x) + v[0], static_cast<float>(y) + v[1]);
      }
    cv::Mat warped, d;
    cv::remap(b, warped, map, cv::noArray(), cv::INTER_LINEAR, cv::BORDER_REPLICATE);
    warped.convertTo(warped, CV_32F);
    cv::absdiff(af, warped, d);
    cv::boxFilter(d, d, -1, cv::Size(9, 9));
    return d;
  };
  std::vector<cv::Mat> costs;
  for (const auto& c : candidates) costs.push_back(cost(c));
  cv::Mat out = candidates[0].clone();
  for (int y = 0; y < a.rows; ++y)
    for (int x = 0; x < a.cols; ++x) {
      std::size_t best = 0;
      for (std::size_t k = 1; k < costs.size(); ++k)
        if (costs[k].at<float>(y, x) < costs[best].at<float>(y, x)) best = k;
      out.at<cv::Vec2f>(y, x) = candidates[best].at<cv::Vec2f>(y, x);
    }
  return out;
}

// The flow with its candidates: per pixel the one whose warped `b` matches `a` best (best_of):
// plain flow, flow seeded by the class shifts, the class shift.
cv::Mat seeded_flow(const cv::Mat& a, const cv::Mat& b, std::span<const std::uint8_t> la,
                    const std::vector<ClassShift>& shifts, float sign, cv::DISOpticalFlow* dis) {
  const cv::Mat plain = flow_of(a, b, dis);
  cv::Mat shift(a.size(), CV_32FC2, cv::Scalar(0, 0));
  for (int y = 0; y < a.rows; ++y)
    for (int x = 0; x < a.cols; ++x) {
      const std::uint8_t c = la[static_cast<std::size_t>(y) * a.cols + x];
      for (const auto& s : shifts)
        if (s.label == c) shift.at<cv::Vec2f>(y, x) = cv::Vec2f(sign * s.dx, sign * s.dy);
    }
  const cv::Mat seeded = flow_of(a, b, dis, shift.clone());
  return best_of(a, b, {plain, seeded, shift});
}

// The dominant shift of the whole image from `a` to `b` (pixels; valid pixels by the masks,
// 1 = use, either may be empty), or nothing. Phase correlation of the mean-subtracted valid
// pixels on images ~80 and ~160 px wide (on weak, noisy texture 160 px lost the peak where 80
// found it; docs/flow.md), the candidate that matches the valid pixels best at 160 px, kept when
// that is clearly better than in place (as for class shifts).
std::optional<cv::Point2d> global_shift(const cv::Mat& a, const cv::Mat& b, const cv::Mat& valid_a,
                                        const cv::Mat& valid_b, float min_px) {
  const int w = a.cols, h = a.rows;
  struct Level {
    cv::Mat a, b, ma, mb;
  };
  auto level = [&](int width) {
    Level l;
    const int factor = std::max(1, (w + width / 2) / width);
    const cv::Size small(std::max(8, w / factor), std::max(8, h / factor));
    cv::resize(a, l.a, small, 0, 0, cv::INTER_AREA);
    cv::resize(b, l.b, small, 0, 0, cv::INTER_AREA);
    l.a.convertTo(l.a, CV_32F);
    l.b.convertTo(l.b, CV_32F);
    cv::resize(valid_a, l.ma, small, 0, 0, cv::INTER_NEAREST);
    cv::resize(valid_b, l.mb, small, 0, 0, cv::INTER_NEAREST);
    return l;
  };
  const Level fine = level(kShiftWidth), coarse = level(kShiftWidth / 2);
  std::vector<cv::Point2d> candidates;
  for (const Level* l : {&coarse, &fine}) {
    // At least a quarter of the image valid in both.
    const auto quarter = static_cast<int>(l->a.total() / 4);
    if (cv::countNonZero(l->ma) < quarter || cv::countNonZero(l->mb) < quarter) continue;
    cv::Mat ga(l->a.size(), CV_32F, cv::Scalar(0)), gb(l->b.size(), CV_32F, cv::Scalar(0));
    cv::subtract(l->a, cv::mean(l->a, l->ma), ga, l->ma);
    cv::subtract(l->b, cv::mean(l->b, l->mb), gb, l->mb);
    cv::Mat window;
    cv::createHanningWindow(window, l->a.size(), CV_32F);
    const cv::Point2d d = cv::phaseCorrelate(ga, gb, window);
    candidates.emplace_back(d.x * w / l->a.cols, d.y * h / l->a.rows);
  }
  // Mean absolute difference of the valid pixels of `a` and where the shift takes them in `b`.
  auto mismatch = [&](const cv::Point2d& d) {
    const double sx = d.x * fine.a.cols / w, sy = d.y * fine.a.rows / h;
    double sum = 0;
    std::size_t n = 0;
    for (int y = 0; y < fine.a.rows; ++y)
      for (int x = 0; x < fine.a.cols; ++x) {
        if (!fine.ma.at<std::uint8_t>(y, x)) continue;
        const int qx = static_cast<int>(std::lround(x + sx)),
                  qy = static_cast<int>(std::lround(y + sy));
        if (qx < 0 || qy < 0 || qx >= fine.a.cols || qy >= fine.a.rows) continue;
        if (!fine.mb.at<std::uint8_t>(qy, qx)) continue;
        sum += std::abs(fine.a.at<float>(y, x) - fine.b.at<float>(qy, qx));
        ++n;
      }
    // At least a tenth of the image overlapping.
    return n * 10 >= fine.a.total() ? sum / static_cast<double>(n)
                                    : std::numeric_limits<double>::infinity();
  };
  std::optional<cv::Point2d> best;
  double best_cost = 0.8 * mismatch({0, 0});
  for (const auto& d : candidates) {
    if (std::hypot(d.x, d.y) < min_px) continue;
    const double c = mismatch(d);
    if (c < best_cost) {
      best = d;
      best_cost = c;
    }
  }
  return best;
}

// std::lround(v) (half away from zero) for |v| < 2^31, inline: the consistency check calls it
// twice a pixel, and the library call was most of its time. v - trunc(v) is exact in float.
inline long round_half_away(float v) {
  const long t = static_cast<long>(v);
  const float frac = v - static_cast<float>(t);
  return t + (frac >= 0.5f ? 1 : 0) - (frac <= -0.5f ? 1 : 0);
}

// The forward-backward check: texel i gets (f, depth, 1) when pixel i has depth, is tissue,
// and f lands on tissue inside the image where the backward flow returns within `max_px`.
struct Check {
  std::size_t valid = 0, candidates = 0;  // consistent pixels; pixels with depth, not excluded
  float fail_share() const {
    return candidates ? 1.0f - static_cast<float>(valid) / static_cast<float>(candidates) : 0.0f;
  }
};
Check check(const cv::Mat& fwd, const cv::Mat& bwd, std::uint32_t w, std::uint32_t h,
            std::span<const float> prev_depth_m, std::span<const std::uint8_t> prev_excluded,
            std::span<const std::uint8_t> cur_excluded, float max_px,
            std::vector<glm::vec4>& texels) {
  const float t2 = max_px * max_px;
  // Rows in parallel (OpenCV's pool), each counting its own valid pixels.
  std::vector<std::uint32_t> row_valid(h, 0), row_candidates(h, 0);
  cv::parallel_for_(cv::Range(0, static_cast<int>(h)), [&](const cv::Range& rows) {
    // The target (x, y) + f must land in the image: x + f > -0.5 and < w - 0.5 is what
    // lround(x + f) in [0, w) means, and keeps round_half_away in its range.
    const float max_x = static_cast<float>(w) - 0.5f, max_y = static_cast<float>(h) - 0.5f;
    for (int y = rows.start; y < rows.end; ++y) {
      const cv::Vec2f* frow = fwd.ptr<cv::Vec2f>(y);
      for (std::uint32_t x = 0; x < w; ++x) {
        const std::size_t i = static_cast<std::size_t>(y) * w + x;
        const cv::Vec2f f = frow[x];
        const float depth = prev_depth_m[i];
        glm::vec4& t = texels[i];
        t = glm::vec4(f[0], f[1], depth, 0.0f);
        if (!(depth > 0.0f)) continue;
        if (!prev_excluded.empty() && prev_excluded[i]) continue;
        ++row_candidates[static_cast<std::size_t>(y)];
        const float px = static_cast<float>(x) + f[0], py = static_cast<float>(y) + f[1];
        // Also false for NaN; an infinite flow fails one side.
        if (!(px > -0.5f && px < max_x && py > -0.5f && py < max_y)) continue;
        const long qx = round_half_away(px), qy = round_half_away(py);
        const std::size_t j = static_cast<std::size_t>(qy) * w + static_cast<std::size_t>(qx);
        if (!cur_excluded.empty() && cur_excluded[j]) continue;
        const cv::Vec2f g = bwd.ptr<cv::Vec2f>(static_cast<int>(qy))[qx];
        const float ex = f[0] + g[0], ey = f[1] + g[1];
        if (ex * ex + ey * ey > t2) continue;
        t.w = 1.0f;
        ++row_valid[static_cast<std::size_t>(y)];
      }
    }
  });
  Check c;
  for (std::uint32_t y = 0; y < h; ++y) c.valid += row_valid[y], c.candidates += row_candidates[y];
  return c;
}

// Escalation's shift below this is no large motion (pixels).
constexpr float kMinGlobalShiftPx = 4.0f;

const char* flow_name(const FlowParams& p) {
  if (p.method == FlowParams::Method::farneback) return "farneback";
  switch (p.preset) {
    case FlowParams::Preset::ultrafast:
      return "ultrafast";
    case FlowParams::Preset::fast:
      return "fast";
    case FlowParams::Preset::medium:
      return "medium";
  }
  return "fast";
}

}  // namespace

int finest_scale_for(const FlowParams& params, std::uint32_t width) {
  if (params.finest_scale >= 0) return params.finest_scale;
  const double level = std::round(std::log2(std::max(1u, width) / 320.0));
  return static_cast<int>(std::clamp(level, 0.0, 4.0));
}

struct OpticalFlow::Impl {
  FlowParams params;
  // DIS estimators; null: Farneback. Estimator 0 computes every flow once it has been given a
  // seed: DIS keeps the last initial flow it was given and uses it in every later call, and that
  // memory tracks `room` better (docs/flow.md). Until then a flow depends on its images only,
  // and estimator 1 computes the backward flow at the same time as 0 the forward one.
  // Estimators 2 and 3 compute the escalated flows (forward, backward), always seeded, so that
  // an escalation leaves no seed in estimator 0's memory.
  cv::Ptr<cv::DISOpticalFlow> dis[4];
  bool seeded = false;
  cv::Size size;  // of the images the estimators have seen

  // OpenCV's DIS keeps state from the first image size it sees (a call at another size after
  // it differs from a fresh estimator's by pixels): a new size gets new estimators.
  cv::DISOpticalFlow* estimator(cv::Size images, int direction) {
    if (params.method != FlowParams::Method::dis) return nullptr;
    if (images != size) {
      for (auto& d : dis) d.release();
      seeded = false;
    }
    size = images;
    auto& d = dis[direction];
    if (!d) {
      d = cv::DISOpticalFlow::create(params.preset == FlowParams::Preset::ultrafast
                                         ? cv::DISOpticalFlow::PRESET_ULTRAFAST
                                         : (params.preset == FlowParams::Preset::fast
                                                ? cv::DISOpticalFlow::PRESET_FAST
                                                : cv::DISOpticalFlow::PRESET_MEDIUM));
      d->setFinestScale(finest_scale_for(params, static_cast<std::uint32_t>(images.width)));
      if (params.refine_iterations >= 0)
        d->setVariationalRefinementIterations(params.refine_iterations);
      if (params.patch_stride > 0)
        d->setPatchStride(std::min(static_cast<int>(params.patch_stride), d->getPatchSize()));
    }
    return d.get();
  }
};

OpticalFlow::OpticalFlow(const FlowParams& params) : impl_(std::make_unique<Impl>()) {
  impl_->params = params;
}

OpticalFlow::~OpticalFlow() = default;

FlowMap compute_flow_map(std::span<const float> prev, std::span<const float> cur, std::uint32_t w,
                         std::uint32_t h, std::span<const float> prev_depth_m,
                         std::span<const std::uint8_t> prev_excluded,
                         std::span<const std::uint8_t> cur_excluded, const FlowParams& params,
                         std::span<const std::uint8_t> prev_labels,
                         std::span<const std::uint8_t> cur_labels) {
  return OpticalFlow(params).compute(prev, cur, w, h, prev_depth_m, prev_excluded, cur_excluded,
                                     prev_labels, cur_labels);
}

FlowMap OpticalFlow::compute(std::span<const float> prev, std::span<const float> cur,
                             std::uint32_t w, std::uint32_t h, std::span<const float> prev_depth_m,
                             std::span<const std::uint8_t> prev_excluded,
                             std::span<const std::uint8_t> cur_excluded,
                             std::span<const std::uint8_t> prev_labels,
                             std::span<const std::uint8_t> cur_labels) {
  const FlowParams& params = impl_->params;
  FlowMap out;
  const std::size_t n = std::size_t{w} * h;
  out.texels.assign(n, glm::vec4(0.0f));
  const cv::Mat a = grey8(prev, w, h), b = grey8(cur, w, h);
  if (blank(a) || blank(b)) {
    out.problem =
        blank(b) ? "blank image: no optical flow" : "blank previous image: no optical flow";
    return out;
  }
  cv::DISOpticalFlow* dis_fwd = impl_->estimator(a.size(), 0);
  const bool labelled =
      params.class_shift_px > 0 && prev_labels.size() == n && cur_labels.size() == n;
  if (labelled) out.shifts = class_shifts(a, b, prev_labels, cur_labels, params.class_shift_px);
  if (!out.shifts.empty()) impl_->seeded = true;
  // Unseeded: the backward flow on a second thread while this one computes the forward flow,
  // with the same result as one after the other on one estimator.
  const bool at_once = dis_fwd && !impl_->seeded && std::thread::hardware_concurrency() >= 2;
  cv::DISOpticalFlow* dis_bwd = at_once ? impl_->estimator(a.size(), 1) : dis_fwd;
  cv::Mat fwd, bwd;
  auto backward = [&] {
    bwd = out.shifts.empty() ? flow_of(b, a, dis_bwd)
                             : seeded_flow(b, a, cur_labels, out.shifts, -1.0f, dis_bwd);
  };
  // std::async's future waits in its destructor, so a throw here still joins the thread; get()
  // rethrows the backward flow's exception.
  std::future<void> backward_done;
  if (at_once) backward_done = std::async(std::launch::async, backward);
  fwd = out.shifts.empty() ? flow_of(a, b, dis_fwd)
                           : seeded_flow(a, b, prev_labels, out.shifts, 1.0f, dis_fwd);
  if (backward_done.valid())
    backward_done.get();
  else
    backward();
  const Check plain = check(fwd, bwd, w, h, prev_depth_m, prev_excluded, cur_excluded,
                            params.consistency_px, out.texels);
  out.valid = plain.valid;
  out.used = flow_name(params);
  out.fb_fail_share = plain.fail_share();
  if (!(out.fb_fail_share > params.escalate_fail_share)) return out;

  // Large motion: the whole image's dominant shift seeds the flow again (estimators 2 and 3, the
  // two directions at once), per pixel against the plain flow (best_of). Not against the shift
  // itself, as class shifts are: a constant flow passes the check both ways, wherever it is wrong.
  const auto t0 = std::chrono::steady_clock::now();
  const auto elapsed = [&] {
    return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  };
  cv::Mat valid_a(a.size(), CV_8UC1), valid_b(a.size(), CV_8UC1);
  for (std::size_t i = 0; i < n; ++i) {
    valid_a.data[i] = prev_depth_m[i] > 0.0f && (prev_excluded.empty() || !prev_excluded[i]);
    valid_b.data[i] = cur_excluded.empty() || !cur_excluded[i];
  }
  const auto d = global_shift(a, b, valid_a, valid_b, kMinGlobalShiftPx);
  if (!d) {
    out.used += ":no-global-shift";
    out.escalation_ms = elapsed();
    return out;
  }
  out.global_dx = static_cast<float>(d->x);
  out.global_dy = static_cast<float>(d->y);
  const cv::Mat shift_fwd(a.size(), CV_32FC2, cv::Scalar(d->x, d->y)),
      shift_bwd(a.size(), CV_32FC2, cv::Scalar(-d->x, -d->y));
  cv::DISOpticalFlow* dis_esc_fwd = impl_->estimator(a.size(), 2);
  cv::DISOpticalFlow* dis_esc_bwd =
      std::thread::hardware_concurrency() >= 2 ? impl_->estimator(a.size(), 3) : dis_esc_fwd;
  cv::Mat esc_fwd, esc_bwd;
  auto escalated_backward = [&] {
    esc_bwd = best_of(b, a, {bwd, flow_of(b, a, dis_esc_bwd, shift_bwd.clone())});
  };
  std::future<void> escalated_backward_done;
  if (dis_esc_bwd != dis_esc_fwd)
    escalated_backward_done = std::async(std::launch::async, escalated_backward);
  esc_fwd = best_of(a, b, {fwd, flow_of(a, b, dis_esc_fwd, shift_fwd.clone())});
  if (escalated_backward_done.valid())
    escalated_backward_done.get();
  else
    escalated_backward();
  std::vector<glm::vec4> texels(n);
  const Check escalated = check(esc_fwd, esc_bwd, w, h, prev_depth_m, prev_excluded, cur_excluded,
                                params.consistency_px, texels);
  out.escalated_fail_share = escalated.fail_share();
  // Kept unless clearly less consistent: a shift was found and verified, and where the class
  // shifts already seeded the cheap flow both can pass the check on as many pixels while the
  // escalated one is far nearer (docs/flow.md: a jump scene 64.4 -> 10.6 px).
  if (10 * escalated.valid >= 9 * plain.valid) {
    out.texels = std::move(texels);
    out.valid = escalated.valid;
    out.used = "escalated:global-shift";
  } else {
    out.used += ":escalation-not-better";
  }
  out.escalation_ms = elapsed();
  return out;
}

}  // namespace semsuper::tracker
