// The step's linear solve by a sparse Cholesky factorisation (Eigen's SimplicialLLT): exact,
// no iterations, one factorisation per solve (the damping changes the diagonal).
//
// Why the ordering is computed on the 7x7 blocks: AMD over the blocks' graph (~500 nodes and
// T_g, which meets every node and so comes last) is the scalar matrix's ordering up to the
// order inside a block, at 1/49 of the pattern. The permuted upper triangle is built once per
// pattern as an index into the stored blocks, so each solve only gathers values and factorises.
#include <Eigen/OrderingMethods>
#include <Eigen/SparseCholesky>
#include <Eigen/SparseCore>

#include <algorithm>
#include <cstdint>
#include <limits>
#include <vector>

#include "linear_solver.h"

namespace semsuper::tracker {

namespace {
constexpr std::size_t kRow = BlockMatrix::kRow, kStored = BlockMatrix::kBlockStride;
using SparseMatrix = Eigen::SparseMatrix<double, Eigen::ColMajor, int>;

class DirectSolver final : public LinearSolver {
 public:
  void set_matrix(const BlockMatrix& a) override {
    a_ = a;
    const bool same_pattern = a.blocks == blocks_ && std::equal(a.pairs.begin(), a.pairs.end(),
                                                                pairs_.begin(), pairs_.end());
    if (same_pattern) return;
    blocks_ = a.blocks;
    pairs_.assign(a.pairs.begin(), a.pairs.end());
    analyse();
  }

  bool solve(std::span<const double> d, std::span<const double> rhs, std::span<double> x) override {
    const std::size_t n = blocks_ * kBlock;
    // The values, gathered: a non-negative source is an index into the stored blocks, a
    // negative one -1 - i the damped diagonal's entry i.
    double* value = matrix_.valuePtr();
    for (std::size_t k = 0; k < source_.size(); ++k) {
      const std::int64_t s = source_[k];
      value[k] =
          s >= 0 ? a_.values[static_cast<std::size_t>(s)] : d[static_cast<std::size_t>(-1 - s)];
    }
    llt_.factorize(matrix_);
    if (llt_.info() != Eigen::Success) return false;
    Eigen::VectorXd b(static_cast<Eigen::Index>(n));
    for (std::size_t i = 0; i < n; ++i) b[static_cast<Eigen::Index>(position_[i])] = rhs[i];
    const Eigen::VectorXd y = llt_.solve(b);
    if (!y.allFinite()) return false;
    for (std::size_t i = 0; i < n; ++i) x[i] = y[static_cast<Eigen::Index>(position_[i])];
    return true;
  }

