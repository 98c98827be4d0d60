// frame_attributes, icp_terms, warp_surfels, fusion_index_map and fusion_merge against their CPU
// references, on a real synthetic frame with a randomly perturbed deformation graph.
#include <catch2/catch.hpp>
#include <glm/geometric.hpp>

#include <bit>
#include <cstring>
#include <random>

#include "gpu_test_support.h"
#include "semsuper/engine/buffer.h"
#include "semsuper/engine/image.h"
#include "semsuper/engine/recorder.h"
#include "semsuper/synth/synth.h"
#include "semsuper/tracker/ed_graph.h"
#include "semsuper/tracker/preprocess.h"
#include "semsuper/tracker/surfel_kernels.h"

using namespace semsuper;
using namespace semsuper::tracker;

namespace {

struct Scene {
  CameraIntrinsics cam;
  std::vector<glm::vec4> points, normals, attributes, colours;
  std::vector<std::uint32_t> excluded;
  SurfelArrays surfels;
  std::vector<GpuNode> nodes;
};

// A synth frame -> CPU preprocessing -> graph -> surfels; then the frame `observe` as the
// observation, and random node parameters.
Scene make_scene(std::uint32_t width, std::uint32_t seed) {
  auto params = synth::preset("tiny");
  params.width = width;
  params.height = width * 3 / 4;
  params.frames = 10;
  const synth::SceneGenerator gen(params);
  const auto ci = gen.camera();
  Scene s;
  s.cam = {static_cast<float>(ci.fx),
           static_cast<float>(ci.fy),
           static_cast<float>(ci.cx),
           static_cast<float>(ci.cy),
           ci.width,
           ci.height};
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
};

engine::Image image_of(engine::Context& c, const CameraIntrinsics& cam,
                       const std::vector<glm::vec4>& texels) {
  engine::Image img(c, cam.width, cam.height, engine::ImageFormat::rgba32f);
  img.upload<glm::vec4>(texels);
  return img;
}

float max_diff(const std::vector<glm::vec4>& a, const std::vector<glm::vec4>& b) {
  float m = 0;
  for (std::size_t i = 0; i < a.size(); ++i)
    for (int c = 0; c < 4; ++c) m = std::max(m, std::abs(a[i][c] - b[i][c]));
  return m;
}

const Rigid kGlobal{glm::vec4(0.01f, -0.02f, 0.005f, 0.9995f),
                    glm::vec3(0.0005f, -0.001f, 0.0008f)};

}  // namespace

TEST_CASE("frame_attributes matches its reference", "[kernel][tracker]") {
  auto& ctx = test::gpu();
  for (std::uint32_t w : {24u, 161u}) {
    CAPTURE(w);
    const std::uint32_t h = w * 3 / 4;
    auto params = synth::preset("tiny");
    params.width = w;
    params.height = h;
    const auto f = synth::SceneGenerator(params).render(3);
    const float fw = static_cast<float>(w), fh = static_cast<float>(h);
    const CameraIntrinsics cam{1.2f * fw, 1.2f * fw, fw / 2.0f, fh / 2.0f, w, h};
    const auto p = depth_to_points_reference(cam, f.depth_m, {0.01f, 1.0f});
    const auto n = estimate_normals_reference(p, w, h);
    std::vector<std::uint32_t> ex(p.size());
    for (std::size_t i = 0; i < ex.size(); ++i)
      ex[i] = (i * 7919) % 13 == 0 || f.labels[i] == synth::kTool;
    const auto ref = frame_attributes_reference(p, n, ex, w, h, 3, cam.fx);
    auto pi = image_of(ctx, cam, p), ni = image_of(ctx, cam, n);
    engine::Image ai(ctx, w, h, engine::ImageFormat::rgba32f);
    engine::TypedBuffer<std::uint32_t> exb(ctx, std::span<const std::uint32_t>(ex));
    const FrameAttributesKernel k(ctx);
    engine::Recorder rec(ctx);
    rec.begin();
    k.record(rec, pi, ni, exb.buffer(), ai, 3, cam.fx);
    rec.submit_and_wait();
    CHECK(max_diff(pi.download<glm::vec4>(), ref.points) == 0.0f);
    CHECK(max_diff(ni.download<glm::vec4>(), ref.normals) == 0.0f);
    CHECK(max_diff(ai.download<glm::vec4>(), ref.attributes) < 1e-6f);
  }
  REQUIRE_NO_VALIDATION_MESSAGES();
}

