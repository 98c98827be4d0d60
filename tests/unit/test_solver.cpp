// Host solver: the regularisers' Jacobians against central differences of their cost, the
// semantic edge weights, and the damped solve with its predicted decrease.
#include <catch2/catch.hpp>
#include <glm/geometric.hpp>

#include <bit>
#include <cmath>
#include <limits>
#include <random>

#include "grid_graph.h"
#include "semsuper/tracker/quaternion.h"
#include "semsuper/tracker/semantics.h"
#include "semsuper/tracker/solver.h"
#include "solver_rows.h"

using namespace semsuper;
using tracker::kBlock;

namespace {

// A 3 x 2 grid of nodes 5 mm apart, 8-neighbour edges and two triangles per cell; node classes
// 0 0 1 / 0 1 1 (one-hot scores, one class group).
tracker::EdGraph small_graph() {
  tracker::EdGraph g;
  for (int y = 0; y < 2; ++y)
    for (int x = 0; x < 3; ++x) {
      const auto fx = static_cast<float>(x), fy = static_cast<float>(y);
      g.positions.emplace_back(0.005f * fx, 0.005f * fy, 0.1f + 0.001f * fx * fy);
    }
  g.edges = {{0, 1}, {1, 2}, {3, 4}, {4, 5}, {0, 3}, {1, 4},
             {2, 5}, {0, 4}, {1, 5}, {1, 3}, {2, 4}};
  g.triangles = {{0, 1, 4}, {0, 4, 3}, {1, 2, 5}, {1, 5, 4}};
  for (const auto& t : g.triangles) {
    const glm::vec3 a = g.positions[t[0]], b = g.positions[t[1]], c = g.positions[t[2]];
    g.triangle_area.push_back(0.5f * glm::length(glm::cross(b - a, c - a)));
  }
  g.radius.assign(g.size(), 0.005f);
  g.class_groups = 1;
  const int cls[6] = {0, 0, 1, 0, 1, 1};
  for (int c : cls) g.scores.push_back(c == 0 ? glm::vec4(1, 0, 0, 0) : glm::vec4(0, 1, 0, 0));
  return g;
}

tracker::DeformationParams perturbed(std::size_t nodes, unsigned seed) {
  auto p = tracker::DeformationParams::identity(nodes);
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-1, 1);
  for (std::size_t b = 0; b <= nodes; ++b) {
    for (int a = 0; a < 4; ++a) p.x[b * kBlock + a] += 0.05 * u(rng);
    for (int a = 4; a < 7; ++a) p.x[b * kBlock + a] += 0.001 * u(rng);
  }
  return p;
}

// 40 random rows r = J x - y over two blocks (a linear least-squares problem).
std::pair<std::vector<std::vector<double>>, std::vector<double>> random_rows(unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> n(0, 1);
  std::vector<std::vector<double>> J(40, std::vector<double>(2 * kBlock));
  std::vector<double> y(40);
  for (auto& row : J)
    for (auto& v : row) v = n(rng);
  for (auto& v : y) v = n(rng);
  return {J, y};
}

}  // namespace

TEST_CASE("regularisers: Jacobians match central differences of the cost, edge weights too",
          "[solver]") {
  auto g = small_graph();
  tracker::SolverParams w;
  w.arap_weight = 10;
  w.face_weight = 1;
  w.rot_weight = 1;
  for (const bool weighted : {false, true}) {
    tracker::weigh_graph_by_semantics(g, weighted ? 2.0 : 0.0);
    const auto p = perturbed(g.size(), 7);
    tracker::NormalEquations ne(g.size() + 1);
    const double cost = ne.add_regularisers(g, p, w);
    CHECK(cost == Approx(tracker::regulariser_cost(g, p, w)).epsilon(1e-12));
    REQUIRE(cost > 0);
    double worst = 0, largest = 0;
    for (std::size_t i = 0; i < p.x.size(); ++i) {
      auto plus = p, minus = p;
      const double h = 1e-7;
      plus.x[i] += h;
      minus.x[i] -= h;
      const double numeric =
          (tracker::regulariser_cost(g, plus, w) - tracker::regulariser_cost(g, minus, w)) /
          (2 * h);
      const double analytic = 2 * ne.gradient()[i];  // d(sum r^2)/dx = 2 J^T r
      worst = std::max(worst, std::abs(numeric - analytic));
      largest = std::max(largest, std::abs(numeric));
    }
    INFO("weighted " << weighted << ": largest " << largest << ", worst difference " << worst);
    REQUIRE(largest > 1e-6);
    CHECK(worst < 1e-5 * largest);
  }
}

