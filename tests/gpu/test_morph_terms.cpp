// morph_terms (and morph_terms_many) against the CPU reference; its candidate marks against
// morph_candidates_reference, and a dispatch over the listed candidates gives the same rows.
#include <catch2/catch.hpp>
#include <glm/geometric.hpp>

#include <algorithm>
#include <bit>
#include <cmath>
#include <iterator>
#include <random>
#include <tuple>

#include "gpu_test_support.h"
#include "semsuper/engine/buffer.h"
#include "semsuper/engine/image.h"
#include "semsuper/engine/recorder.h"
#include "semsuper/tracker/morph_terms.h"
#include "semsuper/tracker/nearest_boundary.h"
#include "semsuper/tracker/partial_sums.h"
#include "surfel_scene.h"

using namespace semsuper;
using namespace semsuper::tracker;
using namespace semsuper::test;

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
    // The third: maps only for classes 0, 2 and 3 (slots 0-2), as if class 1 were absent: its
    // surfels find no boundary (no terms), the others read their maps from the moved slots.
    const ClassSlots without1{0xffff21f0u, 1};
    for (const auto& [settings, reach, slots] :
         {std::tuple{MorphSettings{1.3f, 0.0f, 0.001f, 0.5f, true, 5.0f}, 6u, ClassSlots::all(4)},
          std::tuple{MorphSettings{1.0f, 4.0f, 0.01f, 0.0f, false, 1e9f}, 0u, ClassSlots::all(4)},
          std::tuple{MorphSettings{1.3f, 0.0f, 0.001f, 0.5f, true, 5.0f}, 6u, without1}}) {
      MorphSettings st = settings;
      st.class_slots = slots.packed;
      CAPTURE(st.dead_zone_px2, reach, slots.packed);
      NearestBoundaryKernel& nearest = reach ? near6 : full;
      engine::Recorder rec(ctx);
      rec.begin();
      nearest.record(rec, d.labels.buffer(), slots);
      k.record(rec, s.cam, d.view(static_cast<std::uint32_t>(s.surfels.size())),
               d.tables(kSemanticGlobal), d.frame(), nearest.result(0), nearest.result(0), stride,
               st, rows.buffer(), partials.buffer(), pairs.buffer());
      rec.submit_and_wait();
      const std::vector<std::vector<glm::uvec4>> maps{
          nearest_boundary_reference(s.labels, s.cam.width, s.cam.height, 0, slots, reach)};
      const auto ref =
          morph_terms_reference(s.cam, kSemanticGlobal, s.nodes, s.surfels, s.labels, s.excluded,
                                s.points, s.frame_scores, maps, stride, st);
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
      const auto sums = sum_rows(part, 2);  // cost, count per workgroup
      const double cost = sums[0], count = sums[1];
      CHECK(std::abs(count - ref.count) <= 2);
      CHECK(cost == Approx(ref.cost).epsilon(1e-2));
    }
  }
  REQUIRE_NO_VALIDATION_MESSAGES();
}

TEST_CASE("morph_terms: marked candidates as the reference lists them; listed, the same rows",
          "[kernel][semantic]") {
  auto& ctx = test::gpu();
  for (const bool many : {false, true}) {
    CAPTURE(many);
    const SemanticScene s =
        many ? test::with_node_copies(make_semantic_scene(12)) : make_semantic_scene(12);
    SemanticDevice d(ctx, s);
    const MorphTermsKernel k(ctx);
    const std::uint32_t stride = 2;
    const auto count = static_cast<std::uint32_t>(s.surfels.size());
    const auto n = MorphTermsKernel::sample_count(count, stride);
    NearestBoundaryKernel nearest(ctx, s.cam.width, s.cam.height, 6);  // deep inside: beyond 6
    const MorphSettings st{1.3f, 0.0f, 0.001f, 0.5f, true, 5.0f};
    engine::TypedBuffer<float> rows(ctx, std::size_t{2} * n * kIcpRowFloats),
        partials(ctx, 2 * k.group_count(n));
    engine::TypedBuffer<std::uint32_t> pairs(ctx, 1), marks(ctx, n), list(ctx, n);
    auto run = [&](const MorphSamples& visit, std::uint32_t groups) {
      engine::Recorder rec(ctx);
      rec.begin();
      nearest.record(rec, d.labels.buffer(), 4);
      k.record(rec, s.cam, d.view(count), d.tables(kSemanticGlobal), d.frame(), nearest.result(0),
               nearest.result(0), stride, st, rows.buffer(), partials.buffer(), pairs.buffer(),
               visit);
      rec.submit_and_wait();
      const std::uint32_t written = pairs.download()[0];
      const auto part = partials.download();
      const auto sums = sum_rows(std::span<const float>(part).first(std::size_t{2} * groups), 2);
      return std::tuple{MorphTermsKernel::sorted_rows(rows.download(), written), sums[0], sums[1]};
    };
    MorphSamples marking;
    marking.mark = &marks.buffer();
    const auto [all_rows, all_cost, all_count] = run(marking, k.group_count(n));
    const auto flags = marks.download();
    std::vector<std::uint32_t> candidates;
    for (std::uint32_t i = 0; i < n; ++i)
      if (flags[i] != 0) candidates.push_back(i);
    const std::vector<std::vector<glm::uvec4>> maps{
        nearest_boundary_reference(s.labels, s.cam.width, s.cam.height, 0, ClassSlots::all(4), 6)};
    const auto ref = morph_candidates_reference(s.cam, s.surfels, s.labels, maps, stride);
    INFO(candidates.size() << " candidates of " << n << ", reference " << ref.size());
    CHECK(candidates.size() > 20);     // near the boundaries and where the scene moved
    CHECK(candidates.size() < n / 2);  // most samples lie deep inside their region
    std::vector<std::uint32_t> differ;
    std::set_symmetric_difference(candidates.begin(), candidates.end(), ref.begin(), ref.end(),
                                  std::back_inserter(differ));
    CHECK(differ.size() <= 2);  // a projection exactly on a pixel boundary
    // Only the candidates: the same rows, bit for bit, and the same count and cost.
    list.upload(candidates);
    MorphSamples listed;
    listed.list = &list.buffer();
    listed.listed = static_cast<std::uint32_t>(candidates.size());
    const auto groups = k.group_count(listed.listed);
    const auto [some_rows, some_cost, some_count] = run(listed, groups);
    CHECK(all_rows.size() > 2 * 10 * kIcpRowFloats);
    CHECK(some_rows == all_rows);
    CHECK(some_count == all_count);
    CHECK(some_cost == Approx(all_cost).epsilon(1e-6));
    // An empty list: no dispatch, no rows.
    listed.listed = 0;
    const auto [no_rows, no_cost, no_count] = run(listed, 0);
    CHECK(no_rows.empty());
    CHECK(no_count == 0.0);
  }
  REQUIRE_NO_VALIDATION_MESSAGES();
}
