// The step's linear solvers (solver.linear): each solves a random SPD block system to its
// tolerance, the direct solve and CG agree, and the normal equations they solve equal a dense
// J^T J, J^T r built from the same rows, bit for bit across thread counts and runs.
#include <catch2/catch.hpp>

#include <Eigen/Cholesky>
#include <Eigen/Core>

#include <bit>
#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include "grid_graph.h"
#include "semsuper/tracker/solver.h"
#include "solver_rows.h"

using namespace semsuper;
using tracker::kBlock;
using Linear = tracker::SolverParams::Linear;

namespace {

constexpr Linear kAll[] = {Linear::cg_jacobi, Linear::cg_block_jacobi, Linear::cg_two_level,
                           Linear::direct};

const char* name_of(Linear k) {
  switch (k) {
    case Linear::cg_jacobi:
      return "cg-jacobi";
    case Linear::cg_block_jacobi:
      return "cg-block-jacobi";
    case Linear::cg_two_level:
      return "cg-two-level";
    case Linear::direct:
      return "direct";
  }
  return "?";
}

// Rows over `nodes` nodes, every fifth invalid, the padding floats poisoned.
std::vector<float> rows_with_padding(std::uint32_t count, std::uint32_t nodes, unsigned seed) {
  return test::random_solver_rows(count, nodes, seed, {5, 2, 3, true});
}

// The dense J (valid rows x 7 (nodes + 1)) and r of the same rows.
std::pair<Eigen::MatrixXd, Eigen::VectorXd> dense_rows(const std::vector<float>& rows,
                                                       std::uint32_t count, std::uint32_t nodes) {
  const auto n = static_cast<Eigen::Index>(kBlock * (nodes + 1));
  std::vector<std::uint32_t> valid;
  for (std::uint32_t i = 0; i < count; ++i)
    if (rows[std::size_t{i} * tracker::kIcpRowFloats + 1] != 0.0f) valid.push_back(i);
  Eigen::MatrixXd J = Eigen::MatrixXd::Zero(static_cast<Eigen::Index>(valid.size()), n);
  Eigen::VectorXd r(static_cast<Eigen::Index>(valid.size()));
  for (std::size_t v = 0; v < valid.size(); ++v) {
    const float* row = &rows[std::size_t{valid[v]} * tracker::kIcpRowFloats];
    const auto i = static_cast<Eigen::Index>(v);
    r[i] = row[0];
    for (int c = 0; c < kBlock; ++c) J(i, c) += row[8 + c];
    for (int k = 0; k < 4; ++k) {
      const auto b = 1 + std::bit_cast<std::uint32_t>(row[4 + k]);
      for (int c = 0; c < kBlock; ++c)
        J(i, static_cast<Eigen::Index>(b * kBlock + static_cast<std::uint32_t>(c))) +=
            row[16 + 8 * k + c];
    }
  }
  return {J, r};
}

// NormalEquations::solve's damped matrix: A + mu max(diag A, 1e-6) + 1e-12 on the diagonal.
Eigen::MatrixXd damped(const Eigen::MatrixXd& A, double mu) {
  Eigen::MatrixXd M = A;
  for (Eigen::Index i = 0; i < A.rows(); ++i) M(i, i) += mu * std::max(A(i, i), 1e-6) + 1e-12;
  return M;
}

double max_abs(const std::vector<double>& v) {
  double m = 0;
  for (double x : v) m = std::max(m, std::abs(x));
  return m;
}

using test::grid_graph;

void configure(tracker::NormalEquations& ne, Linear kind, const tracker::EdGraph* graph) {
  ne.set_linear_solver(kind);
  ne.set_cg(1e-11, 5000);
  if (kind == Linear::cg_two_level && graph)
    ne.set_coarse_space(tracker::coarse_space(*graph, 4 * graph->mean_edge_length()));
}

}  // namespace

