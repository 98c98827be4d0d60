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

#include "semsuper/tracker/quaternion.h"
#include "step_helper.h"

namespace semsuper::tracker {

namespace {
using Clock = std::chrono::steady_clock;
using dvec3 = glm::dvec3;
using dvec4 = glm::dvec4;

dvec4 q_of(const DeformationParams& p, std::size_t block) {
  const double* v = &p.x[block * kBlock];
  return {v[0], v[1], v[2], v[3]};
}
dvec3 t_of(const DeformationParams& p, std::size_t block) {
  const double* v = &p.x[block * kBlock + 4];
  return {v[0], v[1], v[2]};
}

// Visits every regulariser residual: f(r, blocks, jacobian segments of 7 per block).
template <class F>
void for_each_regulariser(const EdGraph& g, const DeformationParams& p, const SolverParams& w,
                          F&& f) {
  const double s_arap = std::sqrt(w.arap_weight), s_face = std::sqrt(w.face_weight),
               s_rot = std::sqrt(w.rot_weight);
  double jac[3 * kBlock];
  if (s_arap > 0)
    for (std::size_t ei = 0; ei < g.edges.size(); ++ei) {
      const auto& e = g.edges[ei];
      const double s_e = s_arap * std::sqrt(static_cast<double>(g.edge_w(ei)));
      if (s_e == 0.0) continue;
      for (int dir = 0; dir < 2; ++dir) {
        const std::uint32_t j = dir ? e[1] : e[0], k = dir ? e[0] : e[1];
        const dvec3 gj(g.positions[j]), gk(g.positions[k]);
        const dvec4 qj = q_of(p, 1 + j);
        const dvec3 d = gk - gj;
        const dvec3 r = rotate(qj, d) + gj + t_of(p, 1 + j) - (gk + t_of(p, 1 + k));
        dvec3 J[4];
        rotate_jacobian(qj, d, J);
        const std::uint32_t blocks[2] = {1 + j, 1 + k};
        for (int c = 0; c < 3; ++c) {
          std::fill(jac, jac + 2 * kBlock, 0.0);
          for (int a = 0; a < 4; ++a) jac[a] = s_e * J[a][c];
          jac[4 + c] = s_e;
          jac[kBlock + 4 + c] = -s_e;
          f(s_e * r[c], std::span<const std::uint32_t>(blocks, 2),
            std::span<const double>(jac, 2 * kBlock));
        }
      }
    }
  if (s_face > 0)
    for (std::size_t t = 0; t < g.triangles.size(); ++t) {
      const auto& tri = g.triangles[t];
      const dvec3 xi = dvec3(g.positions[tri[0]]) + t_of(p, 1 + tri[0]);
      const dvec3 xj = dvec3(g.positions[tri[1]]) + t_of(p, 1 + tri[1]);
      const dvec3 xk = dvec3(g.positions[tri[2]]) + t_of(p, 1 + tri[2]);
      const dvec3 ej = xj - xi, ek = xk - xi, c = glm::cross(ej, ek);
      const double len = glm::length(c);
      const double a0 = std::max(1e-12, static_cast<double>(g.triangle_area[t]));
      const double scale = s_face * std::sqrt(static_cast<double>(g.triangle_w(t)) / a0);
      if (scale == 0.0) continue;
      if (len < 1e-15) continue;
      const dvec3 ch = c / len;
      const dvec3 dj = 0.5 * glm::cross(ek, ch), dk = 0.5 * glm::cross(ch, ej), di = -(dj + dk);
      std::fill(jac, jac + 3 * kBlock, 0.0);
      for (int m = 0; m < 3; ++m) {
        jac[4 + m] = scale * di[m];
        jac[kBlock + 4 + m] = scale * dj[m];
        jac[2 * kBlock + 4 + m] = scale * dk[m];
      }
      const std::uint32_t blocks[3] = {1 + tri[0], 1 + tri[1], 1 + tri[2]};
      f(scale * (0.5 * len - a0), std::span<const std::uint32_t>(blocks, 3),
        std::span<const double>(jac, 3 * kBlock));
    }
  if (s_rot > 0)
    for (std::size_t b = 0; b < p.x.size() / kBlock; ++b) {  // the global quaternion too
      const dvec4 q = q_of(p, b);
      std::fill(jac, jac + kBlock, 0.0);
      for (int a = 0; a < 4; ++a) jac[a] = -2.0 * s_rot * q[a];
      const std::uint32_t blocks[1] = {static_cast<std::uint32_t>(b)};
      f(s_rot * (1.0 - glm::dot(q, q)), std::span<const std::uint32_t>(blocks, 1),
        std::span<const double>(jac, kBlock));
    }
}
}  // namespace

DeformationParams DeformationParams::identity(std::size_t nodes) {
  DeformationParams p;
  p.x.assign((nodes + 1) * kBlock, 0.0);
  for (std::size_t b = 0; b <= nodes; ++b) p.x[b * kBlock + 3] = 1.0;
  return p;
}

Rigid DeformationParams::global() const {
  Rigid r;
  r.q = glm::vec4(static_cast<float>(x[0]), static_cast<float>(x[1]), static_cast<float>(x[2]),
                  static_cast<float>(x[3]));
  r.t = glm::vec3(static_cast<float>(x[4]), static_cast<float>(x[5]), static_cast<float>(x[6]));
  return r;
}

std::vector<GpuNode> DeformationParams::gpu_nodes(const EdGraph& graph) const {
  std::vector<GpuNode> out(graph.size());
  for (std::size_t j = 0; j < graph.size(); ++j) {
    const double* v = &x[(j + 1) * kBlock];
    out[j].g = glm::vec4(graph.positions[j], 0.0f);
    out[j].q = glm::vec4(static_cast<float>(v[0]), static_cast<float>(v[1]),
                         static_cast<float>(v[2]), static_cast<float>(v[3]));
    out[j].b = glm::vec4(static_cast<float>(v[4]), static_cast<float>(v[5]),
                         static_cast<float>(v[6]), 0.0f);
  }
  return out;
}

void DeformationParams::normalise_rotations() {
  for (std::size_t b = 0; b < x.size() / kBlock; ++b) {
    double* q = &x[b * kBlock];
    const double n = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
    if (n > 0 && std::isfinite(n))
      for (int a = 0; a < 4; ++a) q[a] /= n;
  }
}

bool DeformationParams::finite() const {
  return std::all_of(x.begin(), x.end(), [](double v) { return std::isfinite(v); });
}

DeformationParams warm_start(const DeformationParams& last, std::size_t nodes, double share) {
  DeformationParams x = DeformationParams::identity(nodes);
  if (!(share > 0)) return x;
  for (std::size_t b = 0; b < std::min(last.x.size() / kBlock, nodes + 1); ++b) {
    const double* v = &last.x[b * kBlock];
    double* o = &x.x[b * kBlock];
    // q = (sin(a/2) axis, cos(a/2)) -> the same axis at share x a.
    const double n = std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2] + v[3] * v[3]);
    if (n > 0 && std::isfinite(n)) {
      const double s = std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]) / n;
      const double angle = 2.0 * std::atan2(s, std::abs(v[3]) / n);
      const double sign = v[3] < 0 ? -1.0 : 1.0;
      if (s > 1e-15) {
        const double k = std::sin(0.5 * share * angle) / s;
        for (int a = 0; a < 3; ++a) o[a] = sign * k * v[a] / n;
        o[3] = std::cos(0.5 * share * angle);
      }
    }
    for (int a = 4; a < kBlock; ++a) o[a] = share * v[a];
  }
  return x;
}

