// Shared fixtures of the surfel-kernel tests (test_icp_terms, test_warp_surfels,
// test_fusion_merge, test_morph_terms, ...): a real synthetic frame pair turned into surfels, an
// observation and a randomly perturbed deformation graph, on the host and on the device.
#pragma once
#include <catch2/catch.hpp>
#include <glm/geometric.hpp>

#include <algorithm>
#include <bit>
#include <cmath>
#include <random>
#include <tuple>
#include <vector>

#include "gpu_test_support.h"
#include "semsuper/engine/buffer.h"
#include "semsuper/engine/image.h"
#include "semsuper/synth/synth.h"
#include "semsuper/tracker/ed_graph.h"
#include "semsuper/tracker/frame_attributes.h"
#include "semsuper/tracker/preprocess.h"
#include "semsuper/tracker/surfel_map.h"

namespace semsuper::test {

using namespace semsuper::tracker;

// --- a tiny frame pair, no semantics ---------------------------------------------------------

struct Scene {
  CameraIntrinsics cam;
  std::vector<glm::vec4> points, normals, attributes, colours;
  std::vector<std::uint32_t> excluded;
  SurfelArrays surfels;
  std::vector<GpuNode> nodes;
};

// A synth frame -> CPU preprocessing -> graph -> surfels; then the frame `observe` as the
// observation, and random node parameters.
inline Scene make_scene(std::uint32_t width, std::uint32_t seed) {
  auto params = synth::preset("tiny");
  params.width = width;
  params.height = width * 3 / 4;
  params.frames = 10;
  const synth::SceneGenerator gen(params);
  const auto ci = gen.camera();
  Scene s;
  s.cam = intrinsics_of(ci);
  auto prep = [&](const synth::SynthFrame& f) {
    auto p = depth_to_points_reference(s.cam, f.depth_m, {0.01f, 1.0f});
    auto n = estimate_normals_reference(p, s.cam.width, s.cam.height);
    std::vector<std::uint32_t> ex(f.labels.size());
    for (std::size_t i = 0; i < ex.size(); ++i) ex[i] = f.labels[i] == synth::kTool;
    return std::tuple{frame_attributes_reference(p, n, ex, s.cam.width, s.cam.height, 2, s.cam.fx),
                      ex};
  };
  const auto f0 = gen.render(0);
  const auto [a0, ex0] = prep(f0);
  const auto graph = build_ed_graph(a0.points, s.cam.width, s.cam.height, GraphParams{});
  NodeIndex index(graph, 3.0);
  for (std::size_t i = 0; i < a0.points.size(); ++i) {
    if (a0.points[i].w < 0.5f) continue;
    const auto sk = index.skin(glm::vec3(a0.points[i]));
    if (!sk.valid) continue;
    s.surfels.positions.push_back(glm::vec4(glm::vec3(a0.points[i]), a0.attributes[i].x));
    s.surfels.normals.push_back(glm::vec4(glm::vec3(a0.normals[i]), a0.attributes[i].y));
    s.surfels.colours.push_back(
        glm::vec4(f0.rgb.pixels[3 * i], f0.rgb.pixels[3 * i + 1], f0.rgb.pixels[3 * i + 2], 0.0f));
    s.surfels.node_ids.push_back(glm::uvec4(sk.nodes[0], sk.nodes[1], sk.nodes[2], sk.nodes[3]));
    s.surfels.weights.push_back(
        glm::vec4(sk.weights[0], sk.weights[1], sk.weights[2], sk.weights[3]));
  }
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  for (std::size_t j = 0; j < graph.size(); ++j) {
    GpuNode n;
    n.g = glm::vec4(graph.positions[j], 0.0f);
    n.q = glm::vec4(0.03f * u(rng), 0.03f * u(rng), 0.03f * u(rng),
                    1.0f + 0.05f * u(rng));  // not unit
    n.b = glm::vec4(0.001f * u(rng), 0.001f * u(rng), 0.001f * u(rng), 0.0f);
    s.nodes.push_back(n);
  }
  const auto f5 = gen.render(5);
  const auto [a5, ex5] = prep(f5);
  s.points = a5.points;
  s.normals = a5.normals;
  s.attributes = a5.attributes;
  s.excluded = ex5;
  for (std::size_t i = 0; i < f5.labels.size(); ++i)
    s.colours.push_back(
        glm::vec4(f5.rgb.pixels[3 * i], f5.rgb.pixels[3 * i + 1], f5.rgb.pixels[3 * i + 2], 1.0f));
  return s;
}

struct Device {
  engine::TypedBuffer<glm::vec4> positions, normals, colours, weights;
  engine::TypedBuffer<glm::uvec4> node_ids;
  engine::TypedBuffer<GpuNode> nodes;
  engine::TypedBuffer<GpuNodeAffine> affines;
  Device(engine::Context& c, const Scene& s)
      : positions(c, std::span<const glm::vec4>(s.surfels.positions)),
        normals(c, std::span<const glm::vec4>(s.surfels.normals)),
        colours(c, std::span<const glm::vec4>(s.surfels.colours)),
        weights(c, std::span<const glm::vec4>(s.surfels.weights)),
        node_ids(c, std::span<const glm::uvec4>(s.surfels.node_ids)),
        nodes(c, std::span<const GpuNode>(s.nodes)),
        affines(c, std::span<const GpuNodeAffine>(node_affines(s.nodes))) {}
  /// The first `count` surfels (all by default) as the kernels bind them.
  SurfelBuffers view(std::size_t count = std::size_t(-1)) const {
    return {static_cast<std::uint32_t>(std::min(count, positions.count())),
            &positions.buffer(),
            &normals.buffer(),
            &colours.buffer(),
            &node_ids.buffer(),
            &weights.buffer(),
            0,
            nullptr};
  }
  NodeTables tables(const Rigid& global) const {
    return {global, &nodes.buffer(), &affines.buffer()};
  }
};

inline engine::Image image_of(engine::Context& c, const CameraIntrinsics& cam,
                              const std::vector<glm::vec4>& texels) {
  engine::Image img(c, cam.width, cam.height, engine::ImageFormat::rgba32f);
  img.upload<glm::vec4>(texels);
  return img;
}

inline float max_diff(const std::vector<glm::vec4>& a, const std::vector<glm::vec4>& b) {
  float m = 0;
  for (std::size_t i = 0; i < a.size(); ++i)
    for (int c = 0; c < 4; ++c) m = std::max(m, std::abs(a[i][c] - b[i][c]));
  return m;
}

inline const Rigid kGlobal{glm::vec4(0.01f, -0.02f, 0.005f, 0.9995f),
                           glm::vec3(0.0005f, -0.001f, 0.0008f)};

// --- a tiny frame pair with semantic scores ----------------------------------------------------

// A synthetic frame pair with semantic scores: surfels (with scores) from frame 0, observation
// (points, normals, scores, labels) from frame 4, a perturbed graph.
struct SemanticScene {
  CameraIntrinsics cam;
  std::vector<glm::vec4> points, normals, attributes, colours, frame_scores;
  std::vector<std::uint32_t> labels, excluded;
  SurfelArrays surfels;
  std::vector<GpuNode> nodes;
};

inline SemanticScene make_semantic_scene(std::uint32_t seed) {
  const auto params = synth::preset("tiny", true);
  const synth::SceneGenerator gen(params);
  const auto ci = gen.camera();
  SemanticScene s;
  s.cam = intrinsics_of(ci);
  const std::size_t n = std::size_t{ci.width} * ci.height;
  auto scores_of = [&](const synth::SynthFrame& f, std::size_t i) {
    glm::vec4 v(0.0f);
    for (int c = 0; c < 4; ++c) v[c] = f.probabilities[static_cast<std::size_t>(c) * n + i];
    return v;
  };
  const auto f0 = gen.render(0);
  auto p0 = depth_to_points_reference(s.cam, f0.depth_m, {0.01f, 1.0f});
  auto n0 = estimate_normals_reference(p0, s.cam.width, s.cam.height);
  std::vector<std::uint32_t> ex0(n);
  for (std::size_t i = 0; i < n; ++i) ex0[i] = f0.labels[i] == synth::kTool;
  const auto a0 = frame_attributes_reference(p0, n0, ex0, s.cam.width, s.cam.height, 2, s.cam.fx);
  const auto graph = build_ed_graph(a0.points, s.cam.width, s.cam.height, GraphParams{});
  NodeIndex index(graph, 3.0);
  s.surfels.class_groups = 1;
  for (std::size_t i = 0; i < n; ++i) {
    if (a0.points[i].w < 0.5f) continue;
    const auto sk = index.skin(glm::vec3(a0.points[i]));
    if (!sk.valid) continue;
    s.surfels.positions.push_back(glm::vec4(glm::vec3(a0.points[i]), a0.attributes[i].x));
    s.surfels.normals.push_back(glm::vec4(glm::vec3(a0.normals[i]), a0.attributes[i].y));
    s.surfels.colours.push_back(glm::vec4(0.5f, 0.5f, 0.5f, 0.0f));
    s.surfels.node_ids.push_back(glm::uvec4(sk.nodes[0], sk.nodes[1], sk.nodes[2], sk.nodes[3]));
    s.surfels.weights.push_back(
        glm::vec4(sk.weights[0], sk.weights[1], sk.weights[2], sk.weights[3]));
    s.surfels.scores.push_back(scores_of(f0, i));
  }
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  for (std::size_t j = 0; j < graph.size(); ++j) {
    GpuNode nd;
    nd.g = glm::vec4(graph.positions[j], 0.0f);
    nd.q = glm::vec4(0.02f * u(rng), 0.02f * u(rng), 0.02f * u(rng), 1.0f + 0.03f * u(rng));
    nd.b = glm::vec4(0.0015f * u(rng), 0.0015f * u(rng), 0.0005f * u(rng), 0.0f);
    s.nodes.push_back(nd);
  }
  const auto f4 = gen.render(4);
  auto p4 = depth_to_points_reference(s.cam, f4.depth_m, {0.01f, 1.0f});
  auto n4 = estimate_normals_reference(p4, s.cam.width, s.cam.height);
  s.excluded.resize(n);
  for (std::size_t i = 0; i < n; ++i) s.excluded[i] = f4.labels[i] == synth::kTool;
  const auto a4 =
      frame_attributes_reference(p4, n4, s.excluded, s.cam.width, s.cam.height, 2, s.cam.fx);
  s.points = a4.points;
  s.normals = a4.normals;
  s.attributes = a4.attributes;
  for (std::size_t i = 0; i < n; ++i) {
    s.frame_scores.push_back(scores_of(f4, i));
    s.labels.push_back(f4.labels[i]);
    s.colours.push_back(glm::vec4(0.5f, 0.5f, 0.5f, 1.0f));
  }
  return s;
}

struct SemanticDevice {
  engine::TypedBuffer<glm::vec4> positions, normals, colours, weights, scores, frame_scores,
      frame_colours;
  engine::TypedBuffer<glm::uvec4> node_ids;
  engine::TypedBuffer<GpuNode> nodes;
  engine::TypedBuffer<GpuNodeAffine> affines;
  engine::TypedBuffer<std::uint32_t> labels, excluded;
  engine::Image points, normals_image, attributes;
  SemanticDevice(engine::Context& c, const SemanticScene& s)
      : positions(c, std::span<const glm::vec4>(s.surfels.positions)),
        normals(c, std::span<const glm::vec4>(s.surfels.normals)),
        colours(c, std::span<const glm::vec4>(s.surfels.colours)),
        weights(c, std::span<const glm::vec4>(s.surfels.weights)),
        scores(c, std::span<const glm::vec4>(s.surfels.scores)),
        frame_scores(c, std::span<const glm::vec4>(s.frame_scores)),
        frame_colours(c, std::span<const glm::vec4>(s.colours)),
        node_ids(c, std::span<const glm::uvec4>(s.surfels.node_ids)),
        nodes(c, std::span<const GpuNode>(s.nodes)),
        affines(c, std::span<const GpuNodeAffine>(node_affines(s.nodes))),
        labels(c, std::span<const std::uint32_t>(s.labels)),
        excluded(c, std::span<const std::uint32_t>(s.excluded)),
        points(c, s.cam.width, s.cam.height, engine::ImageFormat::rgba32f),
        normals_image(c, s.cam.width, s.cam.height, engine::ImageFormat::rgba32f),
        attributes(c, s.cam.width, s.cam.height, engine::ImageFormat::rgba32f) {
    points.upload<glm::vec4>(s.points);
    normals_image.upload<glm::vec4>(s.normals);
    attributes.upload<glm::vec4>(s.attributes);
  }
  SurfelBuffers view(std::uint32_t count) const {
    return {count,
            &positions.buffer(),
            &normals.buffer(),
            &colours.buffer(),
            &node_ids.buffer(),
            &weights.buffer(),
            1,
            &scores.buffer()};
  }
  NodeTables tables(const Rigid& global) const {
    return {global, &nodes.buffer(), &affines.buffer()};
  }
  /// The observed frame, with its scores (one class group).
  FrameMaps frame() const {
    return {&points,
            &normals_image,
            &attributes,
            &frame_colours.buffer(),
            &excluded.buffer(),
            &labels.buffer(),
            1,
            &frame_scores.buffer()};
  }
};

inline const Rigid kSemanticGlobal{glm::vec4(0.008f, -0.01f, 0.004f, 0.9999f),
                                   glm::vec3(0.0004f, -0.0007f, 0.0005f)};

// Rows equal (valid flags may differ only at exact thresholds); returns the valid row count.
inline std::size_t compare_rows(const std::vector<float>& gpu, const std::vector<float>& ref,
                                std::size_t rows, float tolerance) {
  std::size_t valid = 0, flag_mismatch = 0;
  float worst = 0;
  for (std::size_t r = 0; r < rows; ++r) {
    const float* a = &gpu[r * kIcpRowFloats];
    const float* b = &ref[r * kIcpRowFloats];
    if (a[1] != b[1]) {
      ++flag_mismatch;
      continue;
    }
    if (a[1] == 0.0f) continue;
    ++valid;
    for (int k = 4; k < 8; ++k)
      REQUIRE(std::bit_cast<std::uint32_t>(a[k]) == std::bit_cast<std::uint32_t>(b[k]));
    for (std::uint32_t c = 0; c < kIcpRowFloats; ++c)
      if (c < 4 || c >= 8) worst = std::max(worst, std::abs(a[c] - b[c]) / (1.0f + std::abs(b[c])));
  }
  CHECK(flag_mismatch <= rows / 500 + 1);
  CHECK(worst < tolerance);
  return valid;
}

}  // namespace semsuper::test
