// The frame's per-pixel conversions for the device (frame_ingest.h): out of tracker.cpp so that
// its loops stay simple enough to vectorise (the class count a template parameter, no branch per
// pixel) and each output is written once, where the kernels read it.
#include "frame_ingest.h"

#include <algorithm>
#include <array>
#include <stdexcept>
#include <string>
#include <utility>

#include "semsuper/tracker/surfel_map.h"

namespace semsuper::tracker {

void write_colours(std::span<const float> rgb, std::span<glm::vec4> out) {
  const float* p = rgb.data();
  glm::vec4* o = out.data();
  for (std::size_t i = 0; i < out.size(); ++i)
    o[i] = glm::vec4(p[3 * i], p[3 * i + 1], p[3 * i + 2], 1.0f);
}

void write_excluded(std::span<const std::uint8_t> excluded, std::span<std::uint32_t> out) {
  if (excluded.empty()) {
    std::fill(out.begin(), out.end(), 0u);
    return;
  }
  std::copy(excluded.begin(), excluded.begin() + static_cast<std::ptrdiff_t>(out.size()),
            out.begin());
}

void exclude_by_class(std::span<const std::uint8_t> excluded, std::span<const std::uint8_t> labels,
                      const std::vector<bool>& excluded_classes, std::vector<std::uint8_t>& out) {
  std::array<std::uint8_t, 256> by_label{};  // labels are bytes
  for (std::size_t l = 0; l < std::min<std::size_t>(excluded_classes.size(), 256); ++l)
    by_label[l] = excluded_classes[l] ? 1 : 0;
  out.resize(labels.size());
  const std::uint8_t* lab = labels.data();
  std::uint8_t* o = out.data();
  if (excluded.empty()) {
    for (std::size_t i = 0; i < out.size(); ++i) o[i] = by_label[lab[i]];
    return;
  }
  const std::uint8_t* ex = excluded.data();
  for (std::size_t i = 0; i < out.size(); ++i)
    o[i] = static_cast<std::uint8_t>((ex[i] != 0 ? 1 : 0) | by_label[lab[i]]);
}

namespace {

// C classes' probability planes -> G = ceil(C / 4) vec4s a pixel (the rest 0) and, without
// given labels, the first class of the highest score (argmax_class's order and comparisons).
template <std::uint32_t C, bool Given>
void from_probabilities(const float* planes, const std::uint8_t* given, std::size_t pixels,
                        glm::vec4* s, std::uint32_t* l) {
  constexpr std::uint32_t G = class_groups_for(C);
  for (std::size_t i = 0; i < pixels; ++i) {
    float v[4 * G];
    for (std::uint32_t c = 0; c < 4 * G; ++c) v[c] = c < C ? planes[c * pixels + i] : 0.0f;
    for (std::uint32_t g = 0; g < G; ++g)
      s[i * G + g] = glm::vec4(v[4 * g], v[4 * g + 1], v[4 * g + 2], v[4 * g + 3]);
    std::uint32_t label = 0;
    if constexpr (Given) {
      label = given[i];
    } else {
      float best = v[0];
      for (std::uint32_t k = 0; k < 4 * G; ++k)
        if (v[k] > best) {
          best = v[k];
          label = k;
        }
    }
    l[i] = label;
  }
}

template <std::uint32_t... Cs>
void dispatch_probabilities(std::uint32_t classes, std::integer_sequence<std::uint32_t, Cs...>,
                            const float* planes, const std::uint8_t* given, std::size_t pixels,
                            glm::vec4* s, std::uint32_t* l) {
  ((classes == Cs + 1 ? (given ? from_probabilities<Cs + 1, true>(planes, given, pixels, s, l)
                               : from_probabilities<Cs + 1, false>(planes, given, pixels, s, l))
                      : void()),
   ...);
}

}  // namespace

void write_semantics(const FrameInput& in, std::uint32_t class_count, std::uint32_t groups,
                     std::span<glm::vec4> scores, std::span<std::uint32_t> labels) {
  const std::size_t pixels = labels.size();
  if (!in.probabilities.empty()) {
    dispatch_probabilities(class_count, std::make_integer_sequence<std::uint32_t, kMaxClasses>{},
                           in.probabilities.data(), in.labels.empty() ? nullptr : in.labels.data(),
                           pixels, scores.data(), labels.data());
    return;
  }
  // One-hot scores of the given labels.
  const auto bad = std::find_if(in.labels.begin(), in.labels.end(),
                                [&](std::uint8_t l) { return l >= class_count; });
  if (bad != in.labels.end())
    throw std::invalid_argument("Tracker::track: label " + std::to_string(*bad) +
                                " >= class_count " + std::to_string(class_count));
  for (std::size_t i = 0; i < pixels; ++i) {
    const std::uint32_t l = in.labels[i];
    for (std::uint32_t g = 0; g < groups; ++g) {
      glm::vec4 sg(0.0f);
      sg[static_cast<int>(l % 4)] = l / 4 == g ? 1.0f : 0.0f;
      scores[i * groups + g] = sg;
    }
    labels[i] = l;
  }
}

}  // namespace semsuper::tracker
