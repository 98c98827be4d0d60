// partial_sums (the solver's reduction pattern) against its CPU reference.
#include <catch2/catch.hpp>

#include <cmath>
#include <cstring>
#include <random>

#include "gpu_test_support.h"
#include "semsuper/engine/buffer.h"
#include "semsuper/engine/recorder.h"
#include "semsuper/tracker/partial_sums.h"

using namespace semsuper;

namespace {
std::vector<float> run(const tracker::PartialSumsKernel& k, const std::vector<float>& rows,
                       std::uint32_t row_count) {
  auto& ctx = test::gpu();
  engine::TypedBuffer<float> in(ctx, std::span<const float>(rows));
  engine::TypedBuffer<float> out(ctx, std::size_t{k.group_count(row_count)} * k.width());
  engine::Recorder rec(ctx);
  rec.begin();
  k.record(rec, in.buffer(), row_count, out.buffer());
  rec.submit_and_wait();
  return out.download();
}
}  // namespace

TEST_CASE("partial_sums matches the reference per workgroup and in total", "[kernel]") {
  auto& ctx = test::gpu();
  std::mt19937 rng(1234);
  std::uniform_real_distribution<float> u(-10.0f, 10.0f);
  for (std::uint32_t width : {1u, 7u, 36u}) {
    for (std::uint32_t rows_per_invocation : {1u, 4u}) {
      const tracker::PartialSumsKernel kernel(ctx, width, rows_per_invocation);
      for (std::uint32_t row_count : {1u, 13u, 1000u, 641u * 479u}) {
        CAPTURE(width, rows_per_invocation, row_count);
        std::vector<float> rows(std::size_t{row_count} * width);
        for (auto& x : rows) x = u(rng);
        const auto gpu = run(kernel, rows, row_count);
        const auto ref = tracker::partial_sums_reference(rows, width, kernel.rows_per_group());
        REQUIRE(gpu.size() == ref.size());
        // Float sums in another order: bound by the sum of magnitudes of each group.
        std::vector<double> magnitude(ref.size(), 0.0);
        for (std::size_t r = 0; r < row_count; ++r)
          for (std::uint32_t c = 0; c < width; ++c)
            magnitude[(r / kernel.rows_per_group()) * width + c] += std::abs(rows[r * width + c]);
        std::size_t bad = 0;
        for (std::size_t i = 0; i < ref.size(); ++i)
          if (std::abs(gpu[i] - ref[i]) > 1e-6 * magnitude[i] + 1e-6) ++bad;
        CHECK(bad == 0);
        const auto total = tracker::sum_rows(gpu, width);
        const auto expected = tracker::sum_rows(rows, width);
        for (std::uint32_t c = 0; c < width; ++c)
          CHECK(std::abs(total[c] - expected[c]) <= 1e-6 * 10.0 * row_count + 1e-6);
      }
    }
  }
  REQUIRE_NO_VALIDATION_MESSAGES();
}

TEST_CASE("partial_sums is deterministic: the same input gives bit-identical partials",
          "[kernel]") {
  auto& ctx = test::gpu();
  const tracker::PartialSumsKernel kernel(ctx, 27);
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  const std::uint32_t n = 300000;
  std::vector<float> rows(std::size_t{n} * 27);
  for (auto& x : rows) x = u(rng);
  const auto a = run(kernel, rows, n);
  const auto b = run(kernel, rows, n);
  REQUIRE(a.size() == b.size());
  CHECK(std::memcmp(a.data(), b.data(), a.size() * sizeof(float)) == 0);
  REQUIRE_NO_VALIDATION_MESSAGES();
}

TEST_CASE("partial_sums rejects widths it cannot reduce", "[kernel]") {
  auto& ctx = test::gpu();
  CHECK_THROWS_AS(tracker::PartialSumsKernel(ctx, 0), std::invalid_argument);
  CHECK_THROWS_AS(tracker::PartialSumsKernel(ctx, 129), std::invalid_argument);
}
