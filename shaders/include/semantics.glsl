// Semantic scores (REFERENCE.md sections 2 and 4): up to 8 classes as 2 groups of vec4, the
// Jensen-Shannon divergence (natural log, in [0, ln 2]), labels, and the packed pixel
// coordinates the jump flood passes around. CPU reference: tracker/src/semantic_reference.cpp.
#ifndef SEMSUPER_SEMANTICS_GLSL
#define SEMSUPER_SEMANTICS_GLSL

const uint MAX_CLASS_GROUPS = 2;
const uint NO_SEED = 0xffffffffu;

float kl_to_mean(vec4 p, vec4 m) {
  // p log(p / m) with 0 log 0 = 0 (p = 0 gives 0 * finite).
  const vec4 t = p * log(max(p, vec4(1e-20)) / max(m, vec4(1e-20)));
  return t.x + t.y + t.z + t.w;
}

float jsd(vec4 a[MAX_CLASS_GROUPS], vec4 b[MAX_CLASS_GROUPS], uint groups) {
  float s = 0.0;
  for (uint g = 0; g < groups; ++g) {
    const vec4 m = 0.5 * (a[g] + b[g]);
    s += kl_to_mean(a[g], m) + kl_to_mean(b[g], m);
  }
  return max(0.5 * s, 0.0);
}

// The first class with the highest score.
uint argmax_class(vec4 s[MAX_CLASS_GROUPS], uint groups) {
  uint best = 0;
  float best_score = s[0].x;
  for (uint g = 0; g < groups; ++g)
    for (uint c = 0; c < 4; ++c)
      if (s[g][c] > best_score) {
        best_score = s[g][c];
        best = 4 * g + c;
      }
  return best;
}

uint pack_pixel(ivec2 p) { return uint(p.x) | (uint(p.y) << 16); }
ivec2 unpack_pixel(uint s) { return ivec2(int(s & 0xffffu), int(s >> 16)); }

#endif
