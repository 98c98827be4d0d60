// Preconditioned conjugate gradients over the assembled 7x7 blocks: Jacobi, 7x7 block-Jacobi,
// or block-Jacobi plus an exact solve in a coarse space of rigid node groups (two-level).
#include <Eigen/Cholesky>
#include <Eigen/Core>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <thread>

#include "linear_solver.h"
#include "normal_equations_detail.h"
#include "step_helper.h"

namespace semsuper::tracker {

namespace {
constexpr std::size_t kRow = BlockMatrix::kRow, kStored = BlockMatrix::kBlockStride;
using M7 = Eigen::Matrix<double, kBlock, kBlock, Eigen::RowMajor>;

// Four values of a row as doubles: block inverses (double), P and P^T (float).
inline void load_row4(V4& v, const double* p) {
  load4(v, p);
}
inline void load_row4(V4& v, const float* p) {
  widen(v, p);
}
// sum_j v[j] * row j of m (7 rows padded to 8) as two vectors, in two chains (even and odd
// rows: one chain of seven dependent multiply-adds would bound it). Inlined into the clones.
template <class T>
[[gnu::always_inline]] inline void combine_rows(const T* m, const double* v, V4& y0, V4& y1) {
  V4 e0 = {}, e1 = {}, o0 = {}, o1 = {};
#pragma GCC unroll 7
  for (int j = 0; j < kBlock; ++j) {
    V4 m0, m1;
    load_row4(m0, m + j * 8), load_row4(m1, m + j * 8 + 4);
    if (j % 2 == 0) {
      e0 += v[j] * m0;
      e1 += v[j] * m1;
    } else {
      o0 += v[j] * m0;
      o1 += v[j] * m1;
    }
  }
  y0 = e0 + o0;
  y1 = e1 + o1;
}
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
      V4 xb0, xb1;
      load4(xb0, x + std::size_t{b} * 8);
      load4(xb1, x + std::size_t{b} * 8 + 4);
#pragma GCC unroll 7
      for (int i = 0; i < kBlock; ++i) {  // unrolled: acc stays in registers
        V4 r0, r1;
        load4(r0, B + i * 8);
        load4(r1, B + i * 8 + 4);
        acc[i] += r0 * xb0 + r1 * xb1;
      }
      if (a != b) {  // B^T x_a: the same rows, combined (in registers: no store between)
        double* yb = y + std::size_t{b} * 8;
        V4 t0, t1, y0, y1;
        combine_rows(B, xa, t0, t1);
        load4(y0, yb);
        load4(y1, yb + 4);
        store4(yb, y0 + t0);
        store4(yb + 4, y1 + t1);
      }
    }
    for (int i = 0; i < kBlock; ++i)
      y[std::size_t{a} * 8 + i] += acc[i][0] + acc[i][1] + acc[i][2] + acc[i][3];
  }
}