namespace {
// Four doubles (GCC / Clang vector extensions: one AVX register, two SSE2 ones where AVX is
// not there), for the hot loops' whole-vector arithmetic.
using V4 = double __attribute__((vector_size(32)));
// Unaligned loads and stores (V4s by reference: by value they would change the ABI).
inline void load4(V4& v, const double* p) {
  std::memcpy(&v, p, sizeof v);
}
inline void store4(double* p, const V4& v) {
  std::memcpy(p, &v, sizeof v);
}
}  // namespace

// AVX2 / FMA clones of the hot loops, chosen at load time (x86-64 GCC / Clang). Not under
// ThreadSanitizer: it instruments the clones' resolver, which runs before it starts.
#if defined(__x86_64__) && defined(__GNUC__) && !defined(__SANITIZE_THREAD__)
#define SEMSUPER_VECTOR_CLONES __attribute__((target_clones("arch=x86-64-v3", "default")))
#else
#define SEMSUPER_VECTOR_CLONES
#endif

struct NormalEquations::Assembled {
  std::vector<std::pair<std::uint32_t, std::uint32_t>> pairs;  // (a, b), a <= b
  // 56 per pair: the 7x7 block row-major, each row padded to 8 (CG's product reads a row as
  // two vectors); diagonal blocks without their diagonal.
  std::vector<double> values;
  Eigen::MatrixXd coarse;  // P^T A P of the same blocks (coarse space set), without diag_
  std::vector<std::int64_t> diagonal;  // per block: its (b, b) entry of `pairs`, -1 if none
};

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
  assembled_ = false;
  prolongation_.clear();
  prolongation_begin_.assign(1, 0);
  if (coarse_.aggregate.size() != blocks_ ||
      coarse_.prolongation.size() != blocks_ * kBlock * kBlock)
    return;  // does not fit this system: solve() ignores it
  for (std::size_t b = 0; b < blocks_; ++b) {
    for (std::uint8_t i = 0; i < kBlock; ++i)
      for (std::uint8_t j = 0; j < kBlock; ++j)
        if (const double v = coarse_.prolongation[(b * kBlock + i) * kBlock + j]; v != 0.0)
          prolongation_.push_back({i, j, v});
    prolongation_begin_.push_back(static_cast<std::uint32_t>(prolongation_.size()));
  }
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
      part.data.resize(part.data.size() + kBlock * kBlock, 0.0);
    }
    return &part.data[static_cast<std::size_t>(slot) * kBlock * kBlock];
  }
  const std::uint64_t key = (static_cast<std::uint64_t>(a) << 32) | b;
  auto [it, inserted] = part.index.try_emplace(key, part.keys.size());
  if (inserted) {
    part.keys.emplace_back(a, b);
    part.data.resize(part.data.size() + kBlock * kBlock, 0.0);
  }
  return &part.data[it->second * kBlock * kBlock];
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
        for (int b = 0; b < kBlock; ++b) B[a * kBlock + b] += ja * seg[k][b];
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
// One group's sums: kMaxIds blocks (T_g and up to 4 nodes), their 7 x 7 products padded to 8
// columns, as two V4s, so that the inner loop is whole vectors.
constexpr int kMaxIds = 5;
struct GroupSums {
  V4 jtj[kMaxIds][kMaxIds][kBlock][2];
  V4 jtr[kMaxIds][2];
};

