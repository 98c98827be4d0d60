// Writes one solver row (the 48-float layout of icp_terms.comp) for a residual r whose
// derivative with respect to the warped point p~ is `a` (r = a . p~ + const, to first order):
// chain rule through T_g and the 4 nodes' R_k (x - g_k) + g_k + b_k (eqs. 1-2).
// Before including, declare `vec4 rows[]` (the row buffer, ROW4 vec4s a row: lavapipe's cost is
// per store, so 12 vec4 stores rather than 48 float ones) and `EdNode nodes[]`; include warp.glsl.
#ifndef SEMSUPER_JACOBIAN_ROWS_GLSL
#define SEMSUPER_JACOBIAN_ROWS_GLSL

const uint ROW4 = 12;

// row: the row's index; tag: float [2] (morph_terms' sample index, else 0); x: surfel position
// before the warp; y: after the node blend, before T_g. Every slot is written, the unused ones
// zero: compact rows (morph_terms) land in memory no one cleared, and a row must not depend on
// what was there before (it made the morph test fail at random).
void write_row(uint row, float r, float tag, vec3 a, vec4 global_q, vec3 x, vec3 y, uvec4 ids,
               vec4 w) {
  const uint base = row * ROW4;
  vec3 J[4];
  quat_rotate_jacobian(global_q, y, J);
  rows[base + 0] = vec4(r, 1.0, tag, 0.0);
  rows[base + 1] = uintBitsToFloat(ids);
  rows[base + 2] = vec4(dot(a, J[0]), dot(a, J[1]), dot(a, J[2]), dot(a, J[3]));
  rows[base + 3] = vec4(a, 0.0);
  // d r / d y = a^T R_g: rotate a by the inverse global rotation.
  const vec3 m = quat_rotate(vec4(-global_q.xyz, global_q.w), a);
  [[unroll]] for (int k = 0; k < 4; ++k) {
    const EdNode nd = nodes[ids[k]];
    quat_rotate_jacobian(nd.q, x - nd.g.xyz, J);
    const uint o = base + 4 + 2 * uint(k);
    rows[o] = w[k] * vec4(dot(m, J[0]), dot(m, J[1]), dot(m, J[2]), dot(m, J[3]));
    rows[o + 1] = vec4(w[k] * m, 0.0);
  }
}

// A row no term uses: only the flag (float [1]) is read, so only the first vec4 is written.
void invalid_row(uint row) { rows[row * ROW4] = vec4(0.0); }

// A row of zeros (render_rows: its rows are scaled as a whole on the host).
void clear_row(uint row) {
  for (uint k = 0; k < ROW4; ++k) rows[row * ROW4 + k] = vec4(0.0);
}

#endif
