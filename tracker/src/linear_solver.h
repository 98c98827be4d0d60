// The damped step's linear solve behind one interface (implementation detail of tracker/):
// NormalEquations assembles the matrix once per build and hands it to a LinearSolver, which
// solves it for each damping. Gauss-Newton / LM see neither: they call NormalEquations::solve.
// Implementations: conjugate gradients with a Jacobi, 7x7 block-Jacobi or two-level
// preconditioner (linear_solver_cg.cpp), and a sparse Cholesky factorisation
// (linear_solver_direct.cpp). docs/performance.md ("The step's linear solve") compares them.
#pragma once
#include <cstdint>
#include <memory>
#include <span>
#include <utility>
#include <vector>

#include "semsuper/tracker/params.h"
#include "semsuper/tracker/solver.h"

namespace semsuper::tracker {

// The assembled symmetric matrix less its diagonal: the stored upper 7x7 blocks (a <= b),
// sorted by (a, b), each row-major with its rows padded to 8 doubles (56 a block); a diagonal
// block's own diagonal is zero there (the solves add it back, damped: `d` below).
struct BlockMatrix {
  std::size_t blocks = 0;  // the system has kBlock * blocks unknowns
  std::span<const std::pair<std::uint32_t, std::uint32_t>> pairs;
  std::span<const double> values;          // kBlockStride per pair
  std::span<const std::int64_t> diagonal;  // per block: the index of its (b, b) pair, or -1
  static constexpr std::size_t kRow = 8, kBlockStride = kBlock * kRow;
};

class LinearSolver {
 public:
  virtual ~LinearSolver() = default;
  // A new matrix (after a build); `a`'s spans stay valid until the next call. Pattern work
  // (orderings, symbolic factorisations, coarse matrices) happens here, once per build.
  virtual void set_matrix(const BlockMatrix& a) = 0;
  // Solves (A + diag(d)) x = rhs, d the damped diagonal (n = kBlock * blocks, all > 0);
  // x has n entries. False when the solve fails (the matrix does not factorise, or x is not
  // finite): the optimiser then damps more. Deterministic: the same inputs give the same x bit
  // for bit, on one thread or two.
  virtual bool solve(std::span<const double> d, std::span<const double> rhs,
                     std::span<double> x) = 0;
  // Conjugate-gradient iterations of the last solve (0 for a direct one).
  virtual std::uint32_t iterations() const { return 0; }
};

struct LinearSolverOptions {
  SolverParams::Linear kind = SolverParams::Linear::cg_two_level;
  double cg_tolerance = 1e-5;  // relative residual
  std::uint32_t cg_max_iterations = 200;
  bool parallel = true;  // CG: two threads from NormalEquations::kParallelBlocks stored blocks
  // cg_two_level's coarse space (one that does not fit the matrix is ignored); empty: Jacobi
  // alone, as solver.coarse_cell_edges 0 gave before the interface.
  CoarseSpace coarse;
};

std::unique_ptr<LinearSolver> make_cg_solver(const LinearSolverOptions& options);
std::unique_ptr<LinearSolver> make_direct_solver();
inline std::unique_ptr<LinearSolver> make_linear_solver(const LinearSolverOptions& options) {
  return options.kind == SolverParams::Linear::direct ? make_direct_solver()
                                                      : make_cg_solver(options);
}

}  // namespace semsuper::tracker