// The group's rows into `sums` for the block rows i with own[i] (and columns k >= i): each
// row's segments (repeated nodes merged) s_i, then s_i s_k^T and s_i r.
SEMSUPER_VECTOR_CLONES
void sum_group(const float* const* rows, std::uint32_t count, const std::uint32_t* ids, int n,
               const bool* own, GroupSums& sums) {
  for (std::uint32_t q = 0; q < count; ++q) {
    const float* r = rows[q];
    V4 seg[kMaxIds][2];
    for (int i = 0; i < n; ++i) seg[i][0] = seg[i][1] = V4{0, 0, 0, 0};
    seg[0][0] = V4{r[8], r[9], r[10], r[11]};
    seg[0][1] = V4{r[12], r[13], r[14], 0};
    for (int k = 0; k < 4; ++k) {
      const std::uint32_t id = 1 + std::bit_cast<std::uint32_t>(r[4 + k]);
      int m = 1;
      while (ids[m] != id) ++m;
      const float* j = r + 16 + 8 * k;
      seg[m][0] += V4{j[0], j[1], j[2], j[3]};
      seg[m][1] += V4{j[4], j[5], j[6], 0};
    }
    const double res = r[0];
    for (int i = 0; i < n; ++i) {
      if (!own[i]) continue;
      sums.jtr[i][0] += seg[i][0] * res;
      sums.jtr[i][1] += seg[i][1] * res;
      double si[kBlock];
      std::memcpy(si, &seg[i][0], sizeof si);
      for (int k = i; k < n; ++k)
        for (int a = 0; a < kBlock; ++a) {
          sums.jtj[i][k][a][0] += si[a] * seg[k][0];
          sums.jtj[i][k][a][1] += si[a] * seg[k][1];
        }
    }
  }
}
}  // namespace

void NormalEquations::add_row_part(int part) {
  GroupSums sums;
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
    constexpr V4 zero{0, 0, 0, 0};
    for (int i = 0; i < n; ++i) {
      if (!own[i]) continue;
      sums.jtr[i][0] = sums.jtr[i][1] = zero;
      for (int k = i; k < n; ++k)
        for (int a = 0; a < kBlock; ++a) sums.jtj[i][k][a][0] = sums.jtj[i][k][a][1] = zero;
    }
    sum_group(rows, count, ids, n, own, sums);
    for (int i = 0; i < n; ++i) {
      if (!own[i]) continue;
      for (int c = 0; c < kBlock; ++c) g_[ids[i] * kBlock + c] += sums.jtr[i][c / 4][c % 4];
      // The work of a block: its rows' products plus its scatter, weighted as 4 rows (not
      // tuned: with 0 to 24 the threads' times on lab rows stayed within 10-25 % of each other).
      work_[ids[i]] += (std::uint64_t{count} + 4) * static_cast<std::uint64_t>(n - i);
      for (int k = i; k < n; ++k) {
        double* B = block(ids[i], ids[k]);
        for (int a = 0; a < kBlock; ++a)
          for (int b = 0; b < kBlock; ++b) B[a * kBlock + b] += sums.jtj[i][k][a][b / 4][b % 4];
      }
    }
  }
}

double NormalEquations::add_regularisers(const EdGraph& graph, const DeformationParams& params,
                                         const SolverParams& w) {
  double cost = 0;
  for_each_regulariser(graph, params, w,
                       [&](double r, std::span<const std::uint32_t> b, std::span<const double> j) {
                         cost += r * r;
                         add_residual(r, b, j);
                       });
  return cost;
}

double regulariser_cost(const EdGraph& graph, const DeformationParams& params,
                        const SolverParams& w) {
  double cost = 0;
  for_each_regulariser(graph, params, w, [&](double r, auto, auto) { cost += r * r; });
  return cost;
}

