// Random solver rows in icp_terms' layout (r, weight, ids, T_g and four node segments) for the
// solver's and the linear solvers' unit tests.
#pragma once
#include <algorithm>
#include <bit>
#include <cstdint>
#include <random>
#include <vector>

#include "semsuper/tracker/solver.h"

namespace semsuper::test {

struct RowShape {
  std::uint32_t invalid_every = 7, invalid_at = 3;  ///< row i has weight 0 when i % every == at
  std::uint32_t spread = 2;  ///< a row's four ids lie within this of a random node
  /// The padding floats (r[15], each segment's [7]) set to values that must not enter the sums.
  bool poison_padding = false;
};

/// `count` rows over `nodes` nodes: each row's four ids near a random node (repeats included,
/// as for a surfel skinned to fewer than four distinct nodes), the values normal.
inline std::vector<float> random_solver_rows(std::uint32_t count, std::uint32_t nodes,
                                             unsigned seed, const RowShape& shape = {}) {
  using tracker::kBlock;
  std::mt19937 rng(seed);
  std::normal_distribution<float> n(0, 1);
  std::uniform_int_distribution<std::uint32_t> pick(0, nodes - 1), near(0, shape.spread);
  std::vector<float> rows(std::size_t{count} * tracker::kIcpRowFloats, 0.0f);
  for (std::uint32_t i = 0; i < count; ++i) {
    float* r = &rows[std::size_t{i} * tracker::kIcpRowFloats];
    r[0] = n(rng);
    r[1] = i % shape.invalid_every == shape.invalid_at ? 0.0f : 1.0f;
    const std::uint32_t base = pick(rng);
    for (int k = 0; k < 4; ++k)
      r[4 + k] = std::bit_cast<float>(std::min(nodes - 1, base + near(rng)));
    for (int c = 0; c < kBlock; ++c) r[8 + c] = n(rng);
    if (shape.poison_padding) r[15] = 1e30f;
    for (int k = 0; k < 4; ++k) {
      for (int c = 0; c < kBlock; ++c) r[16 + 8 * k + c] = n(rng);
      if (shape.poison_padding) r[16 + 8 * k + 7] = -3e30f;
    }
  }
  return rows;
}

}  // namespace semsuper::test