// One stored pair's share of the coarse matrix P^T A P (column-major, n rows): P_a^T B P_b at
// rows ia, columns ib and, for a != b, its transpose at rows ib, columns ia. Dense 7x8 products
// in whole vectors (P's non-zeros one at a time were 0.46 ms of each set_matrix).
SEMSUPER_VECTOR_CLONES
void coarse_pair(const double* B, const double* Pa, const double* Pb, bool transpose,
                 double* matrix, std::size_t n, std::size_t ia, std::size_t ib) {
  V4 bp[kBlock][2];  // B P_b's rows
#pragma GCC unroll 7
  for (int i = 0; i < kBlock; ++i) {
    V4 e0 = {}, e1 = {};
    for (int j = 0; j < kBlock; ++j) {
      V4 p0, p1;
      load4(p0, Pb + j * 8), load4(p1, Pb + j * 8 + 4);
      e0 += B[i * 8 + j] * p0;
      e1 += B[i * 8 + j] * p1;
    }
    bp[i][0] = e0, bp[i][1] = e1;
  }
  // Seven of a vector pair's lanes added at `to` (the eighth would be the next block's).
  auto add7 = [](double* to, const V4& v0, const V4& v1) {
    V4 y0;
    load4(y0, to);
    store4(to, y0 + v0);
    for (int c = 4; c < kBlock; ++c) to[c] += v1[c - 4];
  };
  for (int j = 0; j < kBlock; ++j) {  // column ib + j: rows ia + c, sum_i bp[i][j] P_a[i][c]
    V4 c0 = {}, c1 = {};
    for (int i = 0; i < kBlock; ++i) {
      V4 p0, p1;
      load4(p0, Pa + i * 8), load4(p1, Pa + i * 8 + 4);
      const double v = bp[i][j / 4][j % 4];
      c0 += v * p0;
      c1 += v * p1;
    }
    add7(matrix + (ib + j) * n + ia, c0, c1);
  }
  if (!transpose) return;
  for (int c = 0; c < kBlock; ++c) {  // column ia + c: rows ib + j, sum_i P_a[i][c] bp[i][j]
    V4 r0 = {}, r1 = {};
    for (int i = 0; i < kBlock; ++i) {
      r0 += Pa[i * 8 + c] * bp[i][0];
      r1 += Pa[i * 8 + c] * bp[i][1];
    }
    add7(matrix + (ia + c) * n + ib, r0, r1);
  }
}

class CgSolver final : public LinearSolver {
 public:
  explicit CgSolver(const LinearSolverOptions& o) : options_(o) {}

  void set_matrix(const BlockMatrix& a) override {
    a_ = a;
    // The coarse space's prolongation as its non-zeros (13 of 49 for a node, 7 for T_g): the
    // coarse products skip the zeros.
    const CoarseSpace& c = options_.coarse;
    const bool fits = options_.kind == SolverParams::Linear::cg_two_level && c.count > 0 &&
                      c.aggregate.size() == a.blocks &&
                      c.prolongation.size() == a.blocks * kBlock * kBlock;
    if (fits && prolongation_begin_.size() != a.blocks + 1) {
      prolongation_.clear();
      prolongation_begin_.assign(1, 0);
      for (std::size_t b = 0; b < a.blocks; ++b) {
        for (std::uint8_t i = 0; i < kBlock; ++i)
          for (std::uint8_t j = 0; j < kBlock; ++j)
            if (const double v = c.prolongation[(b * kBlock + i) * kBlock + j]; v != 0.0)
              prolongation_.push_back({i, j, v});
        prolongation_begin_.push_back(static_cast<std::uint32_t>(prolongation_.size()));
      }
      p8_.assign(a.blocks * kStored, 0.0f);
      pt8_.assign(a.blocks * kStored, 0.0f);
      dense_p_.assign(a.blocks * kStored, 0.0);
      for (std::size_t b = 0; b < a.blocks; ++b)
        for (std::uint32_t e = prolongation_begin_[b]; e < prolongation_begin_[b + 1]; ++e) {
          const auto& p = prolongation_[e];
          p8_[b * kStored + p.row * kRow + p.col] = static_cast<float>(p.value);
          pt8_[b * kStored + p.col * kRow + p.row] = static_cast<float>(p.value);
          dense_p_[b * kStored + p.row * kRow + p.col] = p.value;
        }
    }
    if (!fits) {
      coarse_matrix_.resize(0, 0);
      return;
    }
    // P^T A P without the diagonal, block by block: the damping is added per solve.
    coarse_matrix_.setZero(kBlock * c.count, kBlock * c.count);
    const auto n = static_cast<std::size_t>(coarse_matrix_.rows());
    for (std::size_t k = 0; k < a.pairs.size(); ++k) {
      const auto [pa, pb] = a.pairs[k];
      coarse_pair(&a.values[k * kStored], &dense_p_[pa * kStored], &dense_p_[pb * kStored],
                  pa != pb, coarse_matrix_.data(), n, kBlock * std::size_t{c.aggregate[pa]},
                  kBlock * std::size_t{c.aggregate[pb]});
    }
  }