namespace {
// y += A x over the stored pairs [begin, end) (sorted by a): y_a += B x_b and, off the
// diagonal, y_b += B^T x_a. x, y and B's rows padded to 8, so that a row is two V4s; y_a's
// rows are kept as vectors over a run of pairs with the same a and summed across at its end.
SEMSUPER_VECTOR_CLONES
void block_product(const double* padded, const std::pair<std::uint32_t, std::uint32_t>* pairs,
                   std::size_t begin, std::size_t end, const double* x, double* y) {
  for (std::size_t k = begin; k < end;) {
    const std::uint32_t a = pairs[k].first;
    const double* xa = x + std::size_t{a} * 8;
    V4 acc[kBlock] = {};
    for (; k < end && pairs[k].first == a; ++k) {
      const std::uint32_t b = pairs[k].second;
      const double* B = padded + k * kBlock * 8;
      V4 xb0, xb1, yb0 = {}, yb1 = {};
      load4(xb0, x + std::size_t{b} * 8);
      load4(xb1, x + std::size_t{b} * 8 + 4);
      for (int i = 0; i < kBlock; ++i) {
        V4 r0, r1;
        load4(r0, B + i * 8);
        load4(r1, B + i * 8 + 4);
        acc[i] += r0 * xb0 + r1 * xb1;
        yb0 += xa[i] * r0;
        yb1 += xa[i] * r1;
      }
      if (a != b) {
        double* yb = y + std::size_t{b} * 8;
        V4 y0, y1;
        load4(y0, yb);
        load4(y1, yb + 4);
        store4(yb, y0 + yb0);
        store4(yb + 4, y1 + yb1);
      }
    }
    for (int i = 0; i < kBlock; ++i)
      y[std::size_t{a} * 8 + i] += acc[i][0] + acc[i][1] + acc[i][2] + acc[i][3];
  }
}
}  // namespace

