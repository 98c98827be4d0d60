// fusion_index_map (exact) and fusion_merge (its reference, with and without semantic scores).
#include <catch2/catch.hpp>
#include <glm/geometric.hpp>

#include <bit>
#include <cmath>
#include <random>

#include "gpu_test_support.h"
#include "semsuper/engine/buffer.h"
#include "semsuper/engine/image.h"
#include "semsuper/engine/recorder.h"
#include "semsuper/tracker/fusion_index_map.h"
#include "semsuper/tracker/fusion_merge.h"
#include "semsuper/tracker/warp_surfels.h"
#include "surfel_scene.h"

using namespace semsuper;
using namespace semsuper::tracker;
using namespace semsuper::test;

TEST_CASE("fusion_index_map is exact and fusion_merge matches its reference", "[kernel][tracker]") {
  auto& ctx = test::gpu();
  const bool keep_colour = GENERATE(false, true);
  CAPTURE(keep_colour);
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
  MergeSettings st{0.003f, 0.8f, 50.0f};
  st.keep_colour = keep_colour;
  const auto colours_before = s.surfels.colours;
  engine::Recorder rec(ctx);
  rec.begin();
  im.record(rec, s.cam, d.view(), depth_map.buffer(), index_map.buffer());
  FrameMaps maps;
  maps.points = &pi;
  maps.normals = &ni;
  maps.attributes = &ai;
  maps.colours = &colours.buffer();
  merge.record(rec, s.cam.width, s.cam.height, 5, st, maps, d.view(), index_map.buffer(),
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
  // Merged surfels were marked seen either way; their colour changed only when averaged.
  std::size_t recoloured = 0, marked = 0;
  for (std::size_t i = 0; i < colours_before.size(); ++i) {
    recoloured += glm::length(glm::vec3(s.surfels.colours[i] - colours_before[i])) > 1e-6f;
    marked += s.surfels.colours[i].w == 5.0f && colours_before[i].w != 5.0f;
  }
  CHECK(marked > pixels / 5);
  if (keep_colour)
    CHECK(recoloured == 0);
  else
    CHECK(recoloured > pixels / 10);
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
    const auto surfels = d.view(static_cast<std::uint32_t>(s.surfels.size()));
    im.record(rec, s.cam, surfels, depth_map.buffer(), index_map.buffer());
    merge.record(rec, s.cam.width, s.cam.height, 4, st, d.frame(), surfels, index_map.buffer(),
                 flags.buffer());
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