TEST_CASE("regularisers: ARAP's blocks summed by direction are its rows added one by one",
          "[solver]") {
  // add_regularisers sums ARAP's J^T J by direction (three residuals, three blocks, sparse), not
  // as rows; the rows here are ARAP's definition (r = R(q_j)(g_k - g_j) + g_j + t_j - g_k - t_k,
  // weighted by sqrt(w arap_e)), added by add_residual. Same system up to rounding.
  auto g = small_graph();
  tracker::weigh_graph_by_semantics(g, 2.0);  // edge weights not all 1
  tracker::SolverParams w;
  w.arap_weight = 10;
  w.face_weight = 0;
  w.rot_weight = 0;
  const auto p = perturbed(g.size(), 5);
  tracker::NormalEquations by_direction(g.size() + 1), by_row(g.size() + 1);
  const double cost = by_direction.add_regularisers(g, p, w);
  double row_cost = 0;
  for (std::size_t ei = 0; ei < g.edges.size(); ++ei) {
    const double s = std::sqrt(w.arap_weight * g.edge_w(ei));
    for (int dir = 0; dir < 2; ++dir) {
      const std::uint32_t j = g.edges[ei][dir], k = g.edges[ei][1 - dir];
      const glm::dvec4 q(p.x[(1 + j) * kBlock], p.x[(1 + j) * kBlock + 1],
                         p.x[(1 + j) * kBlock + 2], p.x[(1 + j) * kBlock + 3]);
      const glm::dvec3 tj(p.x[(1 + j) * kBlock + 4], p.x[(1 + j) * kBlock + 5],
                          p.x[(1 + j) * kBlock + 6]);
      const glm::dvec3 tk(p.x[(1 + k) * kBlock + 4], p.x[(1 + k) * kBlock + 5],
                          p.x[(1 + k) * kBlock + 6]);
      const glm::dvec3 gj(g.positions[j]), gk(g.positions[k]);
      const glm::dvec3 r = tracker::rotate(q, gk - gj) + gj + tj - (gk + tk);
      glm::dvec3 J[4];
      tracker::rotate_jacobian(q, gk - gj, J);
      for (int c = 0; c < 3; ++c) {
        std::vector<double> jac(2 * kBlock, 0.0);
        for (int a = 0; a < 4; ++a) jac[a] = s * J[a][c];
        jac[4 + c] = s;
        jac[kBlock + 4 + c] = -s;
        by_row.add_residual(s * r[c], std::vector<std::uint32_t>{1 + j, 1 + k}, jac);
        row_cost += s * r[c] * s * r[c];
      }
    }
  }
  REQUIRE(cost > 0);
  CHECK(cost == row_cost);  // (summed in the same order)
  double largest = 0;
  for (const double v : by_row.gradient()) largest = std::max(largest, std::abs(v));
  REQUIRE(largest > 0);
  for (std::size_t i = 0; i < by_row.gradient().size(); ++i)
    CHECK(std::abs(by_direction.gradient()[i] - by_row.gradient()[i]) < 1e-12 * largest);
  // The matrices, through their steps (the direct solve: exact up to rounding).
  by_direction.set_linear_solver(tracker::SolverParams::Linear::direct);
  by_row.set_linear_solver(tracker::SolverParams::Linear::direct);
  std::vector<double> a, b;
  REQUIRE(by_direction.solve(1e-4, a));
  REQUIRE(by_row.solve(1e-4, b));
  double step = 0;
  for (const double v : b) step = std::max(step, std::abs(v));
  REQUIRE(step > 0);
  for (std::size_t i = 0; i < a.size(); ++i) CHECK(std::abs(a[i] - b[i]) < 1e-9 * step);
}

TEST_CASE("regularisers one by one: each is its weight's share, and they sum to the cost",
          "[solver]") {
  const auto g = small_graph();
  const auto p = perturbed(g.size(), 11);
  tracker::SolverParams w;
  w.arap_weight = 10;
  w.face_weight = 1;
  w.rot_weight = 1;
  const auto costs = tracker::regulariser_costs(g, p, w);
  const auto& parts = costs.parts;
  REQUIRE(parts.size() == 3);
  CHECK(std::string(parts[0].name) == "arap");
  CHECK(std::string(parts[1].name) == "face");
  CHECK(std::string(parts[2].name) == "rotation");
  double sum = 0;
  for (const auto& part : parts) {
    CHECK(part.active);
    CHECK(part.cost > 0);
    CHECK(part.count > 0);
    sum += part.cost;
  }
  CHECK(sum == Approx(costs.total).epsilon(1e-12));
  CHECK(costs.total == tracker::regulariser_cost(g, p, w));
  // Each part scales with its own weight alone; a weight of 0 leaves its part out.
  for (std::size_t k = 0; k < 3; ++k) {
    auto v = w;
    double* weight[] = {&v.arap_weight, &v.face_weight, &v.rot_weight};
    *weight[k] *= 2;
    const auto doubled = tracker::regulariser_costs(g, p, v).parts;
    for (std::size_t m = 0; m < 3; ++m)
      CHECK(doubled[m].cost == Approx((m == k ? 2 : 1) * parts[m].cost).epsilon(1e-9));
    *weight[k] = 0;
    const auto off = tracker::regulariser_costs(g, p, v).parts;
    CHECK_FALSE(off[k].active);
    CHECK(off[k].cost == 0);
    CHECK(off[k].count == 0);
  }
}

