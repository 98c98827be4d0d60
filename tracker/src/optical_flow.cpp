#include "semsuper/tracker/optical_flow.h"

#include <opencv2/core.hpp>
#include <opencv2/video/tracking.hpp>

#include <algorithm>
#include <cmath>

namespace semsuper::tracker {

namespace {

cv::Mat grey8(std::span<const float> grey, std::uint32_t w, std::uint32_t h) {
  cv::Mat m(static_cast<int>(h), static_cast<int>(w), CV_8UC1);
  for (std::size_t i = 0; i < grey.size(); ++i)
    m.data[i] = static_cast<std::uint8_t>(std::lround(255.0f * std::clamp(grey[i], 0.0f, 1.0f)));
  return m;
}

// A frame with (almost) no texture gives no flow worth trusting: report it instead.
bool blank(const cv::Mat& m) {
  cv::Scalar mean, stddev;
  cv::meanStdDev(m, mean, stddev);
  return stddev[0] < 1.0;
}

cv::Mat flow_of(const cv::Mat& a, const cv::Mat& b, const FlowParams& p) {
  cv::Mat flow;
  if (p.method == FlowParams::Method::farneback) {
    cv::calcOpticalFlowFarneback(a, b, flow, 0.5, 4, 15, 3, 5, 1.1, 0);
  } else {
    const int preset =
        p.preset == FlowParams::Preset::ultrafast
            ? cv::DISOpticalFlow::PRESET_ULTRAFAST
            : (p.preset == FlowParams::Preset::fast ? cv::DISOpticalFlow::PRESET_FAST
                                                    : cv::DISOpticalFlow::PRESET_MEDIUM);
    cv::Ptr<cv::DISOpticalFlow> dis = cv::DISOpticalFlow::create(preset);
    dis->calc(a, b, flow);
  }
  return flow;
}

}  // namespace

FlowMap compute_flow_map(std::span<const float> prev, std::span<const float> cur, std::uint32_t w,
                         std::uint32_t h, std::span<const float> prev_depth_m,
                         std::span<const std::uint8_t> prev_excluded,
                         std::span<const std::uint8_t> cur_excluded, const FlowParams& params) {
  FlowMap out;
  const std::size_t n = std::size_t{w} * h;
  out.texels.assign(n, glm::vec4(0.0f));
  const cv::Mat a = grey8(prev, w, h), b = grey8(cur, w, h);
  if (blank(a) || blank(b)) {
    out.problem =
        blank(b) ? "blank image: no optical flow" : "blank previous image: no optical flow";
    return out;
  }
  const cv::Mat fwd = flow_of(a, b, params), bwd = flow_of(b, a, params);
  const float t2 = params.consistency_px * params.consistency_px;
  for (std::uint32_t y = 0; y < h; ++y)
    for (std::uint32_t x = 0; x < w; ++x) {
      const std::size_t i = std::size_t{y} * w + x;
      const cv::Vec2f f = fwd.at<cv::Vec2f>(static_cast<int>(y), static_cast<int>(x));
      glm::vec4& t = out.texels[i];
      t = glm::vec4(f[0], f[1], prev_depth_m[i], 0.0f);
      if (!(prev_depth_m[i] > 0.0f) || !std::isfinite(f[0]) || !std::isfinite(f[1])) continue;
      if (!prev_excluded.empty() && prev_excluded[i]) continue;
      const long qx = std::lround(static_cast<float>(x) + f[0]),
                 qy = std::lround(static_cast<float>(y) + f[1]);
      if (qx < 0 || qy < 0 || qx >= static_cast<long>(w) || qy >= static_cast<long>(h)) continue;
      const std::size_t j = static_cast<std::size_t>(qy) * w + static_cast<std::size_t>(qx);
      if (!cur_excluded.empty() && cur_excluded[j]) continue;
      const cv::Vec2f g = bwd.at<cv::Vec2f>(static_cast<int>(qy), static_cast<int>(qx));
      const float ex = f[0] + g[0], ey = f[1] + g[1];
      if (ex * ex + ey * ey > t2) continue;
      t.w = 1.0f;
      ++out.valid;
    }
  return out;
}

}  // namespace semsuper::tracker
