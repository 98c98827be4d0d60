// Nearest boundary maps (class_boundaries + jump_flood) against their CPU references: exact
// against the CPU mirror, measured against brute force.
#include <catch2/catch.hpp>
#include <glm/geometric.hpp>

#include <bit>
#include <cmath>
#include <random>

#include "gpu_test_support.h"
#include "semsuper/engine/buffer.h"
#include "semsuper/engine/image.h"
#include "semsuper/engine/recorder.h"
#include "semsuper/tracker/nearest_boundary.h"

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
    const auto mirror = nearest_boundary_reference(labels, w, h, g, ClassSlots::all(classes));
    REQUIRE(gpu == mirror);  // integer results: bit-exact, ties included
    const auto exact = nearest_boundary_exact(labels, w, h, g, ClassSlots::all(classes));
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
      const auto ref = class_boundaries_reference(labels, w, h, g, ClassSlots::all(classes));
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
  REQUIRE(gpu == nearest_boundary_reference(labels, w, h, 0, ClassSlots::all(4), reach));
  const auto exact = nearest_boundary_exact(labels, w, h, 0, ClassSlots::all(4));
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

TEST_CASE("class slots: only the classes present, in ascending slots", "[semantic]") {
  const std::vector<std::uint32_t> labels{0, 2, 2, 5, 7, 9, 255};
  const ClassSlots s = ClassSlots::present(labels, 8);
  CHECK(s.groups == 1);  // classes 0, 2, 5, 7: one image
  CHECK(s.slot(0) == 0);
  CHECK(s.slot(2) == 1);
  CHECK(s.slot(5) == 2);
  CHECK(s.slot(7) == 3);
  for (std::uint32_t c : {1u, 3u, 4u, 6u, 8u, 9u}) CHECK(s.slot(c) == ClassSlots::kAbsent);
  CHECK(ClassSlots::present(labels, 6).groups == 1);
  CHECK(ClassSlots::present(labels, 6).slot(7) == ClassSlots::kAbsent);  // beyond class_count
  const ClassSlots all = ClassSlots::all(6);
  CHECK(all.groups == 2);
  for (std::uint32_t c = 0; c < 6; ++c) CHECK(all.slot(c) == c);
  CHECK(all.slot(6) == ClassSlots::kAbsent);
  CHECK(ClassSlots::all(8).packed == 0x76543210u);
  CHECK(ClassSlots::present(std::vector<std::uint32_t>{}, 4).groups == 0);
  CHECK_THROWS_AS(ClassSlots::all(9), std::invalid_argument);
}

TEST_CASE("nearest boundary maps of the classes present: the kernel equals its CPU mirror",
          "[kernel][semantic]") {
  // Eight classes, of which 1, 3 and 4 never appear (and 2 only as one pixel): the maps of the
  // five present fit two images as the slots say, and each class's map is the one it has when
  // every class is held (absent classes had kNoSeed everywhere).
  auto& ctx = test::gpu();
  const std::uint32_t w = 131, h = 77;
  auto labels = voronoi_labels(w, h, 8, 50, 33);
  for (auto& l : labels)
    if (l == 1 || l == 2 || l == 3 || l == 4) l = 0;
  labels[5 * w + 9] = 2;
  engine::TypedBuffer<std::uint32_t> lb(ctx, std::span<const std::uint32_t>(labels));
  for (const std::uint32_t reach : {0u, 6u}) {
    NearestBoundaryKernel present(ctx, w, h, reach), full(ctx, w, h, reach);
    const ClassSlots slots = ClassSlots::present(labels, 8);
    REQUIRE(slots.groups == 2);
    engine::Recorder rec(ctx);
    rec.begin();
    present.record(rec, lb.buffer(), slots);
    full.record(rec, lb.buffer(), 8);
    rec.submit_and_wait();
    std::vector<std::vector<glm::uvec4>> compact, every;
    for (std::uint32_t g = 0; g < 2; ++g) {
      compact.push_back(present.result(g).download<glm::uvec4>());
      every.push_back(full.result(g).download<glm::uvec4>());
      REQUIRE(compact[g] == nearest_boundary_reference(labels, w, h, g, slots, reach));
      REQUIRE(every[g] == nearest_boundary_reference(labels, w, h, g, ClassSlots::all(8), reach));
    }
    std::size_t seeds = 0;
    for (std::uint32_t c = 0; c < 8; ++c) {
      const std::uint32_t slot = slots.slot(c);
      for (std::size_t i = 0; i < labels.size(); ++i) {
        const std::uint32_t want = every[c / 4][i][static_cast<int>(c % 4)];
        if (slot == ClassSlots::kAbsent) {
          REQUIRE(want == kNoSeed);
          continue;
        }
        REQUIRE(compact[slot / 4][i][static_cast<int>(slot % 4)] == want);
        seeds += want != kNoSeed;
      }
    }
    CHECK(seeds > 5000);
  }
  REQUIRE_NO_VALIDATION_MESSAGES();
}