 private:
  void analyse() {
    const auto nb = static_cast<int>(blocks_);
    // AMD on the blocks' pattern.
    Eigen::SparseMatrix<double, Eigen::ColMajor, int> pattern(nb, nb);
    {
      std::vector<Eigen::Triplet<double, int>> t;
      t.reserve(pairs_.size() + blocks_);
      for (int b = 0; b < nb; ++b) t.emplace_back(b, b, 1.0);
      for (const auto& [pa, pb] : pairs_)
        if (pa != pb) t.emplace_back(static_cast<int>(pa), static_cast<int>(pb), 1.0);
      pattern.setFromTriplets(t.begin(), t.end());
    }
    Eigen::PermutationMatrix<Eigen::Dynamic, Eigen::Dynamic, int> order;  // new -> old
    Eigen::AMDOrdering<int>()(pattern, order);
    std::vector<int> new_of(blocks_);
    for (int k = 0; k < nb; ++k) new_of[static_cast<std::size_t>(order.indices()[k])] = k;
    position_.resize(blocks_ * kBlock);
    for (std::size_t b = 0; b < blocks_; ++b)
      for (int c = 0; c < kBlock; ++c)
        position_[b * kBlock + c] = static_cast<std::uint32_t>(new_of[b]) * kBlock + c;
    // The permuted upper triangle, block column by block column: each block column lists its
    // blocks (row block, stored pair, transposed?) in row order.
    struct Entry {
      int row;
      std::int64_t pair;  // -1: the diagonal block's diagonal only
      bool transposed;
    };
    std::vector<std::vector<Entry>> column(blocks_);
    std::vector<bool> has_diagonal(blocks_, false);
    for (std::size_t k = 0; k < pairs_.size(); ++k) {
      const int ra = new_of[pairs_[k].first], rb = new_of[pairs_[k].second];
      if (ra == rb) has_diagonal[static_cast<std::size_t>(ra)] = true;
      if (ra <= rb)
        column[static_cast<std::size_t>(rb)].push_back({ra, static_cast<std::int64_t>(k), false});
      else
        column[static_cast<std::size_t>(ra)].push_back({rb, static_cast<std::int64_t>(k), true});
    }
    for (std::size_t c = 0; c < blocks_; ++c) {
      if (!has_diagonal[c]) column[c].push_back({static_cast<int>(c), -1, false});
      std::sort(column[c].begin(), column[c].end(),
                [](const Entry& x, const Entry& y) { return x.row < y.row; });
    }
    const auto n = static_cast<Eigen::Index>(blocks_ * kBlock);
    std::vector<int> outer(static_cast<std::size_t>(n) + 1, 0), inner;
    source_.clear();
    std::vector<std::uint32_t> old_of(blocks_);
    for (std::size_t b = 0; b < blocks_; ++b)
      old_of[static_cast<std::size_t>(new_of[b])] = static_cast<std::uint32_t>(b);
    for (std::size_t cb = 0; cb < blocks_; ++cb)
      for (int cc = 0; cc < kBlock; ++cc) {
        const std::size_t col = cb * kBlock + static_cast<std::size_t>(cc);
        for (const Entry& e : column[cb]) {
          const bool diagonal = e.row == static_cast<int>(cb);
          // The upper triangle of a diagonal block; of an absent one (no stored pair) its
          // diagonal alone.
          const int rows = diagonal ? cc + 1 : kBlock;
          for (int rr = e.pair < 0 ? cc : 0; rr < rows; ++rr) {
            inner.push_back(e.row * kBlock + rr);
            if (diagonal && rr == cc) {  // the damped diagonal, in the old numbering
              source_.push_back(-1 - static_cast<std::int64_t>(old_of[cb] * kBlock +
                                                               static_cast<std::uint32_t>(cc)));
            } else {
              // Stored block (a, b) holds A(a-param i, b-param j) at i * 8 + j.
              const std::size_t i =
                  e.transposed ? static_cast<std::size_t>(cc) : static_cast<std::size_t>(rr);
              const std::size_t j =
                  e.transposed ? static_cast<std::size_t>(rr) : static_cast<std::size_t>(cc);
              source_.push_back(static_cast<std::int64_t>(
                  static_cast<std::size_t>(e.pair) * kStored + i * kRow + j));
            }
          }
        }
        outer[col + 1] = static_cast<int>(inner.size());
      }
    matrix_ = SparseMatrix(n, n);
    matrix_.resizeNonZeros(static_cast<Eigen::Index>(inner.size()));
    std::copy(outer.begin(), outer.end(), matrix_.outerIndexPtr());
    std::copy(inner.begin(), inner.end(), matrix_.innerIndexPtr());
    llt_.analyzePattern(matrix_);
  }

  BlockMatrix a_;
  std::size_t blocks_ = 0;
  std::vector<std::pair<std::uint32_t, std::uint32_t>> pairs_;
  std::vector<std::uint32_t> position_;  // unknown i (old numbering) -> its row in matrix_
  std::vector<std::int64_t> source_;     // per non-zero of matrix_
  SparseMatrix matrix_;                  // the permuted upper triangle
  Eigen::SimplicialLLT<SparseMatrix, Eigen::Upper, Eigen::NaturalOrdering<int>> llt_;
};
}  // namespace

std::unique_ptr<LinearSolver> make_direct_solver() {
  return std::make_unique<DirectSolver>();
}

}  // namespace semsuper::tracker
