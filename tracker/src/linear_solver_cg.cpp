// Preconditioned conjugate gradients over the assembled 7x7 blocks: Jacobi, 7x7 block-Jacobi,
// or block-Jacobi plus an exact solve in a coarse space of rigid node groups (two-level).
#include <Eigen/Cholesky>
#include <Eigen/Core>

#include <algorithm>
#include <cmath>
#include <limits>
#include <thread>

#include "linear_solver.h"
#include "normal_equations_detail.h"
#include "step_helper.h"

namespace semsuper::tracker {

namespace {
constexpr std::size_t kRow = BlockMatrix::kRow, kStored = BlockMatrix::kBlockStride;
using M7 = Eigen::Matrix<double, kBlock, kBlock, Eigen::RowMajor>;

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
    }
    if (!fits) {
      coarse_matrix_.resize(0, 0);
      return;
    }
    // P^T A P without the diagonal, block by block (over the non-zeros of P): the damping is
    // added per solve.
    coarse_matrix_.setZero(kBlock * c.count, kBlock * c.count);
    for (std::size_t k = 0; k < a.pairs.size(); ++k) {
      const auto [pa, pb] = a.pairs[k];
      const double* B = &a.values[k * kStored];
      M7 bp = M7::Zero();  // B P_b
      for (std::uint32_t e = prolongation_begin_[pb]; e < prolongation_begin_[pb + 1]; ++e) {
        const auto& p = prolongation_[e];
        for (int i = 0; i < kBlock; ++i) bp(i, p.col) += B[i * kRow + p.row] * p.value;
      }
      M7 m = M7::Zero();  // P_a^T B P_b
      for (std::uint32_t e = prolongation_begin_[pa]; e < prolongation_begin_[pa + 1]; ++e) {
        const auto& p = prolongation_[e];
        m.row(p.col) += p.value * bp.row(p.row);
      }
      const Eigen::Index ia = kBlock * c.aggregate[pa], ib = kBlock * c.aggregate[pb];
      coarse_matrix_.block<kBlock, kBlock>(ia, ib) += m;
      if (pa != pb) coarse_matrix_.block<kBlock, kBlock>(ib, ia) += m.transpose();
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
  std::vector<double> x8_, partial_;
  std::vector<M7> block_inverse_;
  Eigen::MatrixXd coarse_damped_;
  Eigen::VectorXd x_, r_, z_, t_, p_, rc_, inv_d_;
};

bool CgSolver::solve(std::span<const double> d_in, std::span<const double> rhs_in,
                     std::span<double> x_out) {
  const std::size_t blocks = a_.blocks, n = blocks * kBlock;
  const auto N = static_cast<Eigen::Index>(n);
  const Eigen::Map<const Eigen::VectorXd> d(d_in.data(), N), rhs(rhs_in.data(), N);
  const auto& pairs = a_.pairs;
  const CoarseSpace& coarse_space = options_.coarse;
  // The pairs in kChunks runs of equal products, each summed into its own vector and the
  // vectors added to D x in a fixed order: on two threads from kParallelBlocks blocks, the
  // same sums on one.
  const bool parallel = options_.parallel && pairs.size() >= NormalEquations::kParallelBlocks &&
                        std::thread::hardware_concurrency() > 1;
  // One helper thread for the solver's life (a frame's solves), not one a solve.
  if (parallel && !helper_) helper_ = std::make_unique<detail::StepHelper>(true);
  detail::StepHelper serial(false);
  detail::StepHelper& helper = parallel ? *helper_ : serial;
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
  // Sized here, kept across solves: a chunk must not allocate (nor throw) on the helper thread,
  // and fresh pages cost more than the arithmetic on them.
  x8_.assign(blocks * 8, 0.0);
  partial_.resize(kChunks * blocks * 8);
  auto apply = [&](const Eigen::VectorXd& x, Eigen::VectorXd& y) {
    for (std::size_t b = 0; b < blocks; ++b)
      std::copy_n(&x[static_cast<Eigen::Index>(b * kBlock)], kBlock, &x8_[b * 8]);
    auto chunk = [&](std::uint32_t c) {
      double* into = &partial_[c * blocks * 8];
      std::fill_n(into, blocks * 8, 0.0);
      block_product(a_.values.data(), pairs.data(), chunk_begin[c], chunk_begin[c + 1], x8_.data(),
                    into);
    };
    helper.run(kChunks, chunk);
    // y = D x + the chunks' sums, in chunk order (one pass).
    const double* part = partial_.data();
    const std::size_t stride = blocks * 8;
    for (std::size_t b = 0; b < blocks; ++b)
      for (int i = 0; i < kBlock; ++i) {
        const auto e = static_cast<Eigen::Index>(b * kBlock + i);
        const std::size_t at = b * 8 + i;
        double v = d[e] * x[e];
        for (std::uint32_t c = 0; c < kChunks; ++c) v += part[c * stride + at];
        y[e] = v;
      }
  };
  // Preconditioned conjugate gradients, step for step as Eigen's ConjugateGradient.
  Eigen::VectorXd& x = x_;
  x.setZero(N);
  iterations_ = 0;
  const double rhs_norm2 = rhs.squaredNorm();
  if (!std::isfinite(rhs_norm2)) return false;  // (a zero step would pass for a solution)
  if (rhs_norm2 > 0) {
    inv_d_ = d.cwiseInverse();
    const Eigen::VectorXd& inv_d = inv_d_;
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
            const auto &p = prolongation_[e], &q = prolongation_[f];
            if (p.row == q.row)
              c(ib + p.col, ib + q.col) += p.value * d[kBlock * b + p.row] * q.value;
          }
      }
    } else {
      coarse_damped_.resize(0, 0);
    }
    Eigen::LLT<Eigen::Ref<Eigen::MatrixXd>> coarse(coarse_damped_);
    const bool use_coarse = two_level && coarse.info() == Eigen::Success;
    const bool use_blocks = use_coarse || options_.kind == SolverParams::Linear::cg_block_jacobi;
    rc_.resize(use_coarse ? coarse_matrix_.rows() : 0);
    Eigen::VectorXd& rc = rc_;
    // B^-1 per block (Jacobi where a block does not factorise).
    block_inverse_.resize(use_blocks ? blocks : 0);
    std::vector<M7>& block_inverse = block_inverse_;
    for (std::size_t b = 0; b < block_inverse.size(); ++b) {
      M7 m = M7::Zero();
      if (a_.diagonal[b] >= 0)  // rows 8 apart (the values' padding)
        m = Eigen::Map<const M7, 0, Eigen::OuterStride<8>>(
            &a_.values[static_cast<std::size_t>(a_.diagonal[b]) * kStored]);
      m.diagonal() += d.segment<kBlock>(kBlock * static_cast<Eigen::Index>(b));
      Eigen::LLT<M7> llt(m);
      if (llt.info() == Eigen::Success)
        block_inverse[b] = llt.solve(M7::Identity());
      else
        block_inverse[b] =
            inv_d.segment<kBlock>(kBlock * static_cast<Eigen::Index>(b)).asDiagonal();
    }
    auto block_jacobi = [&](const Eigen::VectorXd& r, Eigen::VectorXd& z) {
      for (std::size_t b = 0; b < blocks; ++b) {
        const auto i = kBlock * static_cast<Eigen::Index>(b);
        z.segment<kBlock>(i).noalias() = block_inverse[b] * r.segment<kBlock>(i);
      }
    };
    auto precondition = [&](const Eigen::VectorXd& r, Eigen::VectorXd& z) {
      if (!use_coarse) {
        if (use_blocks)
          block_jacobi(r, z);
        else
          z = inv_d.cwiseProduct(r);
        return;
      }
      // Block-Jacobi and the coarse solve, one chunk each.
      auto chunk = [&](std::uint32_t c) {
        if (c == 0) {
          block_jacobi(r, z);
          return;
        }
        rc.setZero();
        for (std::size_t b = 0; b < blocks; ++b) {  // P^T r
          const Eigen::Index ib = kBlock * coarse_space.aggregate[b];
          for (std::uint32_t e = prolongation_begin_[b]; e < prolongation_begin_[b + 1]; ++e) {
            const auto& p = prolongation_[e];
            rc[ib + p.col] += p.value * r[kBlock * b + p.row];
          }
        }
        coarse.solveInPlace(rc);
      };
      helper.run(2, chunk);
      for (std::size_t b = 0; b < blocks; ++b) {  // + P rc
        const Eigen::Index ib = kBlock * coarse_space.aggregate[b];
        for (std::uint32_t e = prolongation_begin_[b]; e < prolongation_begin_[b + 1]; ++e) {
          const auto& p = prolongation_[e];
          z[kBlock * b + p.row] += p.value * rc[ib + p.col];
        }
      }
    };
    const double threshold = std::max(options_.cg_tolerance * options_.cg_tolerance * rhs_norm2,
                                      std::numeric_limits<double>::min());
    Eigen::VectorXd &r = r_, &z = z_, &t = t_, &p = p_;
    r = rhs;
    z.resize(N);
    t.resize(N);
    precondition(r, z);
    p = z;
    double rz = r.dot(z);
    std::uint32_t i = 0;
    if (r.squaredNorm() >= threshold)
      while (i < options_.cg_max_iterations) {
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
    iterations_ = i;
  }
  if (!x.allFinite()) return false;
  std::copy_n(x.data(), n, x_out.data());
  return true;
}
}  // namespace

std::unique_ptr<LinearSolver> make_cg_solver(const LinearSolverOptions& options) {
  return std::make_unique<CgSolver>(options);
}

}  // namespace semsuper::tracker
