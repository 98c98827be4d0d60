// Splat geometry shared by the splat kernels; mirrored by tracker/src/splat_reference.cpp.
#ifndef SEMSUPER_SPLAT_GLSL
#define SEMSUPER_SPLAT_GLSL

vec3 view_point(vec4 r0, vec4 r1, vec4 r2, vec3 x) {
  return vec3(dot(r0.xyz, x) + r0.w, dot(r1.xyz, x) + r1.w, dot(r2.xyz, x) + r2.w);
}
vec3 view_direction(vec4 r0, vec4 r1, vec4 r2, vec3 n) {
  return vec3(dot(r0.xyz, n), dot(r1.xyz, n), dot(r2.xyz, n));
}

// A disc covers at least the pixel its centre falls in: its radius is at least 0.75 px at its
// depth (a pixel's half diagonal is 0.71 px), so dense surfel maps render without holes.
float splat_radius(vec4 K, float radius, float z) {
  return max(radius, 0.75 * z / min(K.x, K.y));
}

// How far (pixels) from its centre's projection a disc (centre c in the camera frame, radius r)
// can project. A disc point p = c + e, |e| <= r, projects at an offset f (e.xy - t e.z) / p.z
// with t = c.xy / c.z, and |e.xy - t e.z| <= r sqrt(1 + |t|^2), p.z >= c.z - r.
float splat_reach(vec4 K, vec3 c, float r, float near_m) {
  const vec2 t = c.xy / c.z;
  return max(K.x, K.y) * r * sqrt(1.0 + dot(t, t)) / max(c.z - r, near_m);
}

// Depth at pixel `pix` of the disc (centre c, unit normal n, radius r, camera frame): the pixel
// ray meets the disc's plane at z; false when it misses the disc or sees it edge-on.
bool disc_depth(vec4 K, vec2 pix, vec3 c, vec3 n, float r, out float z) {
  const vec3 d = vec3((pix.x - K.z) / K.x, (pix.y - K.w) / K.y, 1.0);
  const float nd = dot(n, d);
  z = 0.0;
  if (abs(nd) < 1e-4) return false;
  z = dot(n, c) / nd;
  if (!(z > 0.0)) return false;
  const vec3 e = z * d - c;
  return dot(e, e) <= r * r;
}

#endif