TEST_CASE("icp_terms matches its reference: rows, cost and count", "[kernel][tracker]") {
  auto& ctx = test::gpu();
  const Scene s = make_scene(160, 3);
  REQUIRE(s.surfels.size() > 5000);
  Device d(ctx, s);
  auto pi = image_of(ctx, s.cam, s.points), ni = image_of(ctx, s.cam, s.normals);
  const IcpTermsKernel k(ctx);
  const IcpSettings st{0.01f, 0.7f, 1.3f};
  for (std::uint32_t stride : {1u, 7u}) {
    CAPTURE(stride);
    const auto rows_n =
        IcpTermsKernel::row_count(static_cast<std::uint32_t>(s.surfels.size()), stride);
    engine::TypedBuffer<float> rows(ctx, std::size_t{rows_n} * kIcpRowFloats),
        partials(ctx, 2 * k.group_count(rows_n));
    engine::Recorder rec(ctx);
    rec.begin();
    k.record(rec, s.cam, kGlobal, static_cast<std::uint32_t>(s.surfels.size()), stride, st,
             d.positions.buffer(), d.normals.buffer(), d.node_ids.buffer(), d.weights.buffer(),
             d.nodes.buffer(), d.affines.buffer(), pi, ni, rows.buffer(), partials.buffer());
    rec.submit_and_wait();
    const auto gpu_rows = rows.download();
    const auto ref =
        icp_terms_reference(s.cam, kGlobal, s.nodes, s.surfels, s.points, s.normals, stride, st);
    std::size_t valid_mismatch = 0, valid = 0;
    float worst = 0;
    for (std::uint32_t r = 0; r < rows_n; ++r) {
      const float* a = &gpu_rows[std::size_t{r} * kIcpRowFloats];
      const float* b = &ref.rows[std::size_t{r} * kIcpRowFloats];
      if (a[1] != b[1]) {
        ++valid_mismatch;  // a correspondence exactly at a rejection threshold
        continue;
      }
      if (a[1] == 0.0f) continue;
      ++valid;
      for (int k4 = 4; k4 < 8; ++k4)
        REQUIRE(std::bit_cast<std::uint32_t>(a[k4]) == std::bit_cast<std::uint32_t>(b[k4]));
      for (std::uint32_t c = 0; c < kIcpRowFloats; ++c)
        if (c < 4 || c >= 8)
          worst = std::max(worst, std::abs(a[c] - b[c]) / (1.0f + std::abs(b[c])));
    }
    CHECK(valid > rows_n / 3);
    CHECK(valid_mismatch <= rows_n / 1000 + 1);
    CHECK(worst < 5e-5f);  // relative: float sums over 4 nodes in another order
    const auto part = partials.download();
    double cost = 0, count = 0;
    for (std::size_t g = 0; g < part.size() / 2; ++g) {
      cost += part[2 * g];
      count += part[2 * g + 1];
    }
    CHECK(std::abs(count - ref.count) <= static_cast<double>(valid_mismatch));
    CHECK(cost == Approx(ref.cost).epsilon(1e-3));
  }
  REQUIRE_NO_VALIDATION_MESSAGES();
}

TEST_CASE("warp_surfels matches its reference", "[kernel][tracker]") {
  auto& ctx = test::gpu();
  Scene s = make_scene(160, 4);
  Device d(ctx, s);
  const WarpSurfelsKernel k(ctx);
  engine::Recorder rec(ctx);
  rec.begin();
  k.record(rec, kGlobal, static_cast<std::uint32_t>(s.surfels.size()), d.positions.buffer(),
           d.normals.buffer(), d.node_ids.buffer(), d.weights.buffer(), d.affines.buffer());
  rec.submit_and_wait();
  warp_surfels_reference(kGlobal, s.nodes, s.surfels);
  CHECK(max_diff(d.positions.download(), s.surfels.positions) < 2e-6f);
  CHECK(max_diff(d.normals.download(), s.surfels.normals) < 2e-5f);
  REQUIRE_NO_VALIDATION_MESSAGES();
}

