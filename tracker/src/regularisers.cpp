// The embedded deformation graph's regularisers (ARAP, face, rotation): residuals, Jacobians, cost.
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

enum Regulariser : int { kArap = 0, kFace = 1, kRotation = 2 };

// Visits every ARAP direction (node j's rotated edge to k): f(j, k, s_e, r, J), r the unweighted
// residual (3), J its Jacobian in q_j (4 columns of 3; filled only with Jacobians).
template <bool Jacobians, class F>
void for_each_arap(const EdGraph& g, const DeformationParams& p, double s_arap, F&& f) {
  if (!(s_arap > 0)) return;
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
      if constexpr (Jacobians) rotate_jacobian(qj, d, J);
      f(j, k, s_e, r, J);
    }
  }
}

// Visits every regulariser residual: f(kind, r, blocks, jacobian segments of 7 per block);
// without ARAP's where `arap` is false (the caller visits them by for_each_arap).
template <bool Jacobians = true, class F>
void for_each_regulariser(const EdGraph& g, const DeformationParams& p, const SolverParams& w,
                          F&& f, bool arap = true) {
  const double s_arap = std::sqrt(w.arap_weight), s_face = std::sqrt(w.face_weight),
               s_rot = std::sqrt(w.rot_weight);
  double jac[3 * kBlock];
  if (arap)
    for_each_arap<Jacobians>(
        g, p, s_arap,
        [&](std::uint32_t j, std::uint32_t k, double s_e, const dvec3& r, const dvec3* J) {
          const std::uint32_t blocks[2] = {1 + j, 1 + k};
          for (int c = 0; c < 3; ++c) {
            if constexpr (Jacobians) {
              std::fill(jac, jac + 2 * kBlock, 0.0);
              for (int a = 0; a < 4; ++a) jac[a] = s_e * J[a][c];
              jac[4 + c] = s_e;
              jac[kBlock + 4 + c] = -s_e;
            }
            f(kArap, s_e * r[c], std::span<const std::uint32_t>(blocks, 2),
              std::span<const double>(jac, 2 * kBlock));
          }
        });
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
      f(kFace, scale * (0.5 * len - a0), std::span<const std::uint32_t>(blocks, 3),
        std::span<const double>(jac, 3 * kBlock));
    }
  if (s_rot > 0)
    for (std::size_t b = 0; b < p.x.size() / kBlock; ++b) {  // the global quaternion too
      const dvec4 q = q_of(p, b);
      std::fill(jac, jac + kBlock, 0.0);
      for (int a = 0; a < 4; ++a) jac[a] = -2.0 * s_rot * q[a];
      const std::uint32_t blocks[1] = {static_cast<std::uint32_t>(b)};
      f(kRotation, s_rot * (1.0 - glm::dot(q, q)), std::span<const std::uint32_t>(blocks, 1),
        std::span<const double>(jac, kBlock));
    }
}
}  // namespace

double NormalEquations::add_regularisers(const EdGraph& graph, const DeformationParams& params,
                                         const SolverParams& w) {
  assembled_ = false;
  double cost = 0;
  // ARAP by direction: its three residuals meet the same three blocks, and only q_j and the
  // translations, so their products are summed here, sparse, instead of as three dense rows
  // (ARAP is ~90 % of the regularisers' residuals). The cost is summed in residual order.
  for_each_arap<true>(
      graph, params, std::sqrt(w.arap_weight),
      [&](std::uint32_t j, std::uint32_t k, double s, const dvec3& r, const dvec3* J) {
        const std::uint32_t bj = 1 + j, bk = 1 + k;
        const double s2 = s * s;
        double* gj = &g_[std::size_t{bj} * kBlock];
        double* gk = &g_[std::size_t{bk} * kBlock];
        double* Bjj = block(bj, bj);
        for (int c = 0; c < 3; ++c) {
          const double rho = s * r[c];
          cost += rho * rho;
          for (int a = 0; a < 4; ++a) gj[a] += s * J[a][c] * rho;
          gj[4 + c] += s * rho;
          gk[4 + c] -= s * rho;
        }
        for (int a = 0; a < 4; ++a) {
          for (int b = 0; b < 4; ++b)
            Bjj[a * 8 + b] += s2 * (J[a][0] * J[b][0] + J[a][1] * J[b][1] + J[a][2] * J[b][2]);
          for (int c = 0; c < 3; ++c) {
            Bjj[a * 8 + 4 + c] += s2 * J[a][c];
            Bjj[(4 + c) * 8 + a] += s2 * J[a][c];
          }
        }
        for (int c = 0; c < 3; ++c) Bjj[(4 + c) * 8 + 4 + c] += s2;
        double* Bkk = block(bk, bk);  // (block() may move the blocks: Bjj is not used again)
        for (int c = 0; c < 3; ++c) Bkk[(4 + c) * 8 + 4 + c] += s2;
        // (j, k) stored as (min, max): q_j's rows against k's translations, or their transpose.
        double* Bjk = bj < bk ? block(bj, bk) : block(bk, bj);
        for (int c = 0; c < 3; ++c) {
          for (int a = 0; a < 4; ++a)
            Bjk[bj < bk ? a * 8 + 4 + c : (4 + c) * 8 + a] -= s2 * J[a][c];
          Bjk[(4 + c) * 8 + 4 + c] -= s2;
        }
      });
  for_each_regulariser(
      graph, params, w,
      [&](int, double r, std::span<const std::uint32_t> b, std::span<const double> j) {
        cost += r * r;
        add_residual(r, b, j);
      },
      false);
  return cost;
}

RegulariserCosts regulariser_costs(const EdGraph& graph, const DeformationParams& params,
                                   const SolverParams& w) {
  RegulariserCosts c;
  c.parts = {{{"arap", 0, 0, w.arap_weight > 0},
              {"face", 0, 0, w.face_weight > 0},
              {"rotation", 0, 0, w.rot_weight > 0}}};
  for_each_regulariser<false>(graph, params, w, [&](int kind, double r, auto, auto) {
    c.total += r * r;  // one sum in residual order, as the normal equations' cost
    c.parts[static_cast<std::size_t>(kind)].cost += r * r;
    ++c.parts[static_cast<std::size_t>(kind)].count;
  });
  return c;
}

double regulariser_cost(const EdGraph& graph, const DeformationParams& params,
                        const SolverParams& w) {
  return regulariser_costs(graph, params, w).total;
}

}  // namespace semsuper::tracker
