// The damped step: the normal equations assembled once per build, damped per solve, and
// solved by the LinearSolver the parameters chose (linear_solver.h).
#include "semsuper/tracker/solver.h"

#include <algorithm>
#include <vector>

#include "linear_solver.h"
#include "normal_equations_detail.h"

namespace semsuper::tracker {

bool NormalEquations::solve(double mu, std::vector<double>& delta) {
  const std::size_t n = blocks_ * kBlock;
  constexpr std::size_t kRow = BlockMatrix::kRow, kStored = BlockMatrix::kBlockStride;
  if (!solver_) {
    LinearSolverOptions o;
    o.kind = linear_;
    o.cg_tolerance = cg_tolerance_;
    o.cg_max_iterations = cg_max_iterations_;
    o.parallel = parallel_;
    o.coarse = coarse_;
    solver_ = make_linear_solver(o);
    assembled_ = false;
  }
  if (!assembled_) {
    // The blocks the solve uses (those of fixed blocks dropped), copied contiguously with the
    // diagonal of the diagonal blocks moved into diag_ (the damping changes only that).
    auto fixed = [&](std::uint32_t b) {
      return std::find(fixed_.begin(), fixed_.end(), b) != fixed_.end();
    };
    diag_.assign(n, 0.0);
    a_->pairs.clear();
    // In (a, b) order: CG's product then walks x and y forward.
    using Stored = Assembled::Stored;
    std::vector<Stored>& stored = a_->stored;  // kept across builds, as the values
    stored.clear();
    for (const Part& part : parts_)
      for (std::size_t k = 0; k < part.keys.size(); ++k)
        if (!fixed(part.keys[k].first) && !fixed(part.keys[k].second))
          stored.push_back({part.keys[k], &part.data[k * kStoredBlock]});
    std::sort(stored.begin(), stored.end(),
              [](const Stored& x, const Stored& y) { return x.key < y.key; });
    a_->values.resize(stored.size() * kStored);  // every value copied below
    for (std::size_t k = 0; k < stored.size(); ++k) {
      const auto [a, b] = stored[k].key;
      a_->pairs.push_back(stored[k].key);
      double* B = &a_->values[k * kStored];
      std::copy_n(stored[k].values, kStored, B);  // the same padded layout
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
    solver_->set_matrix({blocks_, a_->pairs, a_->values, a_->diagonal});
    assembled_ = true;
  }
  // Marquardt damping, with a floor so parameters no term sees stay put.
  std::vector<double> d(n), rhs(n);
  for (std::size_t i = 0; i < n; ++i) {
    d[i] = diag_[i] + mu * std::max(diag_[i], 1e-6) + 1e-12;
    rhs[i] = -g_[i];
  }
  for (const std::uint32_t b : fixed_)
    for (int c = 0; c < kBlock; ++c) rhs[b * kBlock + c] = 0.0;
  delta.assign(n, 0.0);
  const bool ok = solver_->solve(d, rhs, delta);
  last_iterations_ = solver_->iterations();
  return ok;
}

void NormalEquations::set_linear_solver(SolverParams::Linear kind) {
  linear_ = kind;
  solver_.reset();
}

void NormalEquations::set_cg(double tolerance, std::uint32_t max_iterations) {
  cg_tolerance_ = tolerance;
  cg_max_iterations_ = max_iterations;
  solver_.reset();
}

void NormalEquations::set_parallel(bool on) {
  parallel_ = on;
  solver_.reset();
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

}  // namespace semsuper::tracker