TEST_CASE("warp_surfels_many and icp_terms_many (graphs over 1024 nodes) match the references",
          "[kernel][tracker]") {
  auto& ctx = test::gpu();
  Scene s = test::with_node_copies(make_scene(160, 4));
  REQUIRE(s.nodes.size() > 1024);
  Device d(ctx, s);
  auto pi = image_of(ctx, s.cam, s.points), ni = image_of(ctx, s.cam, s.normals);
  const IcpTermsKernel icp(ctx);
  const IcpSettings st{0.01f, 0.7f, 1.3f};
  const auto rows_n = IcpTermsKernel::row_count(static_cast<std::uint32_t>(s.surfels.size()), 1);
  engine::TypedBuffer<float> rows(ctx, std::size_t{rows_n} * kIcpRowFloats),
      partials(ctx, 2 * icp.group_count(rows_n));
  const WarpSurfelsKernel warp(ctx);
  engine::Recorder rec(ctx);
  rec.begin();
  icp.record(rec, s.cam, kGlobal, static_cast<std::uint32_t>(s.surfels.size()), 1, st,
             d.positions.buffer(), d.normals.buffer(), d.node_ids.buffer(), d.weights.buffer(),
             d.nodes.buffer(), d.affines.buffer(), pi, ni, rows.buffer(), partials.buffer());
  warp.record(rec, kGlobal, static_cast<std::uint32_t>(s.surfels.size()), d.positions.buffer(),
              d.normals.buffer(), d.node_ids.buffer(), d.weights.buffer(), d.affines.buffer());
  rec.submit_and_wait();
  const auto ref =
      icp_terms_reference(s.cam, kGlobal, s.nodes, s.surfels, s.points, s.normals, 1, st);
  const auto gpu_rows = rows.download();
  std::size_t valid = 0, mismatch = 0;
  float worst = 0;
  for (std::uint32_t r = 0; r < rows_n; ++r) {
    const float* a = &gpu_rows[std::size_t{r} * kIcpRowFloats];
    const float* b = &ref.rows[std::size_t{r} * kIcpRowFloats];
    if (a[1] != b[1]) {
      ++mismatch;
      continue;
    }
    if (a[1] == 0.0f) continue;
    ++valid;
    for (int k4 = 4; k4 < 8; ++k4)  // the high node ids made it into the rows
      REQUIRE(std::bit_cast<std::uint32_t>(a[k4]) == std::bit_cast<std::uint32_t>(b[k4]));
    for (std::uint32_t c = 0; c < kIcpRowFloats; ++c)
      if (c < 4 || c >= 8) worst = std::max(worst, std::abs(a[c] - b[c]) / (1.0f + std::abs(b[c])));
  }
  CHECK(valid > rows_n / 3);
  CHECK(mismatch <= rows_n / 1000 + 1);
  CHECK(worst < 5e-5f);
  warp_surfels_reference(kGlobal, s.nodes, s.surfels);
  CHECK(max_diff(d.positions.download(), s.surfels.positions) < 2e-6f);
  CHECK(max_diff(d.normals.download(), s.surfels.normals) < 2e-5f);
  REQUIRE_NO_VALIDATION_MESSAGES();
}

TEST_CASE("fusion_index_map is exact and fusion_merge matches its reference", "[kernel][tracker]") {
  auto& ctx = test::gpu();
  Scene s = make_scene(160, 5);
  warp_surfels_reference(kGlobal, s.nodes, s.surfels);
  // Duplicate a few surfels slightly behind: the index map must keep the nearest.
  for (std::size_t i = 0; i < 200; ++i) {
    const std::size_t j = i * 37 % s.surfels.size();
    s.surfels.positions.push_back(s.surfels.positions[j] + glm::vec4(0, 0, 0.0005f, 0));
    s.surfels.normals.push_back(s.surfels.normals[j]);
    s.surfels.colours.push_back(s.surfels.colours[j]);
    s.surfels.node_ids.push_back(s.surfels.node_ids[j]);
    s.surfels.weights.push_back(s.surfels.weights[j]);
  }
  Device d(ctx, s);
  const std::size_t pixels = std::size_t{s.cam.width} * s.cam.height;
  engine::TypedBuffer<std::uint32_t> depth_map(ctx, pixels), index_map(ctx, pixels),
      flags(ctx, pixels);
  engine::TypedBuffer<glm::vec4> colours(ctx, std::span<const glm::vec4>(s.colours));
  auto pi = image_of(ctx, s.cam, s.points), ni = image_of(ctx, s.cam, s.normals),
       ai = image_of(ctx, s.cam, s.attributes);
  const FusionIndexMapKernel im(ctx);
  const FusionMergeKernel merge(ctx);
  const MergeSettings st{0.003f, 0.8f, 50.0f};
  engine::Recorder rec(ctx);
  rec.begin();
  im.record(rec, s.cam, static_cast<std::uint32_t>(s.surfels.size()), d.positions.buffer(),
            depth_map.buffer(), index_map.buffer());
  merge.record(rec, s.cam.width, s.cam.height, 5, st, pi, ni, ai, colours.buffer(),
               index_map.buffer(), d.positions.buffer(), d.normals.buffer(), d.colours.buffer(),
               flags.buffer());
  rec.submit_and_wait();
  const auto ref_index = fusion_index_map_reference(s.cam, s.surfels.positions);
  CHECK(index_map.download() == ref_index);
  const auto ref_flags =
      fusion_merge_reference(s.cam.width, s.cam.height, 5, st, s.points, s.normals, s.attributes,
                             s.colours, ref_index, s.surfels);
  const auto gpu_flags = flags.download();
  std::size_t merged = 0, candidates = 0, flag_mismatch = 0;
  for (std::size_t i = 0; i < pixels; ++i) {
    flag_mismatch += gpu_flags[i] != ref_flags[i];
    merged += ref_flags[i] == kMerged;
    candidates += ref_flags[i] == kNewCandidate;
  }
  CHECK(flag_mismatch <= 2);  // only at exact threshold ties
  CHECK(merged > pixels / 5);
  CHECK(candidates > 0);
  CHECK(max_diff(d.positions.download(), s.surfels.positions) < 1e-5f);
  CHECK(max_diff(d.normals.download(), s.surfels.normals) < 1e-4f);
  CHECK(max_diff(d.colours.download(), s.surfels.colours) < 1e-5f);
  REQUIRE_NO_VALIDATION_MESSAGES();
}