bool NormalEquations::solve(double mu, std::vector<double>& delta) {
  const std::size_t n = blocks_ * kBlock;
  constexpr std::size_t kB2 = kBlock * kBlock;
  if (!assembled_) {
    constexpr std::size_t kRow = 8, kStored = kBlock * kRow;  // a_->values' layout
    // The blocks the solve uses (those of fixed blocks dropped), copied contiguously with the
    // diagonal of the diagonal blocks moved into diag_ (the damping changes only that).
    auto fixed = [&](std::uint32_t b) {
      return std::find(fixed_.begin(), fixed_.end(), b) != fixed_.end();
    };
    diag_.assign(n, 0.0);
    a_->pairs.clear();
    // In (a, b) order: the product below then walks x and y forward.
    struct Stored {
      std::pair<std::uint32_t, std::uint32_t> key;
      const double* values;
    };
    std::vector<Stored> stored;
    for (const Part& part : parts_)
      for (std::size_t k = 0; k < part.keys.size(); ++k)
        if (!fixed(part.keys[k].first) && !fixed(part.keys[k].second))
          stored.push_back({part.keys[k], &part.data[k * kB2]});
    std::sort(stored.begin(), stored.end(),
              [](const Stored& x, const Stored& y) { return x.key < y.key; });
    a_->values.assign(stored.size() * kStored, 0.0);
    for (std::size_t k = 0; k < stored.size(); ++k) {
      const auto [a, b] = stored[k].key;
      a_->pairs.push_back(stored[k].key);
      double* B = &a_->values[k * kStored];
      for (int i = 0; i < kBlock; ++i)
        std::copy_n(stored[k].values + i * kBlock, kBlock, B + i * kRow);
      if (a == b)
        for (int c = 0; c < kBlock; ++c) {
          diag_[a * kBlock + c] += B[c * kRow + c];
          B[c * kRow + c] = 0.0;
        }
    }
    for (const std::uint32_t b : fixed_)
      for (int c = 0; c < kBlock; ++c) diag_[b * kBlock + c] = 1.0;
    a_->diagonal.assign(blocks_, -1);
    for (std::size_t k = 0; k < a_->pairs.size(); ++k)
      if (a_->pairs[k].first == a_->pairs[k].second)
        a_->diagonal[a_->pairs[k].first] = static_cast<std::int64_t>(k);
    if (coarse_.count > 0 && prolongation_begin_.size() == blocks_ + 1) {
      // P^T A P without the diagonal, block by block (over the non-zeros of P): the damping is
      // added per solve.
      using M7 = Eigen::Matrix<double, kBlock, kBlock, Eigen::RowMajor>;
      a_->coarse.setZero(kBlock * coarse_.count, kBlock * coarse_.count);
      for (std::size_t k = 0; k < a_->pairs.size(); ++k) {
        const auto [a, b] = a_->pairs[k];
        const double* B = &a_->values[k * kStored];
        M7 bp = M7::Zero();  // B P_b
        for (std::uint32_t e = prolongation_begin_[b]; e < prolongation_begin_[b + 1]; ++e) {
          const auto& p = prolongation_[e];
          for (int i = 0; i < kBlock; ++i) bp(i, p.col) += B[i * kRow + p.row] * p.value;
        }
        M7 m = M7::Zero();  // P_a^T B P_b
        for (std::uint32_t e = prolongation_begin_[a]; e < prolongation_begin_[a + 1]; ++e) {
          const auto& p = prolongation_[e];
          m.row(p.col) += p.value * bp.row(p.row);
        }
        const Eigen::Index ia = kBlock * coarse_.aggregate[a], ib = kBlock * coarse_.aggregate[b];
        a_->coarse.block<kBlock, kBlock>(ia, ib) += m;
        if (a != b) a_->coarse.block<kBlock, kBlock>(ib, ia) += m.transpose();
      }
    } else {
      a_->coarse.resize(0, 0);
    }
    assembled_ = true;
  }
  // Marquardt damping, with a floor so parameters no term sees stay put.
  Eigen::VectorXd d(static_cast<Eigen::Index>(n)), rhs(static_cast<Eigen::Index>(n));
  for (std::size_t i = 0; i < n; ++i) {
    d[static_cast<Eigen::Index>(i)] = diag_[i] + mu * std::max(diag_[i], 1e-6) + 1e-12;
    rhs[static_cast<Eigen::Index>(i)] = -g_[i];
  }
  for (const std::uint32_t b : fixed_)
    for (int c = 0; c < kBlock; ++c) rhs[b * kBlock + c] = 0.0;
  // y = A x over the 7x7 blocks (the upper ones stored; the lower ones are their transposes):
  // one index pair per 49 values, where a scalar sparse matrix reads one index per value.
  const auto& pairs = a_->pairs;
  // The pairs in kChunks runs of equal products, each summed into its own vector and the
  // vectors added to D x in a fixed order: on two threads from kParallelBlocks blocks, the
  // same sums on one.
  const bool parallel =
      parallel_ && pairs.size() >= kParallelBlocks && std::thread::hardware_concurrency() > 1;
  detail::StepHelper helper(parallel);
  constexpr std::uint32_t kChunks = 4;
  std::size_t chunk_begin[kChunks + 1] = {0};
  {
    std::size_t total = 0, products = 0, k = 0;
    for (const auto& [a, b] : pairs) total += a == b ? 1 : 2;
    for (std::uint32_t c = 1; c < kChunks; ++c) {
      for (; k < pairs.size() && kChunks * products < c * total; ++k)
        products += pairs[k].first == pairs[k].second ? 1 : 2;
      chunk_begin[c] = k;
    }
    chunk_begin[kChunks] = pairs.size();
  }
  // Sized here: a chunk must not allocate (nor throw) on the helper thread.
  std::vector<double> x8(blocks_ * 8, 0.0), partial(kChunks * blocks_ * 8);
  auto apply = [&](const Eigen::VectorXd& x, Eigen::VectorXd& y) {
    for (std::size_t b = 0; b < blocks_; ++b)
      std::copy_n(&x[static_cast<Eigen::Index>(b * kBlock)], kBlock, &x8[b * 8]);
    auto chunk = [&](std::uint32_t c) {
      double* into = &partial[c * blocks_ * 8];
      std::fill_n(into, blocks_ * 8, 0.0);
      block_product(a_->values.data(), pairs.data(), chunk_begin[c], chunk_begin[c + 1], x8.data(),
                    into);
    };
    helper.run(kChunks, chunk);
    y = d.cwiseProduct(x);
    for (std::uint32_t c = 0; c < kChunks; ++c)
      for (std::size_t b = 0; b < blocks_; ++b)
        for (int i = 0; i < kBlock; ++i)
          y[static_cast<Eigen::Index>(b * kBlock + i)] += partial[(c * blocks_ + b) * 8 + i];
  };
  // Preconditioned conjugate gradients, step for step as Eigen's ConjugateGradient: Jacobi, or
  // with a coarse space block-Jacobi plus the coarse solve (incomplete Cholesky was slower, and
  // block-Jacobi alone did not cut iterations: docs/performance.md).
  Eigen::VectorXd x = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(n));
  last_iterations_ = 0;
  const double rhs_norm2 = rhs.squaredNorm();
  if (rhs_norm2 > 0) {
    const Eigen::VectorXd inv_d = d.cwiseInverse();
    // With a coarse space (additive two-level): z = B^-1 r + P (P^T (A + damping) P)^-1 P^T r,
    // B the damped 7x7 diagonal blocks.
    using M7 = Eigen::Matrix<double, kBlock, kBlock, Eigen::RowMajor>;
    Eigen::LLT<Eigen::MatrixXd> coarse;
    const bool two_level = a_->coarse.rows() > 0;
    if (two_level) {
      Eigen::MatrixXd c = a_->coarse;
      for (std::size_t b = 0; b < blocks_; ++b) {  // + P^T D P
        const Eigen::Index ib = kBlock * coarse_.aggregate[b];
        for (std::uint32_t e = prolongation_begin_[b]; e < prolongation_begin_[b + 1]; ++e)
          for (std::uint32_t f = prolongation_begin_[b]; f < prolongation_begin_[b + 1]; ++f) {
            const auto &p = prolongation_[e], &q = prolongation_[f];
            if (p.row == q.row)
              c(ib + p.col, ib + q.col) += p.value * d[kBlock * b + p.row] * q.value;
          }
      }
      coarse.compute(c);
    }
    const bool use_coarse = two_level && coarse.info() == Eigen::Success;
    Eigen::VectorXd rc(use_coarse ? a_->coarse.rows() : 0);
    // B^-1 per block (Jacobi where a block does not factorise).
    std::vector<M7> block_inverse(use_coarse ? blocks_ : 0);
    for (std::size_t b = 0; b < block_inverse.size(); ++b) {
      M7 m = M7::Zero();
      if (a_->diagonal[b] >= 0)  // rows 8 apart (a_->values' padding)
        m = Eigen::Map<const M7, 0, Eigen::OuterStride<8>>(
            &a_->values[static_cast<std::size_t>(a_->diagonal[b]) * kBlock * 8]);
      m.diagonal() += d.segment<kBlock>(kBlock * b);
      Eigen::LLT<M7> llt(m);
      if (llt.info() == Eigen::Success)
        block_inverse[b] = llt.solve(M7::Identity());
      else
        block_inverse[b] = inv_d.segment<kBlock>(kBlock * b).asDiagonal();
    }
    auto precondition = [&](const Eigen::VectorXd& r, Eigen::VectorXd& z) {
      if (!use_coarse) {
        z = inv_d.cwiseProduct(r);
        return;
      }
      // Block-Jacobi and the coarse solve, one chunk each.
      auto chunk = [&](std::uint32_t c) {
        if (c == 0) {
          for (std::size_t b = 0; b < blocks_; ++b)
            z.segment<kBlock>(kBlock * b).noalias() =
                block_inverse[b] * r.segment<kBlock>(kBlock * b);
          return;
        }
        rc.setZero();
        for (std::size_t b = 0; b < blocks_; ++b) {  // P^T r
          const Eigen::Index ib = kBlock * coarse_.aggregate[b];
          for (std::uint32_t e = prolongation_begin_[b]; e < prolongation_begin_[b + 1]; ++e) {
            const auto& p = prolongation_[e];
            rc[ib + p.col] += p.value * r[kBlock * b + p.row];
          }
        }
        coarse.solveInPlace(rc);
      };
      helper.run(2, chunk);
      for (std::size_t b = 0; b < blocks_; ++b) {  // + P rc
        const Eigen::Index ib = kBlock * coarse_.aggregate[b];
        for (std::uint32_t e = prolongation_begin_[b]; e < prolongation_begin_[b + 1]; ++e) {
          const auto& p = prolongation_[e];
          z[kBlock * b + p.row] += p.value * rc[ib + p.col];
        }
      }
    };
    const double threshold =
        std::max(cg_tolerance_ * cg_tolerance_ * rhs_norm2, std::numeric_limits<double>::min());
    Eigen::VectorXd r = rhs, z(static_cast<Eigen::Index>(n)), t(static_cast<Eigen::Index>(n));
    precondition(r, z);
    Eigen::VectorXd p = z;
    double rz = r.dot(z);
    std::uint32_t i = 0;
    if (r.squaredNorm() >= threshold)
      while (i < cg_max_iterations_) {
        apply(p, t);
        const double alpha = rz / p.dot(t);
        x += alpha * p;
        r -= alpha * t;
        if (r.squaredNorm() < threshold) break;
        precondition(r, z);
        const double rz_old = rz;
        rz = r.dot(z);
        p = z + (rz / rz_old) * p;
        ++i;
      }
    last_iterations_ = i;
  }
  if (!x.allFinite()) return false;
  delta.assign(x.data(), x.data() + n);
  return true;
}