  bool solve(std::span<const double> d_in, std::span<const double> rhs_in,
             std::span<double> x_out) override;
  std::uint32_t iterations() const override { return iterations_; }

 private:
  LinearSolverOptions options_;
  BlockMatrix a_;
  Eigen::MatrixXd coarse_matrix_;  // P^T A P of the stored blocks, without the diagonal
  struct Entry {
    std::uint8_t row, col;
    double value;
  };
  std::vector<Entry> prolongation_;
  std::vector<std::uint32_t> prolongation_begin_;
  std::uint32_t iterations_ = 0;
  // Kept across solves (sized per solve, allocated once).
  std::unique_ptr<detail::StepHelper> helper_;
  std::vector<double> x_, r_, z_, t_, p_, d8_, inv_d8_, partial_;  // padded, 8 a block
  std::vector<double> block_inverse_;                              // kStored a block
  std::vector<float> p8_, pt8_;  // P_b and P_b^T, rows padded to 8 (the coarse products)
  std::vector<double> dense_p_;  // P_b, rows padded to 8 (P^T A P)
  Eigen::MatrixXd coarse_damped_;
  std::vector<double> rc8_[2], solution8_[2];  // each half's P^T r, coarse solution: 8 a block
  Eigen::VectorXd rc_[2];                      // each half's copy of the coarse solve
};

// The CG vectors in the blocks' padded layout (8 a block, the eighth 0), every pass whole
// vectors, the updates and dot products fused. Two threads split the blocks in halves and
// each does every vector pass of its half (a vector written by one core and read by the other
// made the serial passes 3-7x slower than on one core); they meet between the passes.

inline double sum4(const V4& s) {
  return (s[0] + s[1]) + (s[2] + s[3]);
}
// Blocks [b0, b1): t = d p + the product's partial sums (in order); returns p.t.
SEMSUPER_VECTOR_CLONES
double merge_product(const double* d, const double* p, const double* part, std::uint32_t parts,
                     std::size_t n8, std::size_t b0, std::size_t b1, double* t) {
  V4 s0 = {}, s1 = {};
  for (std::size_t i = 8 * b0; i < 8 * b1; i += 8) {
    V4 d0, d1, p0, p1;
    load4(d0, d + i), load4(d1, d + i + 4), load4(p0, p + i), load4(p1, p + i + 4);
    V4 y0 = d0 * p0, y1 = d1 * p1;
    for (std::uint32_t c = 0; c < parts; ++c) {
      V4 q0, q1;
      load4(q0, part + c * n8 + i), load4(q1, part + c * n8 + i + 4);
      y0 += q0;
      y1 += q1;
    }
    store4(t + i, y0), store4(t + i + 4, y1);
    s0 += p0 * y0;
    s1 += p1 * y1;
  }
  return sum4(s0 + s1);
}
// Blocks [b0, b1): x += alpha p, r -= alpha t; returns r.r.
SEMSUPER_VECTOR_CLONES
double update(double alpha, const double* p, const double* t, std::size_t b0, std::size_t b1,
              double* x, double* r) {
  V4 s0 = {}, s1 = {};
  for (std::size_t i = 8 * b0; i < 8 * b1; i += 8) {
    V4 x0, x1, r0, r1, p0, p1, t0, t1;
    load4(x0, x + i), load4(x1, x + i + 4), load4(r0, r + i), load4(r1, r + i + 4);
    load4(p0, p + i), load4(p1, p + i + 4), load4(t0, t + i), load4(t1, t + i + 4);
    x0 += alpha * p0, x1 += alpha * p1, r0 -= alpha * t0, r1 -= alpha * t1;
    store4(x + i, x0), store4(x + i + 4, x1), store4(r + i, r0), store4(r + i + 4, r1);
    s0 += r0 * r0;
    s1 += r1 * r1;
  }
  return sum4(s0 + s1);
}
// Blocks [b0, b1): z = M^-1 r by blocks, M_b^-1 symmetric, stored with rows padded to 8 (row j
// = column j); or z = inv_d r (no blocks).
SEMSUPER_VECTOR_CLONES
void block_jacobi(const double* inverse, const double* inv_d, const double* r, std::size_t b0,
                  std::size_t b1, double* z) {
  for (std::size_t b = b0; b < b1; ++b) {
    const double* rb = r + b * 8;
    if (!inverse) {
      for (int i = 0; i < 8; ++i) z[b * 8 + i] = inv_d[b * 8 + i] * rb[i];
      continue;
    }
    V4 z0, z1;
    combine_rows(inverse + b * kStored, rb, z0, z1);
    store4(z + b * 8, z0), store4(z + b * 8 + 4, z1);
  }
}
// Blocks [b0, b1): out_{o(b)} (8) += sum_j v_{w(b)}[j] * row j of M_b (7 rows of 8 floats),
// o and w the aggregate or the block: P^T r (M = P, o = aggregate) and P rc (M = P^T,
// w = aggregate).
SEMSUPER_VECTOR_CLONES
void coarse_rows(const float* m, const double* v, const std::uint32_t* v_at,
                 const std::uint32_t* out_at, std::size_t b0, std::size_t b1, double* out) {
  for (std::size_t b = b0; b < b1; ++b) {
    double* ob = out + 8 * (out_at ? out_at[b] : b);
    V4 c0, c1, y0, y1;
    combine_rows(m + b * kStored, v + 8 * (v_at ? v_at[b] : b), c0, c1);
    load4(y0, ob), load4(y1, ob + 4);
    store4(ob, y0 + c0), store4(ob + 4, y1 + c1);
  }
}
// Blocks [b0, b1): p = z + beta p.
SEMSUPER_VECTOR_CLONES
void direction(double beta, const double* z, std::size_t b0, std::size_t b1, double* p) {
  for (std::size_t i = 8 * b0; i < 8 * b1; i += 8) {
    V4 z0, z1, p0, p1;
    load4(z0, z + i), load4(z1, z + i + 4), load4(p0, p + i), load4(p1, p + i + 4);
    store4(p + i, z0 + beta * p0), store4(p + i + 4, z1 + beta * p1);
  }
}

