#include "semsuper/pipeline/convert.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace semsuper::pipeline {

io::PointCloud to_cloud(const tracker::SurfelArrays& s, std::uint32_t class_count) {
  io::PointCloud c;
  const std::uint32_t G = s.class_groups;
  class_count = std::min(class_count, 4 * G);
  c.score_count = class_count;
  for (std::size_t i = 0; i < s.size(); ++i) {
    c.positions.push_back({s.positions[i].x, s.positions[i].y, s.positions[i].z});
    c.normals.push_back({s.normals[i].x, s.normals[i].y, s.normals[i].z});
    auto u8 = [](float v) {
      return static_cast<std::uint8_t>(std::lround(std::clamp(v, 0.0f, 1.0f) * 255.0f));
    };
    c.colors.push_back({u8(s.colours[i].r), u8(s.colours[i].g), u8(s.colours[i].b)});
    c.radius.push_back(s.positions[i].w);
    c.confidence.push_back(s.normals[i].w);
    if (class_count > 0) {
      std::uint32_t best = 0;
      float best_score = -1.0f;
      for (std::uint32_t k = 0; k < class_count; ++k) {
        const float v = s.scores[i * G + k / 4][static_cast<int>(k % 4)];
        c.scores.push_back(v);
        if (v > best_score) {
          best_score = v;
          best = k;
        }
      }
      c.label.push_back(static_cast<std::uint8_t>(best));
    }
  }
  return c;
}

tracker::Palette palette_of(const io::ClassTable& classes) {
  std::vector<std::array<std::uint8_t, 3>> rgb;
  for (const auto& c : classes.classes) {
    // Black (a common background colour) would vanish on black: lift it to dark grey.
    auto col = c.color;
    if (col[0] + col[1] + col[2] < 60) col = {70, 70, 70};
    rgb.push_back(col);
  }
  return tracker::make_palette(rgb);
}

tracker::CameraIntrinsics intrinsics_of(const io::CameraInfo& c) {
  return {static_cast<float>(c.fx),
          static_cast<float>(c.fy),
          static_cast<float>(c.cx),
          static_cast<float>(c.cy),
          c.width,
          c.height};
}

tracker::SurfelArrays from_cloud(const io::PointCloud& c) {
  if (c.normals.size() != c.size() || c.radius.size() != c.size())
    throw std::runtime_error(
        "the point cloud needs normals and radii (nx ny nz radius) to be "
        "rendered as surfels");
  tracker::SurfelArrays s;
  const std::uint32_t classes =
      c.score_count > 0
          ? c.score_count
          : (c.label.empty() ? 0u : 1u + *std::max_element(c.label.begin(), c.label.end()));
  if (classes > tracker::kMaxClasses)
    throw std::runtime_error("the point cloud has more than " +
                             std::to_string(tracker::kMaxClasses) + " classes");
  s.class_groups = tracker::class_groups_for(classes);
  for (std::size_t i = 0; i < c.size(); ++i) {
    const auto& p = c.positions[i];
    const auto& n = c.normals[i];
    s.positions.emplace_back(p[0], p[1], p[2], c.radius[i]);
    s.normals.emplace_back(n[0], n[1], n[2], c.confidence.empty() ? 1.0f : c.confidence[i]);
    const auto rgb = c.colors.empty() ? std::array<std::uint8_t, 3>{180, 180, 180} : c.colors[i];
    s.colours.emplace_back(rgb[0] / 255.0f, rgb[1] / 255.0f, rgb[2] / 255.0f, 0.0f);
    s.node_ids.emplace_back(0u);
    s.weights.emplace_back(1, 0, 0, 0);
    for (std::uint32_t g = 0; g < s.class_groups; ++g) {
      glm::vec4 v(0.0f);
      for (std::uint32_t k = 0; k < 4 && 4 * g + k < classes; ++k)
        v[static_cast<int>(k)] = c.score_count > 0 ? c.scores[i * c.score_count + 4 * g + k]
                                                   : (c.label[i] == 4 * g + k ? 1.0f : 0.0f);
      s.scores.push_back(v);
    }
  }
  return s;
}

std::vector<bool> tool_classes(const io::ClassTable& classes) {
  std::vector<bool> tool(classes.size(), false);
  for (std::size_t k = 0; k < classes.size(); ++k)
    tool[k] = classes.classes[k].role == io::ClassRole::tool;
  return tool;
}

}  // namespace semsuper::pipeline
