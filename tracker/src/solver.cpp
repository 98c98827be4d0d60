// The optimisers over the terms and regularisers: Gauss-Newton, Levenberg-Marquardt, Adam.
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
}  // namespace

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
  ne.set_linear_solver(sp.linear);
  if (sp.coarse_cell_edges > 0 && sp.linear == SolverParams::Linear::cg_two_level)
    ne.set_coarse_space(coarse_space(graph, sp.coarse_cell_edges * graph.mean_edge_length()));
  double mu = sp.initial_damping, nu = 2.0;
  const bool gain = sp.damping == SolverParams::Damping::gain;
  auto reject = [&] {
    mu *= gain ? nu : sp.damping_factor;
    if (gain) nu *= 2.0;
  };
  std::vector<double> delta;
  Adam adam(x.x.size());
  const std::uint32_t steps = sp.gn_iterations > 0 ? sp.gn_iterations : kGaussNewtonSteps;
  const std::uint32_t iterations =
      sp.optimiser == SolverParams::Optimiser::gauss_newton ? steps : sp.max_iterations;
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
      if (it >= steps) break;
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