TEST_CASE(
    "weigh_graph_by_semantics: cross-class edges get exp(-kappa ln 2), triangles their weakest",
    "[solver][semantic]") {
  auto g = small_graph();
  tracker::weigh_graph_by_semantics(g, 3.0);
  REQUIRE(g.edge_weight.size() == g.edges.size());
  REQUIRE(g.triangle_weight.size() == g.triangles.size());
  const int cls[6] = {0, 0, 1, 0, 1, 1};
  const float cross = static_cast<float>(std::exp(-3.0 * std::log(2.0)));
  for (std::size_t e = 0; e < g.edges.size(); ++e)
    CHECK(g.edge_w(e) ==
          Approx(cls[g.edges[e][0]] == cls[g.edges[e][1]] ? 1.0f : cross).epsilon(1e-5));
  CHECK(g.triangle_w(0) == Approx(cross).epsilon(1e-5));  // 0 0 1
  CHECK(g.triangle_w(2) == Approx(cross).epsilon(1e-5));  // 0 1 1
  // A cross-class edge at weight 0 costs nothing however it is stretched.
  tracker::weigh_graph_by_semantics(g, 0.0);
  CHECK(g.edge_weight.empty());
  g.edges = {{1, 2}};
  g.triangles.clear();
  g.triangle_area.clear();
  g.edge_weight = {0.0f};
  tracker::SolverParams w;
  w.rot_weight = 0;
  w.face_weight = 0;
  auto p = tracker::DeformationParams::identity(g.size());
  p.x[3 * kBlock + 4] = 0.01;  // node 2 moves 1 cm
  CHECK(tracker::regulariser_cost(g, p, w) == 0.0);
  g.edge_weight = {0.25f};
  CHECK(tracker::regulariser_cost(g, p, w) == Approx(0.25 * 10 * 2 * 0.01 * 0.01).epsilon(1e-6));
}

TEST_CASE("normal equations: the damped solve and its predicted decrease on a linear problem",
          "[solver]") {
  // r = J x - y with fixed random J over two blocks: the cost is exactly quadratic, so the
  // predicted decrease equals the actual one for any damping.
  const std::uint32_t blocks[2] = {0, 1};
  const auto [J, y] = random_rows(3);
  auto cost = [&](const std::vector<double>& x) {
    double c = 0;
    for (std::size_t k = 0; k < J.size(); ++k) {
      double r = -y[k];
      for (int i = 0; i < 2 * kBlock; ++i)
        r += J[k][static_cast<std::size_t>(i)] * x[static_cast<std::size_t>(i)];
      c += r * r;
    }
    return c;
  };
  tracker::NormalEquations ne(2);
  for (std::size_t k = 0; k < J.size(); ++k) ne.add_residual(-y[k], blocks, J[k]);  // at x = 0
  const std::vector<double> zero(2 * kBlock, 0.0);
  double previous = cost(zero);
  for (const double mu : {10.0, 1.0, 1e-2, 1e-8}) {
    std::vector<double> delta;
    REQUIRE(ne.solve(mu, delta));
    REQUIRE(delta.size() == 2 * kBlock);
    const double actual = cost(zero) - cost(delta);
    INFO("mu " << mu);
    CHECK(ne.predicted_decrease(mu, delta) == Approx(actual).epsilon(1e-4));
    CHECK(cost(delta) < previous);  // less damping, closer to the minimum
    previous = cost(delta);
  }
  // At mu -> 0 the step is the least-squares solution: the gradient vanishes there (to the
  // conjugate gradients' relative tolerance of 1e-5).
  double g0 = 0;
  for (double v : ne.gradient()) g0 = std::max(g0, std::abs(v));
  REQUIRE(g0 > 1);
  std::vector<double> delta;
  REQUIRE(ne.solve(1e-12, delta));
  for (int i = 0; i < 2 * kBlock; ++i) {
    double gi = 0;
    for (std::size_t k = 0; k < J.size(); ++k) {
      double r = -y[k];
      for (int c = 0; c < 2 * kBlock; ++c)
        r += J[k][static_cast<std::size_t>(c)] * delta[static_cast<std::size_t>(c)];
      gi += J[k][static_cast<std::size_t>(i)] * r;
    }
    CHECK(std::abs(gi) < 1e-4 * g0);
  }
}

