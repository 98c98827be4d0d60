// Unit-quaternion rotation and its derivative, shared by the host solver and the CPU references.
// Storage order (x, y, z, w): w is the real part (Hamilton). The rotation used is that of q/|q|.
#pragma once
#include <glm/geometric.hpp>
#include <glm/mat3x3.hpp>
#include <glm/vec3.hpp>
#include <glm/vec4.hpp>

namespace semsuper::tracker {

/// R(q/|q|) x = x + 2w (v x x) + 2 v x (v x x), with (v, w) = q/|q|.
template <class V3, class V4>
V3 rotate(const V4& q, const V3& x) {
  const auto n = glm::length(q);
  const auto u = q / n;
  const V3 v(u.x, u.y, u.z);
  const V3 t = glm::cross(v, x);
  return x + decltype(n)(2) * u.w * t + decltype(n)(2) * glm::cross(v, t);
}

/// d(R(q/|q|) x)/dq as four columns (for q.x, q.y, q.z, q.w).
template <class V3, class V4>
void rotate_jacobian(const V4& q, const V3& x, V3 out[4]) {
  using T = decltype(glm::length(q));
  const T n = glm::length(q);
  const V4 u = q / n;
  const V3 v(u.x, u.y, u.z);
  // With respect to the unit quaternion (v, w):
  //   d/dw = 2 (v x x);  d/dv = -2w [x]_x + 2 (v x^T + (v.x) I - 2 x v^T)
  V3 du[4];
  const T vx = glm::dot(v, x);
  for (int i = 0; i < 3; ++i) {
    V3 e(0);
    e[i] = 1;
    du[i] = T(-2) * u.w * glm::cross(x, e) + T(2) * (v * x[i] + vx * e - T(2) * x * v[i]);
  }
  du[3] = T(2) * glm::cross(v, x);
  // Through the normalisation: d(q/|q|)/dq = (I - u u^T) / |q|.
  for (int j = 0; j < 4; ++j) {
    V3 col(0);
    for (int i = 0; i < 4; ++i) col += du[i] * (((i == j) ? T(1) : T(0)) - u[i] * u[j]) / n;
    out[j] = col;
  }
}

}  // namespace semsuper::tracker
