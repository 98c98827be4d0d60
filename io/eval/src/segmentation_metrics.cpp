#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "semsuper/eval/metrics.h"

namespace semsuper::eval {

std::vector<float> distances_to(const std::vector<std::uint8_t>& a,
                                const std::vector<std::uint8_t>& b, std::uint32_t w,
                                std::uint32_t h) {
  // distanceTransform measures to the nearest zero pixel: zeros where b is.
  cv::Mat not_b(static_cast<int>(h), static_cast<int>(w), CV_8UC1);
  for (std::size_t i = 0; i < b.size(); ++i) not_b.data[i] = b[i] ? 0 : 255;
  cv::Mat dist;
  cv::distanceTransform(not_b, dist, cv::DIST_L2, cv::DIST_MASK_PRECISE, CV_32F);
  std::vector<float> out;
  for (std::size_t i = 0; i < a.size(); ++i)
    if (a[i]) out.push_back(dist.ptr<float>()[i]);
  return out;
}

void SegmentationScorer::add(const std::vector<std::uint8_t>& gt,
                             const std::vector<std::uint8_t>& pred, std::uint32_t w,
                             std::uint32_t h) {
  const std::size_t n = std::size_t{w} * h;
  if (gt.size() != n || pred.size() != n)
    throw std::invalid_argument("segmentation scores: label maps of different sizes");
  ++frames_;
  for (std::uint32_t c = 0; c < classes_; ++c) {
    std::vector<std::uint8_t> in_gt(n), in_pred(n);
    bool any_gt = false, any_pred = false;
    for (std::size_t i = 0; i < n; ++i) {
      in_gt[i] = gt[i] == c;
      in_pred[i] = pred[i] == c;
      any_gt = any_gt || in_gt[i];
      any_pred = any_pred || in_pred[i];
      acc_[c].tp += in_gt[i] && in_pred[i];
      acc_[c].fp += !in_gt[i] && in_pred[i];
      acc_[c].fn += in_gt[i] && !in_pred[i];
    }
    if (!any_gt && !any_pred) continue;
    if (any_gt != any_pred) {
      ++acc_[c].one;
      continue;
    }
    auto d = distances_to(in_gt, in_pred, w, h);
    const auto e = distances_to(in_pred, in_gt, w, h);
    d.insert(d.end(), e.begin(), e.end());
    const double hd = *std::max_element(d.begin(), d.end());
    // HD95: the 95th percentile of both directed distance sets together.
    const std::size_t k =
        static_cast<std::size_t>(std::ceil(0.95 * static_cast<double>(d.size()))) - 1;
    std::nth_element(d.begin(), d.begin() + static_cast<std::ptrdiff_t>(k), d.end());
    acc_[c].hd_sum += hd;
    acc_[c].hd95_sum += d[k];
    acc_[c].hd_max = std::max(acc_[c].hd_max, hd);
    ++acc_[c].both;
  }
}

std::vector<ClassScore> SegmentationScorer::scores() const {
  std::vector<ClassScore> out;
  for (std::uint32_t c = 0; c < classes_; ++c) {
    const auto& a = acc_[c];
    ClassScore s;
    s.class_id = c;
    s.true_positive = a.tp;
    s.false_positive = a.fp;
    s.false_negative = a.fn;
    const double denom = 2.0 * static_cast<double>(a.tp) + static_cast<double>(a.fp + a.fn);
    s.f1 = denom > 0 ? 2.0 * static_cast<double>(a.tp) / denom : 1.0;
    s.frames_both = a.both;
    s.frames_one_only = a.one;
    if (a.both) {
      s.hausdorff_mean_px = a.hd_sum / static_cast<double>(a.both);
      s.hausdorff95_mean_px = a.hd95_sum / static_cast<double>(a.both);
      s.hausdorff_max_px = a.hd_max;
    }
    out.push_back(s);
  }
  return out;
}

}  // namespace semsuper::eval