TEST_CASE("normal equations: a fixed block gets no step, the others solve without it", "[solver]") {
  // Two blocks coupled by random rows; with block 0 fixed the step of block 1 is the
  // least-squares solution of the rows with block 0 held at 0.
  const std::uint32_t blocks[2] = {0, 1};
  const auto [J, y] = random_rows(5);
  tracker::NormalEquations ne(2);
  ne.fix_block(0);
  for (std::size_t k = 0; k < J.size(); ++k) ne.add_residual(-y[k], blocks, J[k]);
  std::vector<double> delta;
  REQUIRE(ne.solve(1e-12, delta));
  for (int i = 0; i < kBlock; ++i) CHECK(delta[static_cast<std::size_t>(i)] == 0.0);
  for (int i = kBlock; i < 2 * kBlock; ++i) {  // block 1's gradient vanishes at the step
    double gi = 0;
    for (std::size_t k = 0; k < J.size(); ++k) {
      double r = -y[k];
      for (int c = kBlock; c < 2 * kBlock; ++c)
        r += J[k][static_cast<std::size_t>(c)] * delta[static_cast<std::size_t>(c)];
      gi += J[k][static_cast<std::size_t>(i)] * r;
    }
    CHECK(std::abs(gi) < 1e-3);
  }
}

TEST_CASE("solver: the Gauss-Newton schedule takes its steps with one evaluation each",
          "[solver]") {
  // One data row per node pulls its translation to a target (r = b_x - target, the rows'
  // layout of icp_terms), against the regularisers: both schedules bring the cost down, the
  // Gauss-Newton one with exactly 1 + gn_iterations evaluations.
  const auto g = small_graph();
  for (const auto optimiser :
       {tracker::SolverParams::Optimiser::lm, tracker::SolverParams::Optimiser::gauss_newton}) {
    tracker::SolverParams sp;
    sp.optimiser = optimiser;
    sp.min_correspondences = 0;
    sp.gn_iterations = 4;
    std::uint32_t evaluations = 0;
    auto evaluate = [&](const tracker::DeformationParams& x) {
      ++evaluations;
      tracker::TermEvaluation t;
      t.row_count = static_cast<std::uint32_t>(g.size());
      t.rows.assign(std::size_t{t.row_count} * tracker::kIcpRowFloats, 0.0f);
      for (std::uint32_t j = 0; j < g.size(); ++j) {
        float* r = &t.rows[std::size_t{j} * tracker::kIcpRowFloats];
        const double target = 0.002 * (1.0 + j % 2);
        const double res = x.x[(1 + j) * kBlock + 4] - target;
        r[0] = static_cast<float>(res);
        r[1] = 1.0f;
        for (int k = 0; k < 4; ++k) r[4 + k] = std::bit_cast<float>(j);
        r[16 + 4] = 1.0f;  // d r / d b_x of the row's first node
        t.cost += res * res;
      }
      t.count = t.row_count;
      tracker::Evaluation e;
      e.terms.push_back(std::move(t));
      e.regulariser_cost = tracker::regulariser_cost(g, x, sp);
      return e;
    };
    const auto outcome = tracker::solve_deformation(g, sp, evaluate);
    INFO("optimiser " << static_cast<int>(optimiser));
    CHECK(outcome.at_solution.total() < 0.5 * outcome.cost_before);
    if (optimiser == tracker::SolverParams::Optimiser::gauss_newton) {
      CHECK(evaluations == 1 + sp.gn_iterations);
      CHECK(outcome.iterations == sp.gn_iterations);
      // 0, by the terms: solve_deformation, which does not know them, takes the steps from
      // identity (the tracker resolves it first: gauss_newton_steps).
      sp.gn_iterations = 0;
      evaluations = 0;
      const auto by_terms = tracker::solve_deformation(g, sp, evaluate);
      CHECK(by_terms.iterations == tracker::kGaussNewtonSteps);
      CHECK(evaluations == 1 + tracker::kGaussNewtonSteps);
    }
  }
}