bool CgSolver::solve(std::span<const double> d_in, std::span<const double> rhs_in,
                     std::span<double> x_out) {
  const std::size_t blocks = a_.blocks, n8 = blocks * 8;
  const auto& pairs = a_.pairs;
  const CoarseSpace& coarse_space = options_.coarse;
  // Two threads from kParallelBlocks blocks; each pass is two chunks, whichever thread runs
  // them, so the sums are the same on one thread.
  const bool parallel = options_.parallel && pairs.size() >= NormalEquations::kParallelBlocks &&
                        std::thread::hardware_concurrency() > 1;
  // One helper thread for the solver's life (a frame's solves), not one a solve.
  if (parallel && !helper_) helper_ = std::make_unique<detail::StepHelper>(true);
  detail::StepHelper serial(false);
  detail::StepHelper& helper = parallel ? *helper_ : serial;
  // The product's two chunks: runs of pairs with equal products; the vectors' two halves:
  // blocks [half[h], half[h + 1]).
  std::size_t chunk_begin[3] = {0, 0, pairs.size()};
  {
    std::size_t total = 0, products = 0, k = 0;
    for (const auto& [a, b] : pairs) total += a == b ? 1 : 2;
    for (; k < pairs.size() && 2 * products < total; ++k)
      products += pairs[k].first == pairs[k].second ? 1 : 2;
    chunk_begin[1] = k;
  }
  const std::size_t half[3] = {0, blocks / 2, blocks};
  // Sized here, kept across solves: a chunk must not allocate (nor throw) on the helper thread,
  // and fresh pages cost more than the arithmetic on them. Padded: the eighth of a block 0.
  for (auto* v : {&x_, &r_, &z_, &t_, &p_, &d8_, &inv_d8_}) v->assign(n8, 0.0);
  partial_.resize(2 * n8);
  double *x = x_.data(), *r = r_.data(), *z = z_.data(), *t = t_.data(), *p = p_.data();
  double rhs_norm2 = 0;
  for (std::size_t b = 0; b < blocks; ++b)
    for (int i = 0; i < kBlock; ++i) {
      const std::size_t e = b * kBlock + i, at = b * 8 + i;
      d8_[at] = d_in[e];
      inv_d8_[at] = 1.0 / d_in[e];
      r[at] = rhs_in[e];
      rhs_norm2 += rhs_in[e] * rhs_in[e];
    }
  iterations_ = 0;
  if (!std::isfinite(rhs_norm2)) return false;  // (a zero step would pass for a solution)
  if (rhs_norm2 > 0) {
    // With a coarse space (additive two-level): z = B^-1 r + P (P^T (A + damping) P)^-1 P^T r,
    // B the damped 7x7 diagonal blocks. Factorised in place in a matrix kept across solves.
    const bool two_level = coarse_matrix_.rows() > 0;
    if (two_level) {
      coarse_damped_ = coarse_matrix_;
      Eigen::MatrixXd& c = coarse_damped_;
      for (std::size_t b = 0; b < blocks; ++b) {  // + P^T D P
        const Eigen::Index ib = kBlock * coarse_space.aggregate[b];
        for (std::uint32_t e = prolongation_begin_[b]; e < prolongation_begin_[b + 1]; ++e)
          for (std::uint32_t f = prolongation_begin_[b]; f < prolongation_begin_[b + 1]; ++f) {
            const auto &pe = prolongation_[e], &q = prolongation_[f];
            if (pe.row == q.row)
              c(ib + pe.col, ib + q.col) += pe.value * d_in[kBlock * b + pe.row] * q.value;
          }
      }
    } else {
      coarse_damped_.resize(0, 0);
    }
    Eigen::LLT<Eigen::Ref<Eigen::MatrixXd>> coarse(coarse_damped_);
    const bool use_coarse = two_level && coarse.info() == Eigen::Success;
    const bool use_blocks = use_coarse || options_.kind == SolverParams::Linear::cg_block_jacobi;
    const std::size_t coarse_count = use_coarse ? coarse_space.count : 0;
    for (int h = 0; h < 2; ++h) {
      rc8_[h].assign(coarse_count * 8, 0.0);
      solution8_[h].assign(coarse_count * 8, 0.0);
      rc_[h].resize(static_cast<Eigen::Index>(coarse_count * kBlock));
    }
    // B^-1 per block, rows padded to 8 (Jacobi where a block does not factorise); each half's
    // on its thread.
    block_inverse_.assign(use_blocks ? blocks * kStored : 0, 0.0);
    auto invert = [&](std::uint32_t h) {
      for (std::size_t b = half[h]; use_blocks && b < half[h + 1]; ++b) {
        M7 m = M7::Zero();
        if (a_.diagonal[b] >= 0)  // rows 8 apart (the values' padding)
          m = Eigen::Map<const M7, 0, Eigen::OuterStride<8>>(
              &a_.values[static_cast<std::size_t>(a_.diagonal[b]) * kStored]);
        m.diagonal() += Eigen::Map<const Eigen::Matrix<double, kBlock, 1>>(&d_in[kBlock * b]);
        Eigen::Map<M7, 0, Eigen::OuterStride<8>> inverse(&block_inverse_[b * kStored]);
        Eigen::LLT<M7> llt(m);
        if (llt.info() == Eigen::Success)
          inverse = llt.solve(M7::Identity());
        else
          for (int i = 0; i < kBlock; ++i) inverse(i, i) = inv_d8_[b * 8 + i];
      }
    };
    helper.run(2, invert);
    const double* inverse = use_blocks ? block_inverse_.data() : nullptr;
    const std::uint32_t* aggregate = coarse_space.aggregate.data();
    // Each pass's two chunks leave their half's dot product in sums[h], added in order.
    double sums[2] = {0, 0}, alpha = 0, beta = 0;
    auto both = [&](auto&& f) {
      helper.run(2, f);
      return sums[0] + sums[1];
    };
    // z = B^-1 r, and the half's P^T r (the first pass of the preconditioner).
    auto precondition_blocks = [&](std::uint32_t h) {
      block_jacobi(inverse, inv_d8_.data(), r, half[h], half[h + 1], z);
      if (!use_coarse) return;
      std::fill(rc8_[h].begin(), rc8_[h].end(), 0.0);
      coarse_rows(p8_.data(), r, nullptr, aggregate, half[h], half[h + 1], rc8_[h].data());
    };
    // z += P (the coarse solve of P^T r), each half solving it for itself; returns r.z.
    auto precondition_coarse = [&](std::uint32_t h) {
      if (use_coarse) {
        Eigen::VectorXd& rc = rc_[h];
        for (std::size_t g = 0; g < coarse_count; ++g)
          for (int i = 0; i < kBlock; ++i)
            rc[static_cast<Eigen::Index>(g * kBlock + i)] = rc8_[0][g * 8 + i] + rc8_[1][g * 8 + i];
        coarse.solveInPlace(rc);
        double* rc8 = solution8_[h].data();  // (rc8_ is still being read by the other half)
        for (std::size_t g = 0; g < coarse_count; ++g)
          for (int i = 0; i < 8; ++i)
            rc8[g * 8 + i] = i < kBlock ? rc[static_cast<Eigen::Index>(g * kBlock + i)] : 0.0;
        coarse_rows(pt8_.data(), rc8, aggregate, nullptr, half[h], half[h + 1], z);
      }
      V4 s0 = {}, s1 = {};
      for (std::size_t i = 8 * half[h]; i < 8 * half[h + 1]; i += 8) {
        V4 r0, r1, z0, z1;
        load4(r0, r + i), load4(r1, r + i + 4), load4(z0, z + i), load4(z1, z + i + 4);
        s0 += r0 * z0;
        s1 += r1 * z1;
      }
      sums[h] = sum4(s0 + s1);
    };
    auto product = [&](std::uint32_t c) {
      double* into = &partial_[c * n8];
      std::fill_n(into, n8, 0.0);
      block_product(a_.values.data(), pairs.data(), chunk_begin[c], chunk_begin[c + 1], p, into);
    };
    auto merge = [&](std::uint32_t h) {
      sums[h] = merge_product(d8_.data(), p, partial_.data(), 2, n8, half[h], half[h + 1], t);
    };
    // x, r updated, then the preconditioner's first pass.
    auto step = [&](std::uint32_t h) {
      sums[h] = update(alpha, p, t, half[h], half[h + 1], x, r);
      precondition_blocks(h);
    };
    auto next_direction = [&](std::uint32_t h) { direction(beta, z, half[h], half[h + 1], p); };
    // Preconditioned conjugate gradients (Eigen's ConjugateGradient's steps).
    const double threshold = std::max(options_.cg_tolerance * options_.cg_tolerance * rhs_norm2,
                                      std::numeric_limits<double>::min());
    both(precondition_blocks);
    double rz = both(precondition_coarse);
    std::copy_n(z, n8, p);
    std::uint32_t i = 0;
    if (rhs_norm2 >= threshold)
      while (i < options_.cg_max_iterations) {
        helper.run(2, product);
        alpha = rz / both(merge);
        if (both(step) < threshold) break;
        const double rz_old = rz;
        rz = both(precondition_coarse);
        beta = rz / rz_old;
        helper.run(2, next_direction);
        ++i;
      }
    iterations_ = i;
  }
  for (std::size_t b = 0; b < blocks; ++b)
    for (int i = 0; i < kBlock; ++i) {
      const double v = x[b * 8 + i];
      if (!std::isfinite(v)) return false;
      x_out[b * kBlock + i] = v;
    }
  return true;
}
}  // namespace

std::unique_ptr<LinearSolver> make_cg_solver(const LinearSolverOptions& options) {
  return std::make_unique<CgSolver>(options);
}

}  // namespace semsuper::tracker