TEST_CASE("linear solver: the normal equations equal the dense J^T J, J^T r of their rows",
          "[solver][linear]") {
  // The grouped, vectorised build (padding floats set to huge values that must not enter)
  // against a dense build; the matrix is compared through the direct solve, which solves the
  // system the build made exactly.
  constexpr std::uint32_t kNodes = 12, kRows = 900;
  const auto rows = rows_with_padding(kRows, kNodes, 3);
  const auto [J, r] = dense_rows(rows, kRows, kNodes);
  const Eigen::MatrixXd A = J.transpose() * J;
  const Eigen::VectorXd g = J.transpose() * r;
  tracker::NormalEquations ne(kNodes + 1);
  ne.add_rows(rows, kRows);
  const auto& gradient = ne.gradient();
  REQUIRE(gradient.size() == static_cast<std::size_t>(g.size()));
  const double g_scale = g.cwiseAbs().maxCoeff();
  for (std::size_t i = 0; i < gradient.size(); ++i)
    CHECK(std::abs(gradient[i] - g[static_cast<Eigen::Index>(i)]) < 1e-12 * g_scale);
  const double mu = 1e-3;
  const Eigen::VectorXd expected = damped(A, mu).llt().solve(-g);
  configure(ne, Linear::direct, nullptr);
  std::vector<double> delta;
  REQUIRE(ne.solve(mu, delta));
  CHECK(ne.last_iterations() == 0);
  const double scale = expected.cwiseAbs().maxCoeff();
  REQUIRE(scale > 0);
  for (std::size_t i = 0; i < delta.size(); ++i)
    CHECK(std::abs(delta[i] - expected[static_cast<Eigen::Index>(i)]) < 1e-9 * scale);
}

TEST_CASE("linear solver: each solves a random SPD block system to its tolerance",
          "[solver][linear]") {
  // Random rows over 40 nodes: (A + damping) delta = -g with A = J^T J. Each solver's step
  // leaves a residual within its tolerance (CG: 1e-11 relative, direct: rounding), checked on
  // the dense matrix; odd damping too (mu 0.3), and a block no row meets (node 39 is skipped).
  constexpr std::uint32_t kNodes = 40, kRows = 2500;
  auto rows = rows_with_padding(kRows, kNodes - 1, 5);
  const auto [J, r] = dense_rows(rows, kRows, kNodes);
  const Eigen::MatrixXd A = J.transpose() * J;
  const Eigen::VectorXd g = J.transpose() * r;
  for (const double mu : {1e-3, 0.3})
    for (const Linear kind : kAll) {
      INFO(name_of(kind) << ", mu " << mu);
      tracker::NormalEquations ne(kNodes + 1);
      ne.add_rows(rows, kRows);
      configure(ne, kind, nullptr);
      std::vector<double> delta;
      REQUIRE(ne.solve(mu, delta));
      const Eigen::Map<const Eigen::VectorXd> x(delta.data(),
                                                static_cast<Eigen::Index>(delta.size()));
      const double residual = (damped(A, mu) * x + g).norm() / g.norm();
      CHECK(residual < 1e-9);
      if (kind == Linear::direct)
        CHECK(residual < 1e-12);
      else
        CHECK(ne.last_iterations() > 0);
    }
}

TEST_CASE("linear solver: the direct solve and CG agree on a tracker-shaped system",
          "[solver][linear]") {
  // A 20 x 20 grid held by ARAP, face and rotation terms, with data rows on every node (past
  // kParallelRows and kParallelBlocks: the threaded paths), solved by each solver; CG to a
  // tight tolerance gives the direct step.
  const auto graph = grid_graph(20, 0.005f);
  const tracker::SolverParams weights;
  auto params = tracker::DeformationParams::identity(graph.size());
  std::mt19937 rng(4);
  std::uniform_real_distribution<double> u(-1, 1);
  for (double& v : params.x) v += 0.01 * u(rng);
  const std::uint32_t kRows = 6000;
  const auto rows = rows_with_padding(kRows, static_cast<std::uint32_t>(graph.size()), 17);
  const tracker::NormalEquations::Rows all{rows, kRows};
  std::vector<double> reference;
  for (const Linear kind :
       {Linear::direct, Linear::cg_jacobi, Linear::cg_block_jacobi, Linear::cg_two_level}) {
    INFO(name_of(kind));
    tracker::NormalEquations ne(graph.size() + 1);
    ne.add_terms(std::span(&all, 1), graph, params, weights);
    configure(ne, kind, &graph);
    std::vector<double> delta;
    REQUIRE(ne.solve(1e-3, delta));
    if (kind == Linear::direct) {
      reference = delta;
      continue;
    }
    const double scale = max_abs(reference);
    REQUIRE(scale > 0);
    double worst = 0;
    for (std::size_t i = 0; i < delta.size(); ++i)
      worst = std::max(worst, std::abs(delta[i] - reference[i]));
    CHECK(worst < 1e-6 * scale);
  }
}