TEST_CASE("solver: the same-pairs accept test compares only the residuals both evaluations have",
          "[solver]") {
  // Rows by position (ICP): residual r at row i, valid flag in [1]; rows by sample (morph):
  // sorted pairs with the sample index in [2]; a term without keys counts whole.
  auto positional = [](std::vector<std::pair<float, bool>> rs) {
    tracker::TermEvaluation t;
    t.row_count = static_cast<std::uint32_t>(rs.size());
    t.rows.assign(rs.size() * tracker::kIcpRowFloats, 0.0f);
    for (std::size_t i = 0; i < rs.size(); ++i) {
      t.rows[i * tracker::kIcpRowFloats] = rs[i].first;
      t.rows[i * tracker::kIcpRowFloats + 1] = rs[i].second ? 1.0f : 0.0f;
      if (rs[i].second) t.cost += double{rs[i].first} * rs[i].first;
    }
    return t;
  };
  auto by_sample = [](std::vector<std::pair<std::uint32_t, float>> rs) {
    tracker::TermEvaluation t = {};
    t.key = tracker::TermEvaluation::RowKey::sample;
    t.row_count = static_cast<std::uint32_t>(rs.size());
    t.rows.assign(rs.size() * tracker::kIcpRowFloats, 0.0f);
    for (std::size_t i = 0; i < rs.size(); ++i) {
      t.rows[i * tracker::kIcpRowFloats] = rs[i].second;
      t.rows[i * tracker::kIcpRowFloats + 1] = 1.0f;
      t.rows[i * tracker::kIcpRowFloats + 2] = std::bit_cast<float>(rs[i].first);
      t.cost += double{rs[i].second} * rs[i].second;
    }
    return t;
  };
  tracker::Evaluation a, b;
  // ICP: row 1 is a pair only in a (it left), row 2 only in b (it entered).
  a.terms.push_back(positional({{1, true}, {3, true}, {5, false}}));
  b.terms.push_back(positional({{0.5f, true}, {0, false}, {4, true}}));
  // Morph: samples 2 (both), 7 (a only), 9 (b only), two rows each.
  a.terms.push_back(by_sample({{2, 1}, {2, 1}, {7, 2}, {7, 2}}));
  b.terms.push_back(by_sample({{2, 0.5f}, {2, 0.5f}, {9, 3}, {9, 3}}));
  // Render: no keys, whole.
  tracker::TermEvaluation ra, rb;
  ra.key = rb.key = tracker::TermEvaluation::RowKey::none;
  ra.cost = 0.25;
  rb.cost = 0.5;
  a.terms.push_back(ra);
  b.terms.push_back(rb);
  a.regulariser_cost = 0.1;
  b.regulariser_cost = 0.2;
  a.regularisers_after = b.regularisers_after = 2;
  const auto [ca, cb] = tracker::same_pair_costs(a, b);
  CHECK(ca == Approx(1.0 + 2.0 + 0.25 + 0.1));  // ICP row 0, morph sample 2, render, regs
  CHECK(cb == Approx(0.25 + 0.5 + 0.5 + 0.2));
  // The whole costs would say the opposite: b's entering pairs make it look worse.
  CHECK(b.total() > a.total());
  CHECK(cb < ca);
}

TEST_CASE("solver: unit rotations: a rotation step is judged by what it does to the data",
          "[solver]") {
  // Eight points rotated 20 degrees about z by the global transform (rows on block 0 only).
  // The rotation term's linear model misses the |dq|^2 a rotation step adds to |q|; with the
  // trial's quaternions scaled to unit length (the warp's rotation unchanged) that growth is
  // gone: no rejected trial is one that lowered the data cost, and the fit converges. Without
  // it the same steps are rejected for the rotation term alone.
  const auto g = small_graph();
  std::vector<glm::dvec3> points, targets;
  const double a = 20.0 * 3.14159265358979 / 180.0;
  const glm::dvec4 truth(0, 0, std::sin(a / 2), std::cos(a / 2));
  for (int i = 0; i < 8; ++i) {
    const glm::dvec3 p(0.02 * std::cos(i), 0.02 * std::sin(1.7 * i), 0.1 + 0.01 * (i % 3));
    points.push_back(p);
    targets.push_back(tracker::rotate(truth, p));
  }
  struct Run {
    tracker::SolveOutcome out;
    std::uint32_t evaluations = 0;
  };
  auto run = [&](bool unit) {
    tracker::SolverParams sp;
    sp.optimiser = tracker::SolverParams::Optimiser::lm;  // its accept test is what is shown
    sp.unit_rotations = unit;
    sp.rot_weight = 10.0;
    sp.min_correspondences = 0;
    Run r;
    auto evaluate = [&](const tracker::DeformationParams& x) {
      ++r.evaluations;
      tracker::TermEvaluation t;
      t.row_count = static_cast<std::uint32_t>(3 * points.size());
      t.rows.assign(std::size_t{t.row_count} * tracker::kIcpRowFloats, 0.0f);
      const glm::dvec4 q(x.x[0], x.x[1], x.x[2], x.x[3]);
      for (std::size_t i = 0; i < points.size(); ++i) {
        const glm::dvec3 res = tracker::rotate(q, points[i]) - targets[i];
        glm::dvec3 J[4];
        tracker::rotate_jacobian(q, points[i], J);
        for (int c = 0; c < 3; ++c) {
          float* row = &t.rows[(3 * i + c) * tracker::kIcpRowFloats];
          row[0] = static_cast<float>(res[c]);
          row[1] = 1.0f;
          for (int k = 0; k < 4; ++k) row[8 + k] = static_cast<float>(J[k][c]);
          t.cost += res[c] * res[c];
        }
      }
      t.count = t.row_count;
      tracker::Evaluation e;
      e.terms.push_back(std::move(t));
      e.regulariser_cost = tracker::regulariser_cost(g, x, sp);
      return e;
    };
    r.out = tracker::solve_deformation(g, sp, evaluate);
    return r;
  };
  const Run unit = run(true), plain = run(false);
  // Rejected trials that lowered the data cost by more than rounding (once converged, trials
  // differ by 1e-30).
  auto rejected_with_better_data = [](const Run& r) {
    int n = 0;
    for (const auto& t : r.out.trials)
      if (!t.accepted && t.trial_term_costs.at(0) < t.term_costs.at(0) - 1e-9 * r.out.cost_before)
        ++n;
    return n;
  };
  INFO("evaluations: unit " << unit.evaluations << ", plain " << plain.evaluations);
  CHECK(unit.out.at_solution.terms[0].cost < 1e-12 * unit.out.cost_before);
  CHECK(rejected_with_better_data(unit) == 0);
  // Without: every trial lowers the data cost and is rejected for the rotation term's growth,
  // and the frame ends where it began.
  CHECK(rejected_with_better_data(plain) >= 5);
  CHECK(plain.out.at_solution.terms[0].cost > 0.5 * plain.out.cost_before);
  const double* q = unit.out.x.x.data();
  CHECK(std::abs(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3] - 1.0) < 1e-12);
  // The fitted rotation is the true one (up to the sign of q).
  CHECK(std::abs(std::abs(q[2] * truth.z + q[3] * truth.w) - 1.0) < 1e-6);
}

