// Embedded deformation (paper eqs. 1-2, REFERENCE.md section 3) shared by the warp and ICP
// kernels. Quaternions are stored (x, y, z, w), w real; the rotation is that of q / |q|.
// CPU reference: tracker/include/semsuper/tracker/quaternion.h and tracker/src/warp_reference.cpp.
#ifndef SEMSUPER_WARP_GLSL
#define SEMSUPER_WARP_GLSL

#extension GL_EXT_control_flow_attributes : require

struct EdNode {
  vec4 g;  // rest position (xyz)
  vec4 q;  // rotation
  vec4 b;  // translation (xyz)
};

// A node's motion as the rows of [R | g + b - R g] (host-computed from q / |q|, b and g), so
// that R (x - g) + g + b is three dot products.
struct EdAffine {
  vec4 r0;
  vec4 r1;
  vec4 r2;
};

vec3 affine_point(EdAffine a, vec3 x) {
  const vec4 h = vec4(x, 1.0);
  return vec3(dot(a.r0, h), dot(a.r1, h), dot(a.r2, h));
}

vec3 affine_direction(EdAffine a, vec3 n) { return vec3(dot(a.r0.xyz, n), dot(a.r1.xyz, n), dot(a.r2.xyz, n)); }

vec3 quat_rotate(vec4 q, vec3 x) {
  const vec4 u = q * inversesqrt(dot(q, q));
  const vec3 t = cross(u.xyz, x);
  return x + 2.0 * u.w * t + 2.0 * cross(u.xyz, t);
}

// Columns of d(R(q/|q|) x)/dq for q.x, q.y, q.z, q.w.
void quat_rotate_jacobian(vec4 q, vec3 x, out vec3 J[4]) {
  const float n = length(q);
  const vec4 u = q / n;
  const vec3 v = u.xyz;
  const float vx = dot(v, x);
  vec3 du[4];
  [[unroll]] for (int i = 0; i < 3; ++i) {
    vec3 e = vec3(0.0);
    e[i] = 1.0;
    du[i] = -2.0 * u.w * cross(x, e) + 2.0 * (v * x[i] + vx * e - 2.0 * x * v[i]);
  }
  du[3] = 2.0 * cross(v, x);
  [[unroll]] for (int j = 0; j < 4; ++j) {
    vec3 col = vec3(0.0);
    [[unroll]] for (int i = 0; i < 4; ++i) col += du[i] * ((i == j ? 1.0 : 0.0) - u[i] * u[j]) / n;
    J[j] = col;
  }
}

#endif