double NormalEquations::predicted_decrease(double mu, std::span<const double> delta) const {
  double gd = 0, dd = 0;
  for (std::size_t i = 0; i < delta.size() && i < g_.size(); ++i) {
    gd += g_[i] * delta[i];
    const double d = i < diag_.size() ? diag_[i] : 0.0;
    dd += (mu * std::max(d, 1e-6) + 1e-12) * delta[i] * delta[i];
  }
  return -gd + dd;
}

double Evaluation::total() const {
  double t = 0;
  for (std::size_t k = 0; k < terms.size(); ++k) {
    if (k == regularisers_after) t += regulariser_cost;
    t += terms[k].cost;
  }
  return regularisers_after < terms.size() ? t : t + regulariser_cost;
}

std::vector<double> Evaluation::term_costs() const {
  std::vector<double> c;
  for (const auto& t : terms) c.push_back(t.cost);
  c.push_back(regulariser_cost);
  return c;
}

std::pair<double, double> same_pair_costs(const Evaluation& a, const Evaluation& b) {
  double ca = 0, cb = 0;
  const std::size_t terms = std::min(a.terms.size(), b.terms.size());
  for (std::size_t k = 0; k <= terms; ++k) {
    if (k == a.regularisers_after || (k == terms && a.regularisers_after >= terms)) {
      ca += a.regulariser_cost;
      cb += b.regulariser_cost;
    }
    if (k == terms) break;
    const TermEvaluation &ta = a.terms[k], &tb = b.terms[k];
    auto row = [](const TermEvaluation& t, std::uint32_t i) {
      return &t.row_data()[std::size_t{i} * kIcpRowFloats];
    };
    if (ta.key == TermEvaluation::RowKey::none || ta.key != tb.key ||
        ta.row_data().size() < std::size_t{ta.row_count} * kIcpRowFloats ||
        tb.row_data().size() < std::size_t{tb.row_count} * kIcpRowFloats) {
      ca += ta.cost;
      cb += tb.cost;
    } else if (ta.key == TermEvaluation::RowKey::position) {
      for (std::uint32_t i = 0; i < std::min(ta.row_count, tb.row_count); ++i) {
        const float *ra = row(ta, i), *rb = row(tb, i);
        if (ra[1] == 0.0f || rb[1] == 0.0f) continue;
        ca += double{ra[0]} * ra[0];
        cb += double{rb[0]} * rb[0];
      }
    } else {  // sorted by sample index (float [2]); a sample's rows come in pairs
      auto sample = [&](const TermEvaluation& t, std::uint32_t i) {
        return std::bit_cast<std::uint32_t>(row(t, i)[2]);
      };
      std::uint32_t i = 0, j = 0;
      while (i < ta.row_count && j < tb.row_count) {
        const std::uint32_t si = sample(ta, i), sj = sample(tb, j);
        if (si < sj) {
          ++i;
        } else if (sj < si) {
          ++j;
        } else {
          for (; i < ta.row_count && sample(ta, i) == si; ++i)
            ca += double{row(ta, i)[0]} * row(ta, i)[0];
          for (; j < tb.row_count && sample(tb, j) == sj; ++j)
            cb += double{row(tb, j)[0]} * row(tb, j)[0];
        }
      }
    }
  }
  return {ca, cb};
}