namespace {

using test::grid_graph;
using test::random_solver_rows;

}  // namespace

TEST_CASE("normal equations: rows added on two threads sum as the rows one at a time", "[solver]") {
  // add_rows sums rows grouped by their nodes and shares the blocks between two threads by
  // block row. The system is the one add_residual builds row by row (repeated ids merged,
  // invalid rows skipped) up to rounding, and bit for bit the same over one span of rows or
  // several, whichever split the last build chose, and on every run.
  constexpr std::uint32_t kNodes = 30, kRows = 3 * tracker::NormalEquations::kParallelRows;
  const auto rows = random_solver_rows(kRows, kNodes, 11);
  tracker::NormalEquations threaded(kNodes + 1), single(kNodes + 1), split(kNodes + 1);
  threaded.add_rows(rows, kRows);
  for (std::uint32_t i = 0; i < kRows; ++i) {
    const float* r = &rows[std::size_t{i} * tracker::kIcpRowFloats];
    if (r[1] == 0.0f) continue;
    std::uint32_t blocks[5] = {0};
    std::vector<double> jac(5 * kBlock);
    for (int c = 0; c < kBlock; ++c) jac[static_cast<std::size_t>(c)] = r[8 + c];
    for (int k = 0; k < 4; ++k) {
      blocks[1 + k] = 1 + std::bit_cast<std::uint32_t>(r[4 + k]);
      for (int c = 0; c < kBlock; ++c)
        jac[static_cast<std::size_t>((1 + k) * kBlock + c)] = r[16 + 8 * k + c];
    }
    single.add_residual(r[0], blocks, jac);
  }
  // Three spans, in a second build: the first build's work moved the split.
  split.add_rows(rows, kRows);
  split.clear();
  const std::span<const float> all(rows);
  const std::uint32_t a = 1000, b = 5000;
  const tracker::NormalEquations::Rows parts[] = {
      {all.first(std::size_t{a} * tracker::kIcpRowFloats), a},
      {all.subspan(std::size_t{a} * tracker::kIcpRowFloats), b - a},
      {all.subspan(std::size_t{b} * tracker::kIcpRowFloats), kRows - b}};
  split.add_rows(parts);
  const auto& g = single.gradient();
  double scale = 0;
  for (double v : g) scale = std::max(scale, std::abs(v));
  REQUIRE(scale > 1);
  const auto& gt = threaded.gradient();
  for (std::size_t i = 0; i < g.size(); ++i) CHECK(std::abs(gt[i] - g[i]) < 1e-12 * scale);
  CHECK(split.gradient() == gt);  // bit for bit
  tracker::NormalEquations again(kNodes + 1);
  again.add_rows(rows, kRows);
  CHECK(again.gradient() == gt);
  // The same matrix: the same damped step (CG to a tight tolerance), bit for bit among the
  // add_rows systems.
  std::vector<double> dt, ds, dp;
  for (auto* ne : {&threaded, &single, &split}) ne->set_cg(1e-12, 2000);
  REQUIRE(threaded.solve(1e-2, dt));
  REQUIRE(single.solve(1e-2, ds));
  REQUIRE(split.solve(1e-2, dp));
  double step = 0;
  for (double v : ds) step = std::max(step, std::abs(v));
  REQUIRE(step > 0);
  for (std::size_t i = 0; i < ds.size(); ++i) CHECK(std::abs(dt[i] - ds[i]) < 1e-8 * step);
  CHECK(dp == dt);

  // A row naming a node the system does not have is an error, not a write out of bounds.
  auto bad = rows;
  bad[std::size_t{5} * tracker::kIcpRowFloats + 6] = std::bit_cast<float>(kNodes + 3);
  tracker::NormalEquations other(kNodes + 1);
  CHECK_THROWS_AS(other.add_rows(bad, kRows), std::out_of_range);
}