TEST_CASE("linear solver: every solver's step is bit for bit the same on one thread or two",
          "[solver][linear]") {
  // The build (two threads from kParallelRows rows) and the solve (CG's product on two threads
  // from kParallelBlocks blocks) do not depend on the threads, nor on the run.
  const auto graph = grid_graph(20, 0.005f);
  const tracker::SolverParams weights;
  const auto params = tracker::DeformationParams::identity(graph.size());
  const std::uint32_t kRows = 6000;
  const auto rows = rows_with_padding(kRows, static_cast<std::uint32_t>(graph.size()), 23);
  const tracker::NormalEquations::Rows all{rows, kRows};
  for (const Linear kind : kAll) {
    INFO(name_of(kind));
    std::vector<double> steps[3];
    std::vector<double> gradients[3];
    for (int run = 0; run < 3; ++run) {
      tracker::NormalEquations ne(graph.size() + 1);
      ne.set_parallel(run != 1);  // run 1: one thread
      ne.add_terms(std::span(&all, 1), graph, params, weights);
      configure(ne, kind, &graph);
      ne.set_cg(1e-6, 500);
      REQUIRE(ne.solve(1e-3, steps[run]));
      gradients[run] = ne.gradient();
    }
    CHECK(gradients[0] == gradients[1]);
    CHECK(gradients[0] == gradients[2]);
    CHECK(steps[0] == steps[1]);
    CHECK(steps[0] == steps[2]);
  }
}

TEST_CASE("linear solver: a solver kept across solves and builds steps as a fresh one does",
          "[solver][linear]") {
  // CG keeps its work vectors, coarse factorisation and helper thread from one solve to the
  // next (a frame's Gauss-Newton steps): a second damping, then a new build with other rows,
  // must give the fresh solver's step bit for bit, on two threads and on one.
  const auto graph = grid_graph(20, 0.005f);
  const tracker::SolverParams weights;
  const auto params = tracker::DeformationParams::identity(graph.size());
  const std::uint32_t kRows = 6000;
  const auto nodes = static_cast<std::uint32_t>(graph.size());
  const auto rows_a = rows_with_padding(kRows, nodes, 29),
             rows_b = rows_with_padding(kRows, nodes, 31);
  const tracker::NormalEquations::Rows a{rows_a, kRows}, b{rows_b, kRows};
  auto fresh = [&](const tracker::NormalEquations::Rows& rows, double mu, Linear kind,
                   bool parallel) {
    tracker::NormalEquations ne(graph.size() + 1);
    ne.set_parallel(parallel);
    configure(ne, kind, &graph);
    ne.set_cg(1e-6, 500);
    ne.add_terms(std::span(&rows, 1), graph, params, weights);
    std::vector<double> delta;
    REQUIRE(ne.solve(mu, delta));
    return delta;
  };
  for (const Linear kind : kAll)
    for (const bool parallel : {true, false}) {
      INFO(name_of(kind) << (parallel ? ", two threads" : ", one thread"));
      tracker::NormalEquations ne(graph.size() + 1);
      ne.set_parallel(parallel);
      configure(ne, kind, &graph);
      ne.set_cg(1e-6, 500);
      std::vector<double> delta;
      ne.add_terms(std::span(&a, 1), graph, params, weights);
      REQUIRE(ne.solve(1e-3, delta));
      CHECK(delta == fresh(a, 1e-3, kind, parallel));
      REQUIRE(ne.solve(1e-1, delta));  // the same matrix, more damping
      CHECK(delta == fresh(a, 1e-1, kind, parallel));
      ne.clear();  // a new build
      ne.add_terms(std::span(&b, 1), graph, params, weights);
      REQUIRE(ne.solve(1e-3, delta));
      CHECK(delta == fresh(b, 1e-3, kind, parallel));
    }
}

TEST_CASE("linear solver: a system that is not finite fails the solve, for each solver",
          "[solver][linear]") {
  for (const Linear kind : kAll) {
    INFO(name_of(kind));
    tracker::NormalEquations ne(4);
    std::vector<double> jac(2 * kBlock, 1.0);
    ne.add_residual(1.0, std::vector<std::uint32_t>{1, 2}, jac);
    jac[3] = std::numeric_limits<double>::quiet_NaN();
    ne.add_residual(1.0, std::vector<std::uint32_t>{2, 3}, jac);
    configure(ne, kind, nullptr);
    std::vector<double> delta;
    CHECK_FALSE(ne.solve(1e-3, delta));
  }
}
