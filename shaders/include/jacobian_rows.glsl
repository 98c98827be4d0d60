// Writes one solver row (the 48-float layout of icp_terms.comp) for a residual r whose
// derivative with respect to the warped point p~ is `a` (r = a . p~ + const, to first order):
// chain rule through T_g and the 4 nodes' R_k (x - g_k) + g_k + b_k (eqs. 1-2).
// Before including, declare `float rows[]` (the row buffer) and `EdNode nodes[]`; include warp.glsl.
#ifndef SEMSUPER_JACOBIAN_ROWS_GLSL
#define SEMSUPER_JACOBIAN_ROWS_GLSL

const uint ROW = 48;

// x: surfel position before the warp; y: after the node blend, before T_g.
void write_row(uint base, float r, vec3 a, vec4 global_q, vec3 x, vec3 y, uvec4 ids, vec4 w) {
  rows[base + 0] = r;
  rows[base + 1] = 1.0;
  // The unused slots too: compact rows (morph_terms) land in memory no one cleared, and a row
  // must not depend on what was there before (it made the morph test fail at random).
  rows[base + 2] = 0.0;
  rows[base + 3] = 0.0;
  rows[base + 15] = 0.0;
  for (uint k = 0; k < 4; ++k) rows[base + 23 + 8 * k] = 0.0;
  for (int k = 0; k < 4; ++k) rows[base + 4 + k] = uintBitsToFloat(ids[k]);
  vec3 J[4];
  quat_rotate_jacobian(global_q, y, J);
  [[unroll]] for (int c = 0; c < 4; ++c) rows[base + 8 + c] = dot(a, J[c]);
  [[unroll]] for (int c = 0; c < 3; ++c) rows[base + 12 + c] = a[c];
  // d r / d y = a^T R_g: rotate a by the inverse global rotation.
  const vec3 m = quat_rotate(vec4(-global_q.xyz, global_q.w), a);
  [[unroll]] for (int k = 0; k < 4; ++k) {
    const EdNode nd = nodes[ids[k]];
    quat_rotate_jacobian(nd.q, x - nd.g.xyz, J);
    const uint o = base + 16 + 8 * uint(k);
    [[unroll]] for (int c = 0; c < 4; ++c) rows[o + c] = w[k] * dot(m, J[c]);
    [[unroll]] for (int c = 0; c < 3; ++c) rows[o + 4 + c] = w[k] * m[c];
  }
}

void clear_row(uint base) {
  for (uint k = 0; k < ROW; ++k) rows[base + k] = 0.0;
}

#endif