TEST_CASE("normal equations: add_terms is the regularisers, then the rows", "[solver]") {
  // add_terms runs the regularisers on the second thread while the first groups the rows: the
  // system must be that of add_regularisers, then add_rows, bit for bit, with its cost.
  const auto graph = grid_graph(10, 0.005f);
  const tracker::SolverParams weights;
  const auto params = perturbed(graph.size(), 3);
  const std::uint32_t kRows = 3 * tracker::NormalEquations::kParallelRows;
  const auto rows = random_solver_rows(kRows, static_cast<std::uint32_t>(graph.size()), 5);
  tracker::NormalEquations both(graph.size() + 1), apart(graph.size() + 1);
  const tracker::NormalEquations::Rows all{rows, kRows};
  const double cost = both.add_terms(std::span(&all, 1), graph, params, weights);
  const double expected = apart.add_regularisers(graph, params, weights);
  apart.add_rows(rows, kRows);
  CHECK(cost == expected);
  CHECK(cost > 0);
  CHECK(both.gradient() == apart.gradient());
  std::vector<double> da, db;
  REQUIRE(both.solve(1e-2, da));
  REQUIRE(apart.solve(1e-2, db));
  CHECK(da == db);
  CHECK(both.last_iterations() > 0);
}

TEST_CASE("normal equations: CG on two threads solves the step CG on one does", "[solver]") {
  // A system past kParallelBlocks blocks: the product's chunks are summed on two threads, into
  // vectors of their own added in a fixed order, so the step is one thread's bit for bit.
  const auto graph = grid_graph(20, 0.005f);
  const tracker::SolverParams weights;
  const auto params = perturbed(graph.size(), 9);
  const auto rows = random_solver_rows(6000, static_cast<std::uint32_t>(graph.size()), 17);
  const tracker::NormalEquations::Rows all{rows, 6000};
  tracker::NormalEquations two(graph.size() + 1), one(graph.size() + 1);
  one.set_parallel(false);
  for (auto* ne : {&two, &one}) {
    ne->add_terms(std::span(&all, 1), graph, params, weights);
    ne->set_coarse_space(tracker::coarse_space(graph, 4 * graph.mean_edge_length()));
    ne->set_cg(1e-10, 2000);
  }
  std::vector<double> d2, d1, again;
  REQUIRE(two.solve(1e-3, d2));
  REQUIRE(one.solve(1e-3, d1));
  REQUIRE(two.solve(1e-3, again));
  CHECK(again == d2);  // bit for bit on every run
  CHECK(two.gradient() == one.gradient());
  CHECK(d2 == d1);
  CHECK(two.last_iterations() == one.last_iterations());
  CHECK(two.last_iterations() > 10);  // (that the steps solve their systems: the tests below)
}

