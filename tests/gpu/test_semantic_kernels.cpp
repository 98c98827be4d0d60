// The semantic kernels against their CPU references: nearest boundary maps (jump flood: exact
// against the CPU mirror, measured against brute force), JSD / same-label weighted ICP rows,
// morph rows, and score fusion.
#include <catch2/catch.hpp>
#include <glm/geometric.hpp>

#include <bit>
#include <cmath>
#include <random>

#include "gpu_test_support.h"
#include "semsuper/engine/buffer.h"
#include "semsuper/engine/image.h"
#include "semsuper/engine/recorder.h"
#include "semsuper/synth/synth.h"
#include "semsuper/tracker/ed_graph.h"
#include "semsuper/tracker/preprocess.h"
#include "semsuper/tracker/semantics.h"
#include "semsuper/tracker/surfel_kernels.h"

using namespace semsuper;
using namespace semsuper::tracker;

namespace {

// Label maps: random Voronoi regions (many boundaries, ragged), and structured ones (stripes one
// pixel wide, a single-pixel class, a class missing, blocks touching the image edge).
std::vector<std::uint32_t> voronoi_labels(std::uint32_t w, std::uint32_t h, std::uint32_t classes,
                                          std::uint32_t sites, std::uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> ux(0.0f, static_cast<float>(w)),
      uy(0.0f, static_cast<float>(h));
  std::vector<glm::vec2> pos;
  std::vector<std::uint32_t> cls;
  for (std::uint32_t k = 0; k < sites; ++k) {
    pos.emplace_back(ux(rng), uy(rng));
    cls.push_back(static_cast<std::uint32_t>(rng() % classes));
  }
  std::vector<std::uint32_t> out(std::size_t{w} * h);
  for (std::uint32_t y = 0; y < h; ++y)
    for (std::uint32_t x = 0; x < w; ++x) {
      std::size_t best = 0;
      float bd = 1e30f;
      for (std::size_t k = 0; k < pos.size(); ++k) {
        const float d = glm::length(pos[k] - glm::vec2(x, y));
        if (d < bd) {
          bd = d;
          best = k;
        }
      }
      out[std::size_t{y} * w + x] = cls[best];
    }
  // Salt: isolated pixels of random classes (noisy segmentation).
  for (int k = 0; k < 40; ++k)
    out[rng() % out.size()] = static_cast<std::uint32_t>(rng() % classes);
  return out;
}

std::vector<std::uint32_t> structured_labels(std::uint32_t w, std::uint32_t h) {
  std::vector<std::uint32_t> out(std::size_t{w} * h, 0);
  for (std::uint32_t y = 0; y < h; ++y)
    for (std::uint32_t x = 0; x < w; ++x) {
      std::uint32_t c = 0;
      if (x < w / 3) c = 1;                             // block on the left edge
      if (x > w / 2 && (x % 7) == 0) c = 2;             // 1-px stripes
      if (y > h - 10 && x > w / 3 && x < w / 2) c = 4;  // block on the bottom edge
      if (x == w - 5 && y == 3) c = 5;                  // one pixel of class 5
      out[std::size_t{y} * w + x] = c;                  // class 3 never appears
    }
  return out;
}

struct JfaComparison {
  std::size_t entries = 0, exact_misses = 0;
  double worst_excess_px = 0;
};

void check_nearest_boundary(engine::Context& ctx, const std::vector<std::uint32_t>& labels,
                            std::uint32_t w, std::uint32_t h, std::uint32_t classes,
                            JfaComparison& cmp) {
  engine::TypedBuffer<std::uint32_t> lb(ctx, std::span<const std::uint32_t>(labels));
  NearestBoundaryKernel k(ctx, w, h);
  engine::Recorder rec(ctx);
  rec.begin();
  k.record(rec, lb.buffer(), classes);
  rec.submit_and_wait();
  for (std::uint32_t g = 0; g < class_groups_for(classes); ++g) {
    const auto gpu = k.result(g).download<glm::uvec4>();
    const auto mirror = nearest_boundary_reference(labels, w, h, 4 * g, classes);
    REQUIRE(gpu == mirror);  // integer results: bit-exact, ties included
    const auto exact = nearest_boundary_exact(labels, w, h, 4 * g, classes);
    for (std::size_t i = 0; i < gpu.size(); ++i)
      for (int c = 0; c < 4; ++c) {
        // No boundary pixel of a class: both say so.
        REQUIRE((gpu[i][c] == kNoSeed) == (exact[i][c] == kNoSeed));
        if (exact[i][c] == kNoSeed) continue;
        ++cmp.entries;
        const glm::vec2 p(static_cast<float>(i % w), static_cast<float>(i / w));
        const double dj = glm::length(glm::vec2(unpack_pixel(gpu[i][c])) - p);
        const double de = glm::length(glm::vec2(unpack_pixel(exact[i][c])) - p);
        REQUIRE(dj >= de - 1e-4);  // the exact one is nearest
        if (dj > de + 1e-4) {
          ++cmp.exact_misses;
          cmp.worst_excess_px = std::max(cmp.worst_excess_px, dj - de);
        }
      }
  }
}

}  // namespace

