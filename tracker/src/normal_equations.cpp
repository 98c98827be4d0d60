// The normal equations J^T J, J^T r of the terms' rows, by blocks of 7 (one per node).
#include "semsuper/tracker/solver.h"

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <glm/common.hpp>
#include <glm/geometric.hpp>

#include <algorithm>
#include <array>
#include <atomic>
#include <bit>
#include <chrono>
#include <cmath>
#include <cstring>
#include <exception>
#include <functional>
#include <latch>
#include <limits>
#include <numeric>
#include <stdexcept>
#include <string>
#include <thread>

#include "linear_solver.h"
#include "normal_equations_detail.h"
#include "semsuper/tracker/quaternion.h"
#include "step_helper.h"

namespace semsuper::tracker {

CoarseSpace coarse_space(const EdGraph& graph, double cell_m) {
  CoarseSpace c;
  const std::size_t blocks = graph.size() + 1;
  c.aggregate.assign(blocks, 0);
  c.prolongation.assign(blocks * kBlock * kBlock, 0.0);
  for (int i = 0; i < kBlock; ++i) c.prolongation[i * kBlock + i] = 1.0;  // T_g: itself
  c.count = 1;
  if (graph.size() == 0 || !(cell_m > 0)) return c;
  // Cubes of the node positions, numbered in the order their first node comes; larger cubes
  // while there are more than kMaxCoarseGroups (the coarse matrix is dense).
  glm::vec3 lo = graph.positions[0];
  for (const auto& p : graph.positions) lo = glm::min(lo, p);
  auto cube_of = [&](const glm::vec3& p) {
    return grid_cell_key(glm::floor(glm::dvec3(p - lo) / cell_m));
  };
  std::unordered_map<std::uint64_t, std::uint32_t> cube;
  for (;; cell_m *= 1.5) {
    cube.clear();
    for (const auto& p : graph.positions) cube.try_emplace(cube_of(p), 0);
    if (cube.size() <= kMaxCoarseGroups) break;
  }
  cube.clear();
  std::vector<glm::dvec3> centre;
  std::vector<std::uint32_t> members;
  for (std::size_t j = 0; j < graph.size(); ++j) {
    const std::uint64_t key = cube_of(graph.positions[j]);
    const auto [it, inserted] = cube.try_emplace(key, c.count);
    if (inserted) {
      ++c.count;
      centre.emplace_back(0.0);
      members.push_back(0);
    }
    c.aggregate[1 + j] = it->second;
    centre[it->second - 1] += glm::dvec3(graph.positions[j]);
    ++members[it->second - 1];
  }
  for (std::size_t k = 0; k < centre.size(); ++k) centre[k] /= members[k];
  // Columns: rotation vector w (q_xyz += w / 2, b += w x (g - centre)), q_w, translation.
  for (std::size_t j = 0; j < graph.size(); ++j) {
    double* P = &c.prolongation[(1 + j) * kBlock * kBlock];
    const glm::dvec3 d = glm::dvec3(graph.positions[j]) - centre[c.aggregate[1 + j] - 1];
    for (int i = 0; i < 3; ++i) P[i * kBlock + i] = 0.5;
    P[3 * kBlock + 3] = 1.0;
    // w x d = -[d]x w: rows b_x, b_y, b_z of the columns w_x, w_y, w_z.
    P[4 * kBlock + 1] = d.z;
    P[4 * kBlock + 2] = -d.y;
    P[5 * kBlock + 0] = -d.z;
    P[5 * kBlock + 2] = d.x;
    P[6 * kBlock + 0] = d.y;
    P[6 * kBlock + 1] = -d.x;
    for (int i = 0; i < 3; ++i) P[(4 + i) * kBlock + 4 + i] = 1.0;
  }
  return c;
}

void NormalEquations::set_coarse_space(CoarseSpace space) {
  coarse_ = std::move(space);
  solver_.reset();
}

NormalEquations::NormalEquations(std::size_t blocks)
    : blocks_(blocks),
      work_(blocks, 0),
      g_(blocks * kBlock, 0.0),
      a_(std::make_unique<Assembled>()),
      groups_(std::make_unique<GroupTable>()) {
  if (blocks <= kDenseIndexBlocks)
    dense_.assign(blocks * blocks, -1);
  else
    for (Part& part : parts_) part.index.reserve(blocks * 16);
  // T_g (row 0) meets every data row: it alone is about a third of the work.
  split_ = static_cast<std::uint32_t>(std::max<std::size_t>(1, blocks / 4));
}
NormalEquations::~NormalEquations() = default;
NormalEquations::NormalEquations(NormalEquations&&) noexcept = default;
NormalEquations& NormalEquations::operator=(NormalEquations&&) noexcept = default;

void NormalEquations::fix_block(std::uint32_t b) {
  if (std::find(fixed_.begin(), fixed_.end(), b) == fixed_.end()) fixed_.push_back(b);
  assembled_ = false;
}

void NormalEquations::clear() {
  assembled_ = false;
  for (Part& part : parts_) {
    if (!dense_.empty())
      for (const auto& [a, b] : part.keys) dense_[std::size_t{a} * blocks_ + b] = -1;
    part.index.clear();
    part.data.clear();
    part.keys.clear();
  }
  // The next build's split halves this build's work (the rows of one frame's builds meet the
  // same blocks). Where the split falls changes no sum: each block is summed in one part.
  const std::uint64_t total = std::accumulate(work_.begin(), work_.end(), std::uint64_t{0});
  if (total > 0) {
    std::uint64_t sum = 0;
    std::uint32_t s = 0;
    while (s < blocks_ && 2 * (sum + work_[s]) <= total) sum += work_[s++];
    split_ = std::max<std::uint32_t>(1, s);
    std::fill(work_.begin(), work_.end(), 0);
  }
  std::fill(g_.begin(), g_.end(), 0.0);
}

double* NormalEquations::block(std::uint32_t a, std::uint32_t b) {
  Part& part = parts_[owner(a)];
  if (!dense_.empty()) {  // a table of every pair: no hashing on the hot path
    std::int32_t& slot = dense_[std::size_t{a} * blocks_ + b];
    if (slot < 0) {
      slot = static_cast<std::int32_t>(part.keys.size());
      part.keys.emplace_back(a, b);
      part.data.resize(part.data.size() + kStoredBlock, 0.0);
    }
    return &part.data[static_cast<std::size_t>(slot) * kStoredBlock];
  }
  const std::uint64_t key = (static_cast<std::uint64_t>(a) << 32) | b;
  auto [it, inserted] = part.index.try_emplace(key, part.keys.size());
  if (inserted) {
    part.keys.emplace_back(a, b);
    part.data.resize(part.data.size() + kStoredBlock, 0.0);
  }
  return &part.data[it->second * kStoredBlock];
}

void NormalEquations::add_residual(double r, std::span<const std::uint32_t> blocks,
                                   std::span<const double> jac) {
  assembled_ = false;
  // Merge repeated blocks (a surfel skinned to fewer than 4 distinct nodes), then sort so that
  // every stored pair has a <= b.
  std::uint32_t ids[5];
  double seg[5][kBlock];
  std::size_t n = 0;
  for (std::size_t i = 0; i < blocks.size(); ++i) {
    std::size_t k = 0;
    while (k < n && ids[k] != blocks[i]) ++k;
    if (k == n) {
      ids[n] = blocks[i];
      std::fill(seg[n], seg[n] + kBlock, 0.0);
      ++n;
    }
    for (int c = 0; c < kBlock; ++c) seg[k][c] += jac[i * kBlock + c];
  }
  for (std::size_t i = 0; i < n; ++i)
    for (int c = 0; c < kBlock; ++c) g_[ids[i] * kBlock + c] += seg[i][c] * r;
  for (std::size_t i = 0; i < n; ++i)
    for (std::size_t k = 0; k < n; ++k) {
      if (ids[i] > ids[k]) continue;
      double* B = block(ids[i], ids[k]);
      for (int a = 0; a < kBlock; ++a) {
        const double ja = seg[i][a];
        if (ja == 0.0) continue;
        for (int b = 0; b < kBlock; ++b) B[a * 8 + b] += ja * seg[k][b];
      }
    }
}

// Rows by their four node ids (sorted), in an open-addressing table kept across calls; a
// slot is empty unless its stamp is the call's.
struct NormalEquations::GroupTable {
  struct Slot {
    std::array<std::uint32_t, 4> key;
    std::uint32_t group, stamp = 0;
  };
  std::vector<Slot> slots;
  std::uint32_t stamp = 0;
  std::vector<std::uint32_t> group_of, count;  // per valid row, per group
  std::vector<const float*> valid;
};

void NormalEquations::group_rows(std::span<const Rows> terms) {
  GroupTable& t = *groups_;
  t.valid.clear();
  t.group_of.clear();
  t.count.clear();
  // At most half full: a table of four times the last call's groups (small enough for the
  // cache), grown and the call restarted when the rows have more.
  const std::size_t capacity = std::bit_ceil(std::max<std::size_t>(1024, 4 * group_begin_.size()));
  if (t.slots.size() < capacity) t.slots.assign(capacity, {});
  if (++t.stamp == 0) {
    t.slots.assign(t.slots.size(), {});
    t.stamp = 1;
  }
  const std::size_t mask = t.slots.size() - 1;
  std::uint32_t row_index = 0;
  for (const Rows& term : terms)
    for (std::uint32_t row = 0; row < term.count; ++row, ++row_index) {
      const float* r = &term.rows[std::size_t{row} * kIcpRowFloats];
      if (r[1] == 0.0f) continue;
      std::array<std::uint32_t, 4> key;
      for (int k = 0; k < 4; ++k) {
        key[k] = std::bit_cast<std::uint32_t>(r[4 + k]);
        if (key[k] >= blocks_ - 1)
          throw std::out_of_range("solver row " + std::to_string(row_index) + " names node " +
                                  std::to_string(key[k]) + " of " + std::to_string(blocks_ - 1));
      }
      auto order = [&](int i, int j) {  // a sorting network over the four
        if (key[i] > key[j]) std::swap(key[i], key[j]);
      };
      order(0, 1), order(2, 3), order(0, 2), order(1, 3), order(1, 2);
      std::uint64_t h = 0;
      for (const std::uint32_t id : key) h = (h ^ id) * 0x9E3779B97F4A7C15ull;
      std::size_t s = (h >> 32) & mask;
      while (t.slots[s].stamp == t.stamp && t.slots[s].key != key) s = (s + 1) & mask;
      GroupTable::Slot& slot = t.slots[s];
      if (slot.stamp != t.stamp) {
        if (2 * (t.count.size() + 1) > t.slots.size()) {
          group_begin_.assign(2 * t.slots.size(), 0);  // sizes the next table
          group_rows(terms);
          return;
        }
        slot = {key, static_cast<std::uint32_t>(t.count.size()), t.stamp};
        t.count.push_back(0);
      }
      ++t.count[slot.group];
      t.group_of.push_back(slot.group);
      t.valid.push_back(r);
    }
  group_begin_.assign(t.count.size() + 1, 0);
  for (std::size_t g = 0; g < t.count.size(); ++g)
    group_begin_[g + 1] = group_begin_[g] + t.count[g];
  row_order_.resize(t.valid.size());
  for (std::size_t g = 0; g < t.count.size(); ++g) t.count[g] = group_begin_[g];  // next free
  for (std::size_t i = 0; i < t.valid.size(); ++i)
    row_order_[t.count[t.group_of[i]]++] = t.valid[i];
}

void NormalEquations::add_rows(std::span<const Rows> terms) {
  add_rows_after(terms, {});
}

double NormalEquations::add_terms(std::span<const Rows> terms, const EdGraph& graph,
                                  const DeformationParams& params, const SolverParams& weights) {
  double cost = 0;
  add_rows_after(terms, [&] { cost = add_regularisers(graph, params, weights); });
  return cost;
}

void NormalEquations::add_rows_after(std::span<const Rows> terms,
                                     const std::function<void()>& first) {
  assembled_ = false;
  std::size_t total = 0;
  for (const Rows& t : terms) {
    if (t.rows.size() < std::size_t{t.count} * kIcpRowFloats)
      throw std::invalid_argument("solver rows: " + std::to_string(t.count) + " rows in " +
                                  std::to_string(t.rows.size()) + " floats");
    total += t.count;
  }
  if (!parallel_ || total < kParallelRows || std::thread::hardware_concurrency() < 2 ||
      split_ >= blocks_) {
    if (first) first();
    group_rows(terms);
    add_row_part(0);
    add_row_part(1);
    return;
  }
  // The second thread runs `first` while this one groups the rows; then each adds its part.
  std::exception_ptr failed;
  std::atomic<bool> abandon = false;
  std::latch first_done(1), grouped(1);
  std::thread second([&] {
    bool signalled = false;  // first_done counts down once
    try {
      if (first) first();
      signalled = true;
      first_done.count_down();
      grouped.wait();
      if (!abandon) add_row_part(1);
    } catch (...) {
      failed = std::current_exception();
      if (!signalled) first_done.count_down();
    }
  });
  try {
    group_rows(terms);
  } catch (...) {
    abandon = true;
    grouped.count_down();
    second.join();
    throw;
  }
  grouped.count_down();
  first_done.wait();
  try {
    if (!failed) add_row_part(0);
  } catch (...) {
    second.join();
    throw;
  }
  second.join();
  if (failed) std::rethrow_exception(failed);
}

namespace {
// One group's sums: kMaxIds blocks (T_g and up to 4 nodes), their 7 x 7 products, each row
// padded to 8 columns as one V8, so that the inner loop is whole vectors.
constexpr int kMaxIds = 5;
struct GroupSums {
  V8 jtj[kMaxIds][kMaxIds][kBlock];
  V8 jtr[kMaxIds];
};

// widen (normal_equations_detail.h) with the fourth zeroed: a row's padding float, not always 0.
inline void widen3(V4& v, const float* p) {
  widen(v, p);
  v[3] = 0.0;
}

// The group's rows into `sums` for the block rows i with own[i] (and columns k >= i): each
// row's segments (repeated nodes merged) s_i into `seg` (kMaxIds x 8 doubles a row, 64-byte
// aligned), then per block pair the sum over the rows of s_i s_k^T in seven accumulators that
// stay in registers (summed into memory row by row, the loads and stores were the bound), and
// of s_i r. Each entry is summed over the rows in row order: the sums do not depend on the
// threads, nor on the clone (an AVX-512 one does a block row in one vector, AVX2 in two).
constexpr std::uint32_t kAhead = 4;
SEMSUPER_VECTOR_CLONES
void sum_group(const float* const* rows, std::uint32_t count, const std::uint32_t* ids, int n,
               const bool* own, GroupSums& sums, double* seg, double* res) {
  constexpr std::size_t kRowDoubles = kMaxIds * 8;
  for (std::uint32_t q = 0; q < count; ++q) {
    const float* r = rows[q];
    // The rows are scattered (grouped by pointer): fetch a few ahead, their three lines each.
    if (q + kAhead < count)
      for (int line = 0; line < 3; ++line) __builtin_prefetch(rows[q + kAhead] + 16 * line);
    double* s = seg + q * kRowDoubles;
    V4 v0, v1;
    widen(v0, r + 8);
    widen3(v1, r + 12);
    store4(s, v0), store4(s + 4, v1);
    if (n == kMaxIds) {  // four distinct nodes (every row of the group): each its own segment
      for (int k = 0; k < 4; ++k) {
        const std::uint32_t id = 1 + std::bit_cast<std::uint32_t>(r[4 + k]);
        const int m = 1 + (id > ids[1]) + (id > ids[2]) + (id > ids[3]);  // ids ascending
        widen(v0, r + 16 + 8 * k);
        widen3(v1, r + 20 + 8 * k);
        store4(s + 8 * m, v0), store4(s + 8 * m + 4, v1);
      }
    } else {  // repeated nodes: their segments summed
      std::fill(s + 8, s + 8 * n, 0.0);
      for (int k = 0; k < 4; ++k) {
        const std::uint32_t id = 1 + std::bit_cast<std::uint32_t>(r[4 + k]);
        int m = 1;
        while (ids[m] != id) ++m;
        V4 y0, y1;
        widen(v0, r + 16 + 8 * k);
        widen3(v1, r + 20 + 8 * k);
        load4(y0, s + 8 * m), load4(y1, s + 8 * m + 4);
        store4(s + 8 * m, y0 + v0), store4(s + 8 * m + 4, y1 + v1);
      }
    }
    res[q] = r[0];
  }
  for (int i = 0; i < n; ++i) {
    if (!own[i]) continue;
    V8 g = {};
    for (std::uint32_t q = 0; q < count; ++q) {
      V8 si;
      load8(si, seg + q * kRowDoubles + 8 * i);
      g += si * res[q];
    }
    sums.jtr[i] = g;
    for (int k = i; k < n; ++k) {
      V8 acc[kBlock];
#pragma GCC unroll 7
      for (int a = 0; a < kBlock; ++a) acc[a] = V8{};
      for (std::uint32_t q = 0; q < count; ++q) {
        const double* s = seg + q * kRowDoubles;
        const double* si = s + 8 * i;  // broadcast from memory (a copy stalls on forwarding)
        V8 sk;
        load8(sk, s + 8 * k);
        // Unrolled, or the accumulators live in memory and each multiply-add waits on a store.
#pragma GCC unroll 7
        for (int a = 0; a < kBlock; ++a) acc[a] += si[a] * sk;
      }
#pragma GCC unroll 7
      for (int a = 0; a < kBlock; ++a) sums.jtj[i][k][a] = acc[a];
    }
  }
}
}  // namespace

void NormalEquations::add_row_part(int part) {
  GroupSums sums;
  // The group's rows' segments, aligned to 64 bytes (a block segment to a cache line), and
  // residuals.
  std::vector<double> seg_storage, res;
  double* seg = nullptr;
  for (std::size_t g = 0; g + 1 < group_begin_.size(); ++g) {
    const float* const* rows = &row_order_[group_begin_[g]];
    const std::uint32_t count = group_begin_[g + 1] - group_begin_[g];
    // The group's blocks, ascending: T_g, then its distinct nodes.
    std::uint32_t ids[kMaxIds] = {0};
    int n = 1;
    for (int k = 0; k < 4; ++k) {
      const std::uint32_t id = 1 + std::bit_cast<std::uint32_t>(rows[0][4 + k]);
      if (std::find(ids + 1, ids + n, id) == ids + n) ids[n++] = id;
    }
    for (int i = 2; i < n; ++i)  // insertion sort of the (at most 4) nodes
      for (int j = i; j > 1 && ids[j - 1] > ids[j]; --j) std::swap(ids[j - 1], ids[j]);
    bool own[kMaxIds], any = false;
    for (int i = 0; i < n; ++i) any |= own[i] = owner(ids[i]) == part;
    if (!any) continue;
    if (res.size() < count) {
      seg_storage.assign(std::size_t{count} * kMaxIds * 8 + 8, 0.0);
      res.resize(count);
      const auto at = reinterpret_cast<std::uintptr_t>(seg_storage.data());
      seg = reinterpret_cast<double*>((at + 63) & ~std::uintptr_t{63});
    }
    sum_group(rows, count, ids, n, own, sums, seg, res.data());
    for (int i = 0; i < n; ++i) {
      if (!own[i]) continue;
      for (int c = 0; c < kBlock; ++c) g_[ids[i] * kBlock + c] += sums.jtr[i][c];
      // The work of a block: its rows' products plus its scatter, weighted as 4 rows (not
      // tuned: with 0 to 24 the threads' times on lab rows stayed within 10-25 % of each other).
      work_[ids[i]] += (std::uint64_t{count} + 4) * static_cast<std::uint64_t>(n - i);
      for (int k = i; k < n; ++k) {
        double* B = block(ids[i], ids[k]);  // rows padded to 8: a V8 a row
        for (int a = 0; a < kBlock; ++a) {
          V8 v;
          load8(v, B + a * 8);
          store8(B + a * 8, v + sums.jtj[i][k][a]);
        }
      }
    }
  }
}

}  // namespace semsuper::tracker