namespace {
double ms_since(Clock::time_point t) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t).count();
}

struct Adam {
  std::vector<double> m, v;
  int t = 0;
  explicit Adam(std::size_t n) : m(n, 0.0), v(n, 0.0) {}
  void step(std::vector<double>& x, const std::vector<double>& g, double lr) {
    ++t;
    for (std::size_t i = 0; i < x.size(); ++i) {
      const double gi = 2.0 * g[i];  // d/dx of sum r^2 = 2 J^T r
      m[i] = 0.9 * m[i] + 0.1 * gi;
      v[i] = 0.999 * v[i] + 0.001 * gi * gi;
      const double mh = m[i] / (1 - std::pow(0.9, t)), vh = v[i] / (1 - std::pow(0.999, t));
      x[i] -= lr * mh / (std::sqrt(vh) + 1e-12);
    }
  }
};
}  // namespace

SolveOutcome solve_deformation(const EdGraph& graph, const SolverParams& sp,
                               const std::function<Evaluation(const DeformationParams&)>& evaluate,
                               const DeformationParams* start) {
  SolveOutcome out;
  DeformationParams& x = out.x;
  x = start && start->nodes() == graph.size() ? *start : DeformationParams::identity(graph.size());
  Evaluation cur = evaluate(x);
  out.cost_before = cur.total();
  if (cur.correspondences() < sp.min_correspondences) {
    out.enough_correspondences = false;
    out.at_solution = std::move(cur);
    return out;
  }
  NormalEquations ne(graph.size() + 1);
  if (!sp.global_transform) ne.fix_block(0);
  ne.set_cg(sp.cg_tolerance, sp.cg_max_iterations);
  if (sp.coarse_cell_edges > 0)
    ne.set_coarse_space(coarse_space(graph, sp.coarse_cell_edges * graph.mean_edge_length()));
  double mu = sp.initial_damping, nu = 2.0;
  const bool gain = sp.damping == SolverParams::Damping::gain;
  auto reject = [&] {
    mu *= gain ? nu : sp.damping_factor;
    if (gain) nu *= 2.0;
  };
  std::vector<double> delta;
  Adam adam(x.x.size());
  const std::uint32_t iterations =
      sp.optimiser == SolverParams::Optimiser::gauss_newton ? sp.gn_iterations : sp.max_iterations;
  bool moved = true;  // x changed since the normal equations were built
  for (std::uint32_t it = 0; it < iterations; ++it) {
    if (moved) {
      const auto t0 = Clock::now();
      ne.clear();
      std::vector<NormalEquations::Rows> rows;
      for (const auto& term : cur.terms) rows.push_back({term.row_data(), term.row_count});
      ne.add_terms(rows, graph, x, sp);
      out.normal_equations_ms += ms_since(t0);
    }
    moved = true;
    ++out.iterations;
    if (sp.optimiser == SolverParams::Optimiser::adam) {
      DeformationParams trial = x;
      std::vector<double> grad = ne.gradient();
      if (!sp.global_transform) std::fill(grad.begin(), grad.begin() + kBlock, 0.0);
      adam.step(trial.x, grad, sp.adam_learning_rate);
      Evaluation next = evaluate(trial);
      out.trials.push_back({it, 0.0, cur.total(), next.total(), 0.0, next.correspondences(), 0,
                            trial.finite() && std::isfinite(next.total())});
      if (!trial.finite() || !std::isfinite(next.total())) break;
      x = trial;
      cur = std::move(next);
      continue;
    }
    if (sp.optimiser == SolverParams::Optimiser::gauss_newton) {
      if (it >= sp.gn_iterations) break;
      const auto t1 = Clock::now();
      const bool ok = ne.solve(mu, delta);
      out.solve_ms += ms_since(t1);
      DeformationParams trial = x;
      if (ok)
        for (std::size_t i = 0; i < delta.size(); ++i) trial.x[i] += delta[i];
      if (ok && sp.unit_rotations) trial.normalise_rotations();
      if (!ok || !trial.finite()) {
        mu *= 10;
        moved = false;  // the same system, more damping
        continue;
      }
      Evaluation next = evaluate(trial);
      const bool keep = std::isfinite(next.total()) &&
                        next.total() <= (1 + sp.gn_max_growth) * cur.total() &&
                        next.correspondences() >= sp.min_correspondences;
      out.trials.push_back({it, mu, cur.total(), next.total(), ne.predicted_decrease(mu, delta),
                            next.correspondences(), ne.last_iterations(), keep, cur.term_costs(),
                            next.term_costs()});
      if (!keep) {
        mu *= 10;
        moved = false;
        continue;
      }
      x = trial;
      cur = std::move(next);
      double largest = 0;  // the largest translation of the step (T_g or a node)
      for (std::size_t b = 0; b < delta.size() / kBlock; ++b)
        largest = std::max(largest, std::hypot(delta[b * kBlock + 4], delta[b * kBlock + 5],
                                               delta[b * kBlock + 6]));
      if (largest < sp.gn_min_step_m) break;
      continue;
    }
    bool accepted = false;
    // Rejected trials in a row: past max_rejections the cost changes are the noise of the
    // re-associated pairs, not progress (docs: "Solver"), and the frame has converged.
    std::uint32_t rejections = 0;
    while (!accepted && mu < 1e10 && rejections < sp.max_rejections) {
      const auto t1 = Clock::now();
      const bool ok = ne.solve(mu, delta);
      out.solve_ms += ms_since(t1);
      if (!ok) {
        reject();
        continue;
      }
      DeformationParams trial = x;
      for (std::size_t i = 0; i < delta.size(); ++i) trial.x[i] += delta[i];
      if (sp.unit_rotations) trial.normalise_rotations();
      if (!trial.finite()) {
        reject();
        continue;
      }
      Evaluation next = evaluate(trial);
      SolverTrial record{it,
                         mu,
                         cur.total(),
                         next.total(),
                         ne.predicted_decrease(mu, delta),
                         next.correspondences(),
                         ne.last_iterations(),
                         false,
                         cur.term_costs(),
                         next.term_costs()};
      // The costs the accept test compares: every pair each found, or the pairs both have.
      const auto [before, after] = sp.accept == SolverParams::Accept::same_pairs
                                       ? same_pair_costs(cur, next)
                                       : std::pair{cur.total(), next.total()};
      if (std::isfinite(next.total()) && after < before &&
          next.correspondences() >= sp.min_correspondences) {
        const double decrease = (before - after) / std::max(before, 1e-30);
        if (gain) {  // Nielsen (1999): shrink mu by up to 3 when the model predicted well
          const double predicted = ne.predicted_decrease(mu, delta);
          const double rho = predicted > 0 ? (before - after) / predicted : 0.0;
          mu *= std::max(1.0 / 3.0, 1.0 - std::pow(2.0 * rho - 1.0, 3));
          nu = 2.0;
        } else {
          mu /= sp.damping_factor;
        }
        mu = std::max(mu, 1e-9);
        x = trial;
        cur = std::move(next);
        accepted = true;
        record.accepted = true;
        if (decrease < sp.min_relative_decrease) it = sp.max_iterations;  // converged
      } else {
        reject();
        ++rejections;
      }
      out.trials.push_back(record);
    }
    if (!accepted) break;  // no step decreases the cost: converged (or stuck)
  }
  out.at_solution = std::move(cur);
  return out;
}

}  // namespace semsuper::tracker