TEST_CASE("class_boundaries: exactly the boundary pixels of each class are seeds",
          "[kernel][semantic]") {
  // The flood keeps a seed's own position (distance 0) at the seed and can give no other pixel
  // its own position, so the pixels that map to themselves are class_boundaries.comp's seeds.
  auto& ctx = test::gpu();
  for (const auto& [labels, w, h, classes] :
       {std::tuple{structured_labels(97, 61), 97u, 61u, 6u},
        std::tuple{voronoi_labels(120, 90, 7, 30, 5), 120u, 90u, 7u}}) {
    engine::TypedBuffer<std::uint32_t> lb(ctx, std::span<const std::uint32_t>(labels));
    NearestBoundaryKernel k(ctx, w, h, 1);
    engine::Recorder rec(ctx);
    rec.begin();
    k.record(rec, lb.buffer(), classes);
    rec.submit_and_wait();
    std::size_t seeds = 0;
    for (std::uint32_t g = 0; g < class_groups_for(classes); ++g) {
      const auto gpu = k.result(g).download<glm::uvec4>();
      const auto ref = class_boundaries_reference(labels, w, h, 4 * g, classes);
      for (std::size_t i = 0; i < gpu.size(); ++i)
        for (int c = 0; c < 4; ++c) {
          const std::uint32_t self =
              pack_pixel(static_cast<std::uint32_t>(i % w), static_cast<std::uint32_t>(i / w));
          REQUIRE((gpu[i][c] == self) == (ref[i][c] == self));
          seeds += ref[i][c] == self;
        }
    }
    CHECK(seeds > 500);
  }
  REQUIRE_NO_VALIDATION_MESSAGES();
}

TEST_CASE("nearest boundary maps: jump flood equals its CPU mirror and is near-exact",
          "[kernel][semantic]") {
  auto& ctx = test::gpu();
  JfaComparison cmp;
  check_nearest_boundary(ctx, structured_labels(97, 61), 97, 61, 6, cmp);  // two class groups
  for (std::uint32_t seed : {1u, 2u, 3u})
    check_nearest_boundary(ctx, voronoi_labels(120, 90, 4, 30, seed), 120, 90, 4, cmp);
  check_nearest_boundary(ctx, voronoi_labels(64, 200, 7, 60, 9), 64, 200, 7, cmp);
  const double miss_rate = static_cast<double>(cmp.exact_misses) / static_cast<double>(cmp.entries);
  WARN("jump flood vs brute force: "
       << cmp.exact_misses << " of " << cmp.entries << " (pixel, class) entries not the nearest ("
       << 100.0 * miss_rate << " %), worst excess " << cmp.worst_excess_px << " px");
  CHECK(cmp.entries > 100000);
  CHECK(miss_rate < 0.005);
  CHECK(cmp.worst_excess_px < 3.0);
  REQUIRE_NO_VALIDATION_MESSAGES();
}

TEST_CASE("nearest boundary maps with a limited reach find every boundary pixel within it",
          "[kernel][semantic]") {
  auto& ctx = test::gpu();
  const std::uint32_t w = 150, h = 110, reach = 6;
  const auto labels = voronoi_labels(w, h, 4, 40, 21);
  engine::TypedBuffer<std::uint32_t> lb(ctx, std::span<const std::uint32_t>(labels));
  NearestBoundaryKernel k(ctx, w, h, reach);
  CHECK(k.passes() == 4);
  engine::Recorder rec(ctx);
  rec.begin();
  k.record(rec, lb.buffer(), 4);
  rec.submit_and_wait();
  const auto gpu = k.result(0).download<glm::uvec4>();
  REQUIRE(gpu == nearest_boundary_reference(labels, w, h, 0, 4, reach));
  const auto exact = nearest_boundary_exact(labels, w, h, 0, 4);
  std::size_t within = 0, misses = 0;
  for (std::size_t i = 0; i < gpu.size(); ++i)
    for (int c = 0; c < 4; ++c) {
      if (exact[i][c] == kNoSeed) continue;
      const glm::vec2 p(static_cast<float>(i % w), static_cast<float>(i / w));
      const double de = glm::length(glm::vec2(unpack_pixel(exact[i][c])) - p);
      if (de > reach) continue;
      ++within;
      REQUIRE(gpu[i][c] != kNoSeed);  // nothing within reach is lost
      misses += glm::length(glm::vec2(unpack_pixel(gpu[i][c])) - p) > de + 1e-4;
    }
  CHECK(within > 20000);
  CHECK(misses < within / 200);
  REQUIRE_NO_VALIDATION_MESSAGES();
}