TEST_CASE("normal equations: two-level CG solves the same step in a third of the iterations",
          "[solver]") {
  // A 20 x 20 grid held by ARAP and the rotation term, with data rows on every node: the shape
  // of a tracker's system. Jacobi-preconditioned CG is slow on the graph Laplacian's smooth
  // modes; the coarse space (rigid groups of nodes, plus T_g) removes them.
  const auto graph = grid_graph(20, 0.005f);
  tracker::SolverParams weights;
  const auto params = perturbed(graph.size(), 7);
  // Point-to-plane-like rows: the normal (0, 0, 1) on the translations, weak on the rotations.
  auto rows = random_solver_rows(2000, static_cast<std::uint32_t>(graph.size()), 13);
  for (std::size_t i = 0; i < 2000; ++i) {
    float* r = &rows[i * tracker::kIcpRowFloats];
    for (int k = 0; k < 5; ++k) {
      float* seg = k == 0 ? r + 8 : r + 16 + 8 * (k - 1);
      for (int c = 0; c < 4; ++c) seg[c] *= 0.002f;
      seg[4] = seg[5] = 0.0f;
      seg[6] = 0.25f;
    }
  }
  auto build = [&](tracker::NormalEquations& ne) {
    ne.add_rows(rows, 2000);
    ne.add_regularisers(graph, params, weights);
    ne.set_cg(1e-8, 2000);
  };
  tracker::NormalEquations jacobi(graph.size() + 1), two_level(graph.size() + 1);
  build(jacobi);
  build(two_level);
  const auto space = tracker::coarse_space(graph, 4 * graph.mean_edge_length());
  CHECK(space.count > 10);  // T_g and the groups
  CHECK(space.count < graph.size() / 8);
  two_level.set_coarse_space(space);
  std::vector<double> dj, dt;
  REQUIRE(jacobi.solve(1e-3, dj));
  REQUIRE(two_level.solve(1e-3, dt));
  INFO("CG iterations: Jacobi " << jacobi.last_iterations() << ", two-level "
                                << two_level.last_iterations());
  CHECK(two_level.last_iterations() < jacobi.last_iterations() / 3);  // 51 of 182
  double step = 0;
  for (double v : dj) step = std::max(step, std::abs(v));
  REQUIRE(step > 0);
  for (std::size_t i = 0; i < dj.size(); ++i) CHECK(std::abs(dj[i] - dt[i]) < 1e-5 * step);
  // A large graph gets larger cubes: the dense coarse matrix stays small.
  const auto big = grid_graph(80, 0.005f);
  const auto capped = tracker::coarse_space(big, 6 * big.mean_edge_length());
  CHECK(capped.count <= tracker::kMaxCoarseGroups + 1);
  CHECK(capped.count > tracker::kMaxCoarseGroups / 4);
  // A coarse space that does not fit the system (another graph) is ignored, not read.
  tracker::NormalEquations other(5);
  other.add_residual(1.0, std::vector<std::uint32_t>{0, 4}, std::vector<double>(2 * kBlock, 1.0));
  other.set_coarse_space(space);
  std::vector<double> d;
  CHECK(other.solve(1e-3, d));
}

TEST_CASE("coarse space: nodes flung far apart or not finite still give at most 64 groups",
          "[solver]") {
  auto graph = grid_graph(10, 0.005f);
  const double cell = 6 * graph.mean_edge_length();
  const auto plain = tracker::coarse_space(graph, cell);
  const float nan = std::numeric_limits<float>::quiet_NaN();
  graph.positions[3] = glm::vec3(3e7f, -2e7f, 1e4f);  // a diverged solve's nodes
  graph.positions[7] = glm::vec3(nan, 0.0f, 0.1f);
  const auto flung = tracker::coarse_space(graph, cell);
  CHECK(flung.count <= tracker::kMaxCoarseGroups + 1);
  CHECK(flung.count >= 2);
  REQUIRE(flung.aggregate.size() == graph.size() + 1);
  for (const auto a : flung.aggregate) CHECK(a < flung.count);
  CHECK(plain.count > 2);  // the unperturbed grid has several groups
}

TEST_CASE("solver: a warm start repeats a share of the last frame's step", "[solver]") {
  // The last frame: T_g and node 0 rotated 20 degrees about z and moved; node 1 unmoved. The
  // graph has gained a node since.
  auto last = tracker::DeformationParams::identity(2);
  const double half = 0.5 * 20.0 * 3.14159265358979 / 180.0;
  for (std::size_t b : {std::size_t{0}, std::size_t{1}}) {
    double* v = &last.x[b * kBlock];
    v[2] = -std::sin(half);  // the sign of q does not matter
    v[3] = -std::cos(half);
    v[4] = 0.002;
    v[6] = -0.001;
  }
  const auto same = tracker::warm_start(last, 3, 1.0);
  REQUIRE(same.nodes() == 3);
  for (std::size_t b : {std::size_t{0}, std::size_t{1}}) {
    const double* v = &same.x[b * kBlock];
    CHECK(v[2] == Approx(std::sin(half)));
    CHECK(v[3] == Approx(std::cos(half)));
    CHECK(v[4] == Approx(0.002));
    CHECK(v[6] == Approx(-0.001));
  }
  const auto halfway = tracker::warm_start(last, 3, 0.5);
  const double* v = &halfway.x[kBlock];
  CHECK(v[2] == Approx(std::sin(0.5 * half)));  // 10 degrees
  CHECK(v[3] == Approx(std::cos(0.5 * half)));
  CHECK(v[4] == Approx(0.001));
  const auto id = tracker::DeformationParams::identity(3);
  for (std::size_t b : {std::size_t{2}, std::size_t{3}})  // unmoved, and the new node
    for (int a = 0; a < kBlock; ++a)
      CHECK(halfway.x[b * kBlock + a] == Approx(id.x[b * kBlock + a]).margin(1e-15));
  CHECK(tracker::warm_start(last, 3, 0.0).x == id.x);
}