TEST_CASE("nearest boundary maps: a frame without a class and a single class",
          "[kernel][semantic]") {
  auto& ctx = test::gpu();
  const std::uint32_t w = 40, h = 30;
  std::vector<std::uint32_t> labels(std::size_t{w} * h, 2);  // one class everywhere: no boundary
  engine::TypedBuffer<std::uint32_t> lb(ctx, std::span<const std::uint32_t>(labels));
  NearestBoundaryKernel k(ctx, w, h);
  engine::Recorder rec(ctx);
  rec.begin();
  k.record(rec, lb.buffer(), 3);
  rec.submit_and_wait();
  for (const auto& t : k.result(0).download<glm::uvec4>()) CHECK(t == glm::uvec4(kNoSeed));
  CHECK_THROWS_AS(k.record(rec, lb.buffer(), 9), std::invalid_argument);
  REQUIRE_NO_VALIDATION_MESSAGES();
}

namespace {

// A synthetic frame pair with semantic scores: surfels (with scores) from frame 0, observation
// (points, normals, scores, labels) from frame 4, a perturbed graph.
struct SemanticScene {
  CameraIntrinsics cam;
  std::vector<glm::vec4> points, normals, attributes, colours, frame_scores;
  std::vector<std::uint32_t> labels, excluded;
  SurfelArrays surfels;
  std::vector<GpuNode> nodes;
};

SemanticScene make_semantic_scene(std::uint32_t seed) {
  const auto params = synth::preset("tiny", true);
  const synth::SceneGenerator gen(params);
  const auto ci = gen.camera();
  SemanticScene s;
  s.cam = {static_cast<float>(ci.fx),
           static_cast<float>(ci.fy),
           static_cast<float>(ci.cx),
           static_cast<float>(ci.cy),
           ci.width,
           ci.height};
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
};

const Rigid kGlobal{glm::vec4(0.008f, -0.01f, 0.004f, 0.9999f),
                    glm::vec3(0.0004f, -0.0007f, 0.0005f)};

// Rows equal (valid flags may differ only at exact thresholds); returns the valid row count.
std::size_t compare_rows(const std::vector<float>& gpu, const std::vector<float>& ref,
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

}  // namespace

TEST_CASE("icp_terms with JSD and same-label weighting matches its reference",
          "[kernel][semantic]") {
  auto& ctx = test::gpu();
  const SemanticScene s = make_semantic_scene(11);
  SemanticDevice d(ctx, s);
  const IcpTermsKernel k(ctx);
  const auto rows_n = IcpTermsKernel::row_count(static_cast<std::uint32_t>(s.surfels.size()), 2);
  engine::TypedBuffer<float> rows(ctx, std::size_t{rows_n} * kIcpRowFloats),
      partials(ctx, 2 * k.group_count(rows_n));
  auto run = [&](const IcpSettings& st) {
    engine::Recorder rec(ctx);
    rec.begin();
    k.record(rec, s.cam, kGlobal, static_cast<std::uint32_t>(s.surfels.size()), 2, st,
             d.positions.buffer(), d.normals.buffer(), d.node_ids.buffer(), d.weights.buffer(),
             d.nodes.buffer(), d.affines.buffer(), d.points, d.normals_image, rows.buffer(),
             partials.buffer(), {1, &d.scores.buffer(), &d.frame_scores.buffer()});
    rec.submit_and_wait();
    return rows.download();
  };
  IcpSettings plain{0.01f, 0.7f, 1.0f};
  IcpSettings soft = plain, hard = plain;
  soft.semantic = SemanticIcp::jsd;
  soft.jsd_scale = 1.0f;
  hard.semantic = SemanticIcp::same_label;
  const auto ref_plain = icp_terms_reference(s.cam, kGlobal, s.nodes, s.surfels, s.points,
                                             s.normals, 2, plain, s.frame_scores);
  const auto ref_soft = icp_terms_reference(s.cam, kGlobal, s.nodes, s.surfels, s.points, s.normals,
                                            2, soft, s.frame_scores);
  const auto ref_hard = icp_terms_reference(s.cam, kGlobal, s.nodes, s.surfels, s.points, s.normals,
                                            2, hard, s.frame_scores);
  const std::size_t valid_soft = compare_rows(run(soft), ref_soft.rows, rows_n, 5e-5f);
  const std::size_t valid_hard = compare_rows(run(hard), ref_hard.rows, rows_n, 5e-5f);
  // The weighting does something: rho = (r_soft / r_plain)^2 lies in [1/2, 1] (ln 2 bound of
  // the JSD), and below 0.9 for a few pairs of disagreeing scores; hard drops pairs.
  std::size_t weak = 0;
  for (std::size_t r = 0; r < rows_n; ++r) {
    const float a = ref_soft.rows[r * kIcpRowFloats], b = ref_plain.rows[r * kIcpRowFloats];
    if (ref_soft.rows[r * kIcpRowFloats + 1] == 0.0f || std::abs(b) < 1e-7f) continue;
    const float rho = (a / b) * (a / b);
    REQUIRE(rho >= 0.5f - 1e-3f);
    REQUIRE(rho <= 1.0f + 1e-3f);
    weak += rho < 0.9f;
  }
  CHECK(valid_soft == ref_plain.count);
  CHECK(weak > 20);
  CHECK(valid_hard < ref_plain.count);
  CHECK(valid_hard > ref_plain.count / 2);
  REQUIRE_NO_VALIDATION_MESSAGES();
}

TEST_CASE("morph_terms (and morph_terms_many for graphs over 1024 nodes) match the reference",
          "[kernel][semantic]") {
  auto& ctx = test::gpu();
  for (const bool many : {false, true}) {
    CAPTURE(many);
    const SemanticScene s =
        many ? test::with_node_copies(make_semantic_scene(12)) : make_semantic_scene(12);
    REQUIRE((!many || s.nodes.size() > 1024));
    SemanticDevice d(ctx, s);
    NearestBoundaryKernel full(ctx, s.cam.width, s.cam.height);
    const MorphTermsKernel k(ctx);
    const std::uint32_t stride = 1;
    const auto n =
        MorphTermsKernel::sample_count(static_cast<std::uint32_t>(s.surfels.size()), stride);
    engine::TypedBuffer<float> rows(ctx, std::size_t{2} * n * kIcpRowFloats),
        partials(ctx, 2 * k.group_count(n));
    engine::TypedBuffer<std::uint32_t> pairs(ctx, 1);
    // Maps of limited reach (as the tracker uses: deep-inside surfels are skipped) and full ones.
    NearestBoundaryKernel near6(ctx, s.cam.width, s.cam.height, 6);
    for (const auto& [st, reach] :
         {std::pair{MorphSettings{1.3f, 0.0f, 0.001f, 0.5f, true, 5.0f}, 6u},
          std::pair{MorphSettings{1.0f, 4.0f, 0.01f, 0.0f, false, 1e9f}, 0u}}) {
      CAPTURE(st.dead_zone_px2, reach);
      NearestBoundaryKernel& nearest = reach ? near6 : full;
      engine::Recorder rec(ctx);
      rec.begin();
      nearest.record(rec, d.labels.buffer(), 4);
      k.record(rec, s.cam, kGlobal, static_cast<std::uint32_t>(s.surfels.size()), stride, 1, st,
               d.positions.buffer(), d.node_ids.buffer(), d.weights.buffer(), d.nodes.buffer(),
               d.affines.buffer(), d.scores.buffer(), d.labels.buffer(), d.excluded.buffer(),
               d.frame_scores.buffer(), d.points, nearest.result(0), nearest.result(0),
               rows.buffer(), partials.buffer(), pairs.buffer());
      rec.submit_and_wait();
      const std::vector<std::vector<glm::uvec4>> maps{
          nearest_boundary_reference(s.labels, s.cam.width, s.cam.height, 0, 4, reach)};
      const auto ref =
          morph_terms_reference(s.cam, kGlobal, s.nodes, s.surfels, s.labels, s.excluded, s.points,
                                s.frame_scores, maps, stride, st);
      // Compact rows: match the GPU's pairs (sorted by sample) with the reference's by sample.
      const std::uint32_t written = pairs.download()[0];
      const auto gpu = MorphTermsKernel::sorted_rows(rows.download(), written);
      const std::size_t pair = 2 * kIcpRowFloats;
      auto sample_of = [](const std::vector<float>& r, std::size_t pair_index) {
        return std::bit_cast<std::uint32_t>(r[pair_index * 2 * kIcpRowFloats + 2]);
      };
      std::vector<float> matched_gpu, matched_ref;
      std::size_t a = 0, b = 0, unmatched = 0;
      const std::size_t ref_pairs = ref.rows.size() / pair;
      while (a < written || b < ref_pairs) {
        if (a < written && b < ref_pairs && sample_of(gpu, a) == sample_of(ref.rows, b)) {
          matched_gpu.insert(matched_gpu.end(), &gpu[a * pair], &gpu[a * pair] + pair);
          matched_ref.insert(matched_ref.end(), &ref.rows[b * pair], &ref.rows[b * pair] + pair);
          ++a;
          ++b;
        } else if (b >= ref_pairs || (a < written && sample_of(gpu, a) < sample_of(ref.rows, b))) {
          ++a, ++unmatched;
        } else {
          ++b, ++unmatched;
        }
      }
      CHECK(unmatched <= 2);  // a term exactly at a threshold
      const std::size_t valid =
          compare_rows(matched_gpu, matched_ref, matched_gpu.size() / kIcpRowFloats, 1e-4f);
      CHECK(valid > 2 * 50);  // the perturbed graph puts surfels outside their regions
      const auto part = partials.download();
      double cost = 0, count = 0;
      for (std::size_t g = 0; g < part.size() / 2; ++g) {
        cost += part[2 * g];
        count += part[2 * g + 1];
      }
      CHECK(std::abs(count - ref.count) <= 2);
      CHECK(cost == Approx(ref.cost).epsilon(1e-2));
    }
  }
  REQUIRE_NO_VALIDATION_MESSAGES();
}

TEST_CASE("fusion_merge fuses semantic scores like its reference", "[kernel][semantic]") {
  auto& ctx = test::gpu();
  std::size_t merged_any = 0, merged_same_label = 0;
  for (const bool same_label_only : {false, true}) {
    CAPTURE(same_label_only);
    SemanticScene s = make_semantic_scene(13);
    SemanticDevice d(ctx, s);
    const std::size_t pixels = std::size_t{s.cam.width} * s.cam.height;
    engine::TypedBuffer<std::uint32_t> depth_map(ctx, pixels), index_map(ctx, pixels),
        flags(ctx, pixels);
    const FusionIndexMapKernel im(ctx);
    const FusionMergeKernel merge(ctx);
    MergeSettings st{0.003f, 0.8f, 50.0f};
    st.same_label_only = same_label_only;
    engine::Recorder rec(ctx);
    rec.begin();
    im.record(rec, s.cam, static_cast<std::uint32_t>(s.surfels.size()), d.positions.buffer(),
              depth_map.buffer(), index_map.buffer());
    merge.record(rec, s.cam.width, s.cam.height, 4, st, d.points, d.normals_image, d.attributes,
                 d.frame_colours.buffer(), index_map.buffer(), d.positions.buffer(),
                 d.normals.buffer(), d.colours.buffer(), flags.buffer(),
                 {1, &d.scores.buffer(), &d.frame_scores.buffer()});
    rec.submit_and_wait();
    const auto before = s.surfels.scores;
    const auto ref_index = fusion_index_map_reference(s.cam, s.surfels.positions);
    const auto ref_flags =
        fusion_merge_reference(s.cam.width, s.cam.height, 4, st, s.points, s.normals, s.attributes,
                               s.colours, ref_index, s.surfels, s.frame_scores);
    const auto gpu_flags = flags.download();
    std::size_t flag_mismatch = 0, merged = 0;
    for (std::size_t i = 0; i < pixels; ++i) {
      flag_mismatch += gpu_flags[i] != ref_flags[i];
      merged += ref_flags[i] == kMerged;
    }
    CHECK(flag_mismatch <= 2);
    (same_label_only ? merged_same_label : merged_any) = merged;
    const auto gpu = d.scores.download();
    std::size_t changed = 0;
    float worst = 0;
    for (std::size_t i = 0; i < gpu.size(); ++i) {
      for (int c = 0; c < 4; ++c)
        worst = std::max(worst, std::abs(gpu[i][c] - s.surfels.scores[i][c]));
      changed += glm::length(s.surfels.scores[i] - before[i]) > 1e-4f;
      CHECK(std::abs(gpu[i].x + gpu[i].y + gpu[i].z + gpu[i].w - 1.0f) < 1e-4f);
    }
    CHECK(worst < 1e-5f);
    CHECK(changed > 1000);
  }
  // The gate refuses merges across labels (the perturbed model puts some surfels on pixels of
  // another class), and only those.
  CHECK(merged_same_label < merged_any);
  CHECK(merged_same_label > merged_any * 8 / 10);
  REQUIRE_NO_VALIDATION_MESSAGES();
}
