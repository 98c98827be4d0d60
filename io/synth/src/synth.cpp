// The synthetic scene: analytic deformation of material points, a small perspective-correct
// triangle rasteriser, procedural textures, and sensor models for depth and segmentation.
// Everything is a pure function of (params, frame), so any frame can be rendered alone.
#include "semsuper/synth/synth.h"

#include <glm/geometric.hpp>
#include <glm/mat3x3.hpp>
#include <glm/vec2.hpp>
#include <glm/vec3.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <numbers>
#include <random>

#include <Eigen/Geometry>

#include "semsuper/io/error.h"
#include "semsuper/io/json_writer.h"
#include "semsuper/tool/kinematics.h"

namespace semsuper::synth {

using glm::vec2;
using glm::vec3;
constexpr float kPi = std::numbers::pi_v<float>;

io::ClassTable scene_classes() {
  return {{{kBackground, "background", {40, 40, 40}, io::ClassRole::background},
           {kUpperTissue, "upper_tissue", {250, 210, 170}, io::ClassRole::tissue},
           {kLowerTissue, "lower_tissue", {190, 40, 50}, io::ClassRole::tissue},
           {kTool, "tool", {80, 120, 255}, io::ClassRole::tool}}};
}

std::string SynthParams::validate() const {
  if (width < 16 || height < 16 || width > 4096 || height > 4096)
    return "width and height must be in 16..4096";
  if (frames < 1 || frames > 100000) return "frames must be in 1..100000";
  if (!(push_amplitude_m >= 0 && push_amplitude_m <= 0.02f))
    return "push amplitude must be in [0, 0.02] m";
  if (!(tug_amplitude_m >= 0 && tug_amplitude_m <= 0.03f))
    return "tug amplitude must be in [0, 0.03] m";
  if (!(period_frames >= 2)) return "period must be at least 2 frames";
  if (!(slide_amplitude_m >= 0 && slide_amplitude_m <= 0.05f))
    return "slide amplitude must be in [0, 0.05] m";
  if (!(slide_jerk >= 0 && slide_jerk <= 1)) return "slide jerk must be in [0, 1]";
  if (!(world_scale >= 0.1f && world_scale <= 100)) return "world scale must be in [0.1, 100]";
  if (!(focal_px_at_640 == 0 || (focal_px_at_640 >= 50 && focal_px_at_640 <= 5000)))
    return "focal length must be 0 (default) or in [50, 5000] px";
  if (!(depth_noise_m >= 0 && depth_noise_m < 0.01f)) return "depth noise must be in [0, 0.01) m";
  if (!(hole_fraction >= 0 && hole_fraction < 0.5f)) return "hole fraction must be in [0, 0.5)";
  if (track_count < 1 || track_count > 1000) return "track count must be in 1..1000";
  if (!(stereo_baseline_m >= 0 && stereo_baseline_m <= 0.05f))
    return "stereo baseline must be in [0, 0.05] m";
  const auto& e = kinematics_error;
  if (!(e.hand_eye_translation_mm >= 0 && e.hand_eye_translation_mm <= 50 &&
        e.hand_eye_rotation_deg >= 0 && e.hand_eye_rotation_deg <= 20 && e.joint_bias_deg >= 0 &&
        e.joint_bias_deg <= 10 && e.drift_mm >= 0 && e.drift_mm <= 50))
    return "kinematics error must be within 50 mm, 20 degrees, 10 degrees bias, 50 mm drift";
  return {};
}

SynthParams preset(const std::string& name, bool noisy) {
  SynthParams p;
  p.preset = name;
  if (name == "tiny") {
    p.width = 160;
    p.height = 120;
    p.frames = 20;
    p.push_amplitude_m = 0.008f;
    p.tug_amplitude_m = 0.012f;
    p.period_frames = 20;
  } else if (name == "lab") {
    p.width = 640;
    p.height = 480;
    p.frames = 150;
    p.push_amplitude_m = 0.006f;
    p.tug_amplitude_m = 0.008f;
    p.period_frames = 60;
  } else if (name == "large-deformation") {
    p.width = 640;
    p.height = 480;
    p.frames = 100;
    p.push_amplitude_m = 0.012f;
    p.tug_amplitude_m = 0.018f;
    p.period_frames = 40;
  } else if (name == "room") {
    // A Kinect-like view of the same layered scene at ten times its size (a cloth over a
    // cushion): 0.9-1.4 m away, noise of a structured-light sensor, and the band sliding.
    p.width = 640;
    p.height = 480;
    p.frames = 60;
    p.push_amplitude_m = 0.006f;
    p.tug_amplitude_m = 0.006f;
    p.period_frames = 40;
    p.slide_amplitude_m = 0.022f;
    p.world_scale = 10.0f;
    p.focal_px_at_640 = 517.0f;
    p.cloth_texture = true;
  } else {
    throw std::invalid_argument("unknown synth preset '" + name +
                                "' (tiny, lab, large-deformation, room)");
  }
  p.segmentation.enabled = noisy;
  return p;
}

std::vector<std::string> preset_names() {
  return {"tiny", "lab", "large-deformation", "room"};
}

// --- Procedural noise -----------------------------------------------------------------------

namespace {

float hash01(int x, int y, std::uint32_t seed) {
  std::uint32_t h = static_cast<std::uint32_t>(x) * 0x8da6b343u ^
                    static_cast<std::uint32_t>(y) * 0xd8163841u ^ seed * 0xcb1ab31fu;
  h ^= h >> 13;
  h *= 0x5bd1e995u;
  h ^= h >> 15;
  return static_cast<float>(h & 0xffffffu) / static_cast<float>(0x1000000);
}

float value_noise(float x, float y, std::uint32_t seed) {
  const float fx = std::floor(x), fy = std::floor(y);
  const int ix = static_cast<int>(fx), iy = static_cast<int>(fy);
  float tx = x - fx, ty = y - fy;
  tx = tx * tx * (3 - 2 * tx);
  ty = ty * ty * (3 - 2 * ty);
  const float a = hash01(ix, iy, seed), b = hash01(ix + 1, iy, seed);
  const float c = hash01(ix, iy + 1, seed), d = hash01(ix + 1, iy + 1, seed);
  return (a + (b - a) * tx) + ((c + (d - c) * tx) - (a + (b - a) * tx)) * ty;
}

float fbm(float x, float y, std::uint32_t seed) {
  float sum = 0, amp = 0.5f, norm = 0;
  for (int o = 0; o < 4; ++o) {
    sum += amp * value_noise(x, y, seed + static_cast<std::uint32_t>(o) * 101u);
    norm += amp;
    x *= 2.03f;
    y *= 2.03f;
    amp *= 0.5f;
  }
  return sum / norm;
}

float smoothstep(float a, float b, float x) {
  const float t = std::clamp((x - a) / (b - a), 0.0f, 1.0f);
  return t * t * (3 - 2 * t);
}

// --- Scene geometry (world = camera frame at t = 0, metres) ---------------------------------

constexpr float kTableZ = 0.14f;
constexpr float kSheetLeft = -0.038f;     // lower sheet's left edge (background beyond)
constexpr float kBandHalfWidth = 0.014f;  // upper band: w in [-W, W]
constexpr float kBandHalfLength = 0.075f;

struct Motion {
  float push = 0;   // 0..1
  float tug = 0;    // 0..1
  float slide = 0;  // 0..1
  glm::mat3 R_cam{1.0f};
  vec3 c_cam{0.0f};
  vec3 tool_offset{0.0f};  // the grasper away from its grasp (tool_leaves), world
};

// The grasper: its tip (between the jaw tips), the shaft's direction from the tip towards the
// camera, and the side the jaws open to. The kinematic chain (tool_model_yaml) reproduces it.
struct Grasper {
  vec3 tip, shaft_dir, side;
};
constexpr float kJawLength = 0.007f;    // along the shaft, tip to jaw base (the wrist)
constexpr float kJawOpening = 0.0012f;  // each jaw tip off the axis
constexpr float kJawRadius = 0.0009f;
constexpr float kShaftLength = 0.12f;
constexpr float kShaftRadius = 0.0025f;
constexpr float kBaseBehindWrist = 0.10f;  // the stage's origin up the shaft from the wrist

}  // namespace

struct SceneGenerator::Impl {
  SynthParams p;
  float fx, fy, cx, cy;
  vec2 band_dir, band_perp, band_centre;
  vec2 grasp_material;  // (s, w) on the band
  vec2 push_centre;
  struct Track {
    std::uint8_t layer;
    vec2 material;
  };
  std::vector<Track> tracks;
  std::vector<float> boundary_distance;

  Motion motion(float t) const {
    Motion m;
    m.push = 0.5f - 0.5f * std::cos(2 * kPi * t / p.period_frames);
    m.tug = 0.5f - 0.5f * std::cos(2 * kPi * t / p.period_frames - kPi / 3);
    if (p.slide_amplitude_m > 0) {
      // Held, a jerk between frames 10 and 11 (a grasper yanking), on to the peak by frame 35,
      // back to rest by the last frame.
      const float end = std::max(36.0f, static_cast<float>(p.frames) - 1);
      const float jerk = p.slide_jerk;
      if (t <= 11)
        m.slide = jerk * smoothstep(10, 11, t) + (1 - jerk) * smoothstep(10, 35, t);
      else if (t <= 35)
        m.slide = jerk + (1 - jerk) * smoothstep(jerk > 0 ? 11.0f : 10.0f, 35, t);
      else
        m.slide = 1 - smoothstep(35, end, t);
    }
    if (p.camera_motion) {
      const float a = 2 * kPi * t / (3 * p.period_frames);
      m.c_cam =
          vec3(0.002f * std::sin(a), 0.0015f * std::sin(0.7f * a), 0.001f * (1 - std::cos(a)));
      const float yaw = 0.015f * std::sin(a);  // about 1 degree
      m.R_cam =
          glm::mat3(std::cos(yaw), 0, -std::sin(yaw), 0, 1, 0, std::sin(yaw), 0, std::cos(yaw));
    }
    if (p.tool_leaves) {
      // Up and to the right, out of the view, and back to the grasp.
      const auto F = static_cast<float>(p.frames);
      const float away = smoothstep(0.40f * F, 0.48f * F, t) - smoothstep(0.56f * F, 0.66f * F, t);
      m.tool_offset = away * vec3(0.075f, -0.055f, 0.0f);
    }
    return m;
  }

  Grasper grasper(const Motion& m) const {
    Grasper g;
    g.tip = upper(grasp_material, m) + vec3(0, 0, -0.0008f);
    if (p.tool_leaves) g.tip += m.tool_offset;
    g.shaft_dir = glm::normalize(vec3(0.55f, -0.5f, -0.65f));
    g.side = glm::normalize(glm::cross(g.shaft_dir, vec3(0, 0, 1)));
    return g;
  }

  static float lower_rest_z(vec2 xy) {
    // Gentle folds plus centimetre-scale relief: real tissue is not flat, and without relief
    // in-plane motion is unobservable from depth alone.
    float z = 0.12f + 0.003f * std::cos(xy.x / 0.02f) * std::cos(xy.y / 0.025f) + 0.004f * xy.y;
    z += 0.0012f * std::sin(xy.x / 0.0045f + 1.3f) * std::cos(xy.y / 0.0055f) +
         0.0007f * std::sin((xy.x + 0.6f * xy.y) / 0.0028f);
    // The sheet's left edge slopes down to the table.
    return z + (kTableZ - 0.002f - z) * smoothstep(-0.030f, kSheetLeft, xy.x);
  }
  float push_z(vec2 xy, const Motion& m) const {
    const vec2 d = xy - push_centre;
    return -p.push_amplitude_m * m.push * std::exp(-glm::dot(d, d) / (2 * 0.015f * 0.015f));
  }
  // Lower sheet: material coords are its rest x, y; it moves only along z.
  vec3 lower(vec2 uv, const Motion& m) const {
    return {uv.x, uv.y, lower_rest_z(uv) + push_z(uv, m)};
  }
  float lower_z_at(vec2 xy, const Motion& m) const { return lower_rest_z(xy) + push_z(xy, m); }

  vec2 band_rest_xy(vec2 sw) const { return band_centre + sw.x * band_dir + sw.y * band_perp; }
  static float band_thickness(float w) {
    const float q = std::clamp(w / kBandHalfWidth, -1.0f, 1.0f);
    return 0.0006f + 0.0034f * std::sqrt(1 - q * q);
  }
  vec3 upper(vec2 sw, const Motion& m) const {
    // Sliding along its length, the band drapes over the sheet where it is now.
    const vec2 xy0 = band_rest_xy(sw) + p.slide_amplitude_m * m.slide * band_dir;
    vec3 pos(xy0.x, xy0.y, lower_rest_z(xy0) - band_thickness(sw.y) + push_z(xy0, m));
    const vec2 d = sw - grasp_material;
    const float fall = std::exp(-glm::dot(d, d) / (2 * 0.018f * 0.018f));
    const vec3 tug_dir = glm::normalize(vec3(0.8f * band_perp.x, 0.8f * band_perp.y, -0.6f));
    pos += p.tug_amplitude_m * m.tug * fall * tug_dir;
    // It lies on the lower sheet: never below it.
    pos.z = std::min(pos.z, lower_z_at(vec2(pos), m) - 0.0004f);
    return pos;
  }
  // World lengths are those of the endoscopic scene; the camera sees them `world_scale` larger.
  vec3 to_camera(vec3 w, const Motion& m) const {
    return p.world_scale * (glm::transpose(m.R_cam) * (w - m.c_cam));
  }
  vec3 material_to_camera(std::uint8_t layer, vec2 mat, const Motion& m) const {
    return to_camera(layer == kUpperTissue ? upper(mat, m) : lower(mat, m), m);
  }

  // --- Rasteriser ---------------------------------------------------------------------------
  struct Buffers {
    std::vector<float> z;  // camera z, +inf = empty
    std::vector<std::uint8_t> cls;
    std::vector<vec2> material;
    std::vector<vec3> normal;
    std::vector<vec3> position;
  };
  struct Vertex {
    vec3 p;  // camera frame
    vec3 n;
    vec2 mat;
  };

  void raster(Buffers& b, const Vertex& v0, const Vertex& v1, const Vertex& v2,
              std::uint8_t cls) const {
    const float near = 0.01f * p.world_scale;
    if (v0.p.z < near || v1.p.z < near || v2.p.z < near) return;
    auto proj = [&](const vec3& q) { return vec2(fx * q.x / q.z + cx, fy * q.y / q.z + cy); };
    const vec2 a = proj(v0.p), bb = proj(v1.p), c = proj(v2.p);
    const float area = (bb.x - a.x) * (c.y - a.y) - (bb.y - a.y) * (c.x - a.x);
    if (std::abs(area) < 1e-12f) return;
    const int W = static_cast<int>(p.width), H = static_cast<int>(p.height);
    const int x0 = std::max(0, static_cast<int>(std::ceil(std::min({a.x, bb.x, c.x}))));
    const int x1 = std::min(W - 1, static_cast<int>(std::floor(std::max({a.x, bb.x, c.x}))));
    const int y0 = std::max(0, static_cast<int>(std::ceil(std::min({a.y, bb.y, c.y}))));
    const int y1 = std::min(H - 1, static_cast<int>(std::floor(std::max({a.y, bb.y, c.y}))));
    const float iz0 = 1 / v0.p.z, iz1 = 1 / v1.p.z, iz2 = 1 / v2.p.z;
    for (int y = y0; y <= y1; ++y)
      for (int x = x0; x <= x1; ++x) {
        const vec2 q(static_cast<float>(x), static_cast<float>(y));
        float w0 = ((bb.x - q.x) * (c.y - q.y) - (bb.y - q.y) * (c.x - q.x)) / area;
        float w1 = ((c.x - q.x) * (a.y - q.y) - (c.y - q.y) * (a.x - q.x)) / area;
        float w2 = 1 - w0 - w1;
        if (w0 < -1e-6f || w1 < -1e-6f || w2 < -1e-6f) continue;
        // Perspective-correct: interpolate attribute / z and 1 / z.
        const float iz = w0 * iz0 + w1 * iz1 + w2 * iz2;
        const float z = 1 / iz;
        const std::size_t i = static_cast<std::size_t>(y) * p.width + static_cast<std::size_t>(x);
        if (z >= b.z[i]) continue;
        w0 *= iz0 * z;
        w1 *= iz1 * z;
        w2 *= iz2 * z;
        b.z[i] = z;
        b.cls[i] = cls;
        b.material[i] = w0 * v0.mat + w1 * v1.mat + w2 * v2.mat;
        b.normal[i] = glm::normalize(w0 * v0.n + w1 * v1.n + w2 * v2.n);
        b.position[i] = w0 * v0.p + w1 * v1.p + w2 * v2.p;
      }
  }

  // A grid mesh over material coords [a0, a1] x [b0, b1], positions from `f`.
  template <class F>
  void raster_grid(Buffers& b, vec2 lo, vec2 hi, float step, std::uint8_t cls, F f) const {
    const int nu = std::max(2, static_cast<int>(std::ceil((hi.x - lo.x) / step)) + 1);
    const int nv = std::max(2, static_cast<int>(std::ceil((hi.y - lo.y) / step)) + 1);
    std::vector<Vertex> v(static_cast<std::size_t>(nu) * nv);
    for (int j = 0; j < nv; ++j)
      for (int i = 0; i < nu; ++i) {
        const vec2 mat(lo.x + (hi.x - lo.x) * static_cast<float>(i) / static_cast<float>(nu - 1),
                       lo.y + (hi.y - lo.y) * static_cast<float>(j) / static_cast<float>(nv - 1));
        v[static_cast<std::size_t>(j) * nu + i] = {f(mat), vec3(0), mat};
      }
    // Vertex normals from the grid (central differences), facing the camera.
    for (int j = 0; j < nv; ++j)
      for (int i = 0; i < nu; ++i) {
        auto at = [&](int ii, int jj) -> const vec3& {
          return v[static_cast<std::size_t>(std::clamp(jj, 0, nv - 1)) * nu +
                   std::clamp(ii, 0, nu - 1)]
              .p;
        };
        vec3 n = glm::cross(at(i + 1, j) - at(i - 1, j), at(i, j + 1) - at(i, j - 1));
        const float len = glm::length(n);
        n = len > 0 ? n / len : vec3(0, 0, -1);
        auto& vert = v[static_cast<std::size_t>(j) * nu + i];
        if (glm::dot(n, vert.p) > 0) n = -n;
        vert.n = n;
      }
    for (int j = 0; j + 1 < nv; ++j)
      for (int i = 0; i + 1 < nu; ++i) {
        const auto& a = v[static_cast<std::size_t>(j) * nu + i];
        const auto& bq = v[static_cast<std::size_t>(j) * nu + i + 1];
        const auto& c = v[static_cast<std::size_t>(j + 1) * nu + i];
        const auto& d = v[static_cast<std::size_t>(j + 1) * nu + i + 1];
        raster(b, a, bq, d, cls);
        raster(b, a, d, c, cls);
      }
  }

  void raster_cylinder(Buffers& b, vec3 p0, vec3 p1, float radius, const Motion& m) const {
    const vec3 axis = glm::normalize(p1 - p0);
    const vec3 u =
        glm::normalize(glm::cross(axis, std::abs(axis.z) < 0.9f ? vec3(0, 0, 1) : vec3(1, 0, 0)));
    const vec3 w = glm::cross(axis, u);
    const int segments = 24;
    for (int k = 0; k < segments; ++k) {
      const float a0 = 2 * kPi * static_cast<float>(k) / segments,
                  a1 = 2 * kPi * static_cast<float>(k + 1) / segments;
      const vec3 n0 = std::cos(a0) * u + std::sin(a0) * w, n1 = std::cos(a1) * u + std::sin(a1) * w;
      auto vert = [&](vec3 base, vec3 n) {
        const glm::mat3 Rt = glm::transpose(m.R_cam);
        return Vertex{to_camera(base + radius * n, m), Rt * n, vec2(0)};
      };
      const Vertex q00 = vert(p0, n0), q01 = vert(p0, n1), q10 = vert(p1, n0), q11 = vert(p1, n1);
      raster(b, q00, q10, q11, kTool);
      raster(b, q00, q11, q01, kTool);
    }
  }

  Buffers rasterise(const Motion& m) const {
    Buffers b;
    const std::size_t n = std::size_t{p.width} * p.height;
    b.z.assign(n, std::numeric_limits<float>::infinity());
    b.cls.assign(n, kBackground);
    b.material.assign(n, vec2(0));
    b.normal.assign(n, vec3(0, 0, -1));
    b.position.assign(n, vec3(0));
    const float step = std::max(0.0005f, 0.12f / fx * 3.0f);  // about 3 pixels per cell
    raster_grid(b, vec2(-0.12f, -0.12f), vec2(0.12f, 0.12f), 0.002f, kBackground, [&](vec2 xy) {
      // A draped cloth on the table: folds of a few millimetres.
      const float z = kTableZ + 0.002f * std::sin(xy.x / 0.006f) * std::cos(xy.y / 0.009f);
      return to_camera(vec3(xy.x, xy.y, z), m);
    });
    raster_grid(b, vec2(kSheetLeft - 0.004f, -0.06f), vec2(0.09f, 0.06f), step, kLowerTissue,
                [&](vec2 uv) { return to_camera(lower(uv, m), m); });
    raster_grid(b, vec2(-kBandHalfLength, -kBandHalfWidth), vec2(kBandHalfLength, kBandHalfWidth),
                step, kUpperTissue, [&](vec2 sw) { return to_camera(upper(sw, m), m); });
    // The grasper: jaws closing on the grasp point, a shaft to the top right.
    const Grasper g = grasper(m);
    const vec3 jaw_base = g.tip + kJawLength * g.shaft_dir;
    raster_cylinder(b, jaw_base, g.tip + kJawOpening * g.side, kJawRadius, m);
    raster_cylinder(b, jaw_base, g.tip - kJawOpening * g.side, kJawRadius, m);
    raster_cylinder(b, jaw_base, jaw_base + kShaftLength * g.shaft_dir, kShaftRadius, m);
    return b;
  }

  // Shading: the light sits at the camera (endoscope); Lambert plus a wet specular lobe.
  // `specular`: where the saturated core of a highlight is (depth is lost there).
  io::ImageF shade(const Buffers& b, std::mt19937& rng, std::normal_distribution<float>& gauss,
                   std::vector<bool>* specular) const {
    const std::size_t n = std::size_t{p.width} * p.height;
    io::ImageF img{p.width, p.height, 3, std::vector<float>(n * 3)};
    if (specular) specular->assign(n, false);
    for (std::size_t i = 0; i < n; ++i) {
      const vec3 q = b.position[i];
      const float z = std::max(b.z[i], 0.01f * p.world_scale);
      const vec3 l = glm::normalize(-q);
      const float ndl = std::max(0.0f, glm::dot(b.normal[i], l));
      const vec3 a = albedo(b.cls[i], b.material[i], q);
      const float shininess = b.cls[i] == kTool ? 20.0f : 300.0f;
      const float spec = (b.cls[i] == kBackground ? 0.0f : 0.55f) * std::pow(ndl, shininess);
      if (specular) (*specular)[i] = b.cls[i] != kTool && spec > 0.45f;
      const float near = 0.11f * p.world_scale;
      const float falloff = std::min(1.6f, (near / z) * (near / z));
      for (int c = 0; c < 3; ++c)
        img.pixels[i * 3 + c] = std::clamp(
            (a[c] * (0.2f + 0.8f * ndl) + spec) * falloff + 0.01f * gauss(rng), 0.0f, 1.0f);
    }
    return img;
  }

  vec3 albedo(std::uint8_t cls, vec2 mat, vec3 camera_point) const {
    const std::uint32_t s = p.seed * 7919u;
    switch (cls) {
      case kUpperTissue: {  // pale, fibrous; or a printed cloth
        if (p.cloth_texture) {
          const float big = fbm(mat.x * 70, mat.y * 70, s + 6);
          const float fine = fbm(mat.x * 400, mat.y * 400, s + 7);
          const float ink = smoothstep(0.55f, 0.62f, big);
          const vec3 base = vec3(0.88f, 0.78f, 0.52f) * (0.75f + 0.45f * fine);
          return base + (vec3(0.15f, 0.25f, 0.55f) - base) * ink;
        }
        const float fibres = 0.5f + 0.5f * std::sin(2 * kPi * mat.x / 0.0016f +
                                                    3 * fbm(mat.x * 150, mat.y * 150, s + 1));
        const float blotch = 0.88f + 0.24f * fbm(mat.x * 60, mat.y * 60, s + 2);
        return vec3(0.90f, 0.72f, 0.64f) * (0.86f + 0.14f * fibres) * blotch;
      }
      case kLowerTissue: {  // dark red with marbling
        const float marble = fbm(mat.x * 90, mat.y * 90, s + 3);
        const float grain = 0.82f + 0.36f * fbm(mat.x * 300, mat.y * 300, s + 4);
        const vec3 meat = vec3(0.55f, 0.12f, 0.12f) * grain;
        return meat + (vec3(0.92f, 0.85f, 0.80f) - meat) * smoothstep(0.66f, 0.74f, marble);
      }
      case kTool:
        return vec3(0.62f, 0.63f, 0.66f);
      default:
        return vec3(0.30f, 0.36f, 0.34f) *
               (0.9f + 0.2f * fbm(camera_point.x * 50 / p.world_scale,
                                  camera_point.y * 50 / p.world_scale, s + 5));
    }
  }
};

SceneGenerator::SceneGenerator(const SynthParams& params) : params_(params) {
  if (const auto problem = params.validate(); !problem.empty())
    throw std::invalid_argument("synth: " + problem);
  auto impl = std::make_shared<Impl>();
  impl->p = params;
  const float focal = params.focal_px_at_640 > 0 ? params.focal_px_at_640 : 768.98551924f;
  impl->fx = impl->fy = focal * static_cast<float>(params.width) / 640.0f;
  impl->cx = 0.5f * static_cast<float>(params.width);
  impl->cy = 0.5f * static_cast<float>(params.height);
  const float theta = 70.0f * kPi / 180.0f;
  impl->band_dir = vec2(std::cos(theta), std::sin(theta));
  impl->band_perp = vec2(-impl->band_dir.y, impl->band_dir.x);
  impl->band_centre = vec2(0.004f, 0.0f);
  impl->grasp_material = vec2(-0.014f, 0.004f);
  impl->push_centre = vec2(0.016f, 0.008f);

  // Track candidates on both layers, many near the class boundaries, kept when visible at frame 0.
  const Motion m0 = impl->motion(0);
  const auto buffers = impl->rasterise(m0);
  std::mt19937 rng(params.seed * 2654435761u + 17u);
  std::uniform_real_distribution<float> u01(0.0f, 1.0f);
  const float margin = 6.0f * static_cast<float>(params.width) / 640.0f + 2;
  auto visible_at_start = [&](std::uint8_t layer, vec2 mat) {
    const vec3 q = impl->material_to_camera(layer, mat, m0);
    const float x = impl->fx * q.x / q.z + impl->cx, y = impl->fy * q.y / q.z + impl->cy;
    if (x < margin || y < margin || x > static_cast<float>(params.width) - 1 - margin ||
        y > static_cast<float>(params.height) - 1 - margin)
      return false;
    const std::size_t i = static_cast<std::size_t>(std::lround(y)) * params.width +
                          static_cast<std::size_t>(std::lround(x));
    return buffers.cls[i] == layer && std::abs(buffers.z[i] - q.z) < 0.0015f * params.world_scale;
  };
  const std::uint32_t want = params.track_count;
  // Categories: upper near its edges, upper interior, lower just outside the band, lower near
  // its own edge (background), lower anywhere.
  const std::uint32_t quota[5] = {want * 3 / 10, want * 2 / 10, want * 3 / 10, want / 10, want};
  std::uint32_t taken[5] = {0, 0, 0, 0, 0};
  for (int attempt = 0; attempt < 200000 && impl->tracks.size() < want; ++attempt) {
    const int cat = attempt % 5;
    if (taken[cat] >= quota[cat]) continue;
    Impl::Track t{};
    const float s = (u01(rng) * 2 - 1) * 0.045f;
    const float side = u01(rng) < 0.5f ? -1.0f : 1.0f;
    switch (cat) {
      case 0:
        t = {kUpperTissue, vec2(s, side * (kBandHalfWidth - 0.0015f - 0.0025f * u01(rng)))};
        break;
      case 1:
        t = {kUpperTissue, vec2(s, (u01(rng) * 2 - 1) * 0.008f)};
        break;
      case 2:
        t = {kLowerTissue,
             impl->band_rest_xy(vec2(s, side * (kBandHalfWidth + 0.0015f + 0.0025f * u01(rng))))};
        break;
      case 3:
        t = {kLowerTissue,
             vec2(kSheetLeft + 0.003f + 0.004f * u01(rng), (u01(rng) * 2 - 1) * 0.035f)};
        break;
      default:
        t = {kLowerTissue, vec2(kSheetLeft + u01(rng) * 0.09f, (u01(rng) * 2 - 1) * 0.04f)};
        break;
    }
    if (!visible_at_start(t.layer, t.material)) continue;
    impl->tracks.push_back(t);
    ++taken[cat];
  }
  // Distance to the nearest ground-truth boundary pixel (a pixel with a 4-neighbour of another
  // class) at frame 0, brute force.
  std::vector<vec2> boundary;
  const int W = static_cast<int>(params.width), H = static_cast<int>(params.height);
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) {
      const auto c = buffers.cls[static_cast<std::size_t>(y) * params.width + x];
      const int nb[4][2] = {{1, 0}, {-1, 0}, {0, 1}, {0, -1}};
      for (const auto& d : nb) {
        const int xx = x + d[0], yy = y + d[1];
        if (xx < 0 || yy < 0 || xx >= W || yy >= H) continue;
        if (buffers.cls[static_cast<std::size_t>(yy) * params.width + xx] != c) {
          boundary.emplace_back(static_cast<float>(x), static_cast<float>(y));
          break;
        }
      }
    }
  for (const auto& t : impl->tracks) {
    const vec3 q = impl->material_to_camera(t.layer, t.material, m0);
    const vec2 px(impl->fx * q.x / q.z + impl->cx, impl->fy * q.y / q.z + impl->cy);
    float best = std::numeric_limits<float>::infinity();
    for (const auto& bp : boundary) best = std::min(best, glm::length(bp - px));
    impl->boundary_distance.push_back(best);
  }
  impl_ = impl;
}

io::CameraInfo SceneGenerator::camera() const {
  io::CameraInfo c;
  c.fx = impl_->fx;
  c.fy = impl_->fy;
  c.cx = impl_->cx;
  c.cy = impl_->cy;
  c.width = params_.width;
  c.height = params_.height;
  return c;
}

const std::vector<float>& SceneGenerator::boundary_distances_px() const {
  return impl_->boundary_distance;
}

// --- The grasper's kinematics -----------------------------------------------------------------

namespace {

std::string num(double v) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}
std::string vec(double x, double y, double z) {
  return "[" + num(x) + ", " + num(y) + ", " + num(z) + "]";
}

// The tool frame: z from the wrist towards the tip, x the side the jaws open to.
Eigen::Matrix3d tool_axes(const Grasper& g) {
  const Eigen::Vector3d z(-g.shaft_dir.x, -g.shaft_dir.y, -g.shaft_dir.z);
  const Eigen::Vector3d x(g.side.x, g.side.y, g.side.z);
  Eigen::Matrix3d R;
  R.col(0) = x;
  R.col(1) = z.cross(x);
  R.col(2) = z;
  return R;
}

}  // namespace

std::string SceneGenerator::tool_model_yaml() const {
  const double s = params_.world_scale;
  const Grasper g = impl_->grasper(Motion{});
  const Eigen::Vector3d ypr = tool_axes(g).eulerAngles(2, 1, 0);  // R = Rz Ry Rx
  const Eigen::Vector3d back = -static_cast<double>(kBaseBehindWrist) *
                               Eigen::Vector3d(g.shaft_dir.x, g.shaft_dir.y, g.shaft_dir.z);
  const double jaw_len =
      std::hypot(static_cast<double>(kJawLength), static_cast<double>(kJawOpening));
  const double range = 0.1 * s;
  std::string y;
  y +=
      "# The synthetic scene's grasper (semsuper synth): a Cartesian stage carrying a shaft with\n";
  y += "# a roll joint, a wrist and two jaws. Lengths in metres as the camera sees them.\n";
  y += "name: synth-grasper\n";
  y += "tip: {joint: wrist, xyz: " + vec(0, 0, kJawLength * s) + "}\n";
  y += "joints:\n";
  const char* axes[3] = {"[1, 0, 0]", "[0, 1, 0]", "[0, 0, 1]"};
  const char* names[3] = {"x", "y", "z"};
  for (int k = 0; k < 3; ++k)
    y += std::string("  - {name: ") + names[k] +
         ", type: prismatic, parent: " + (k == 0 ? "base" : names[k - 1]) + ", axis: " + axes[k] +
         ", limits: [" + num(-range) + ", " + num(range) + "]}\n";
  y += "  - name: roll\n    type: revolute\n    parent: z\n";
  y += "    origin: {xyz: " + vec(back.x() * s, back.y() * s, back.z() * s) +
       ", rpy: " + vec(ypr.z(), ypr.y(), ypr.x()) + "}\n";
  y += "    axis: [0, 0, 1]\n    limits: [-3.1415926535897931, 3.1415926535897931]\n";
  y += "    geometry:\n      - {type: cylinder, from: [0, 0, 0], to: " +
       vec(0, 0, -kShaftLength * s) + ", radius: " + num(kShaftRadius * s) + "}\n";
  y += "  - {name: wrist, type: revolute, parent: roll, axis: [1, 0, 0], limits: [-1.5, 1.5]}\n";
  for (int side = 0; side < 2; ++side) {
    y += side == 0 ? "  - name: jaw\n    type: revolute\n    parent: wrist\n    multiplier: 0.5\n"
                   : "  - name: jaw2\n    type: revolute\n    parent: wrist\n    mimic: jaw\n"
                     "    multiplier: -0.5\n";
    y += "    axis: [0, 1, 0]\n";
    if (side == 0) y += "    limits: [0, 1.5]\n";
    y += "    geometry:\n      - {type: cylinder, from: [0, 0, 0], to: " + vec(0, 0, jaw_len * s) +
         ", radius: " + num(kJawRadius * s) + "}\n";
  }
  return y;
}

std::vector<double> SceneGenerator::tool_joints(std::uint32_t frame) const {
  const double s = params_.world_scale;
  const Grasper rest = impl_->grasper(Motion{});
  const Grasper now = impl_->grasper(impl_->motion(static_cast<float>(frame)));
  // The wrist (jaw base) moves with the stage; the orientation is the roll joint's origin.
  const vec3 w0 = rest.tip + kJawLength * rest.shaft_dir, w1 = now.tip + kJawLength * now.shaft_dir;
  const double opening =
      2 * std::atan2(static_cast<double>(kJawOpening), static_cast<double>(kJawLength));
  return {s * (static_cast<double>(w1.x) - w0.x),
          s * (static_cast<double>(w1.y) - w0.y),
          s * (static_cast<double>(w1.z) - w0.z),
          0.0,
          0.0,
          opening};
}

std::array<double, 16> SceneGenerator::T_camera_base() const {
  const double s = params_.world_scale;
  const Grasper rest = impl_->grasper(Motion{});
  const vec3 base = rest.tip + (kJawLength + kBaseBehindWrist) * rest.shaft_dir;
  return {1, 0, 0, s * base.x, 0, 1, 0, s * base.y, 0, 0, 1, s * base.z, 0, 0, 0, 1};
}

std::array<double, 3> SceneGenerator::tool_tip_camera(std::uint32_t frame) const {
  const Motion m = impl_->motion(static_cast<float>(frame));
  const vec3 q = impl_->to_camera(impl_->grasper(m).tip, m);
  return {q.x, q.y, q.z};
}

SynthFrame SceneGenerator::render(std::uint32_t frame) const {
  const Impl& s = *impl_;
  const SynthParams& p = params_;
  const Motion m = s.motion(static_cast<float>(frame));
  const auto b = s.rasterise(m);
  const std::size_t n = std::size_t{p.width} * p.height;
  const int W = static_cast<int>(p.width), H = static_cast<int>(p.height);
  std::mt19937 rng(p.seed * 1000003u + frame * 7919u + 1u);
  std::normal_distribution<float> gauss(0.0f, 1.0f);
  std::uniform_real_distribution<float> u01(0.0f, 1.0f);

  SynthFrame f;
  f.labels = b.cls;
  f.clean_depth_m = b.z;
  for (auto& z : f.clean_depth_m)
    if (!std::isfinite(z)) z = 0.0f;

  std::vector<bool> specular;
  f.rgb = s.shade(b, rng, gauss, &specular);
  if (p.stereo_baseline_m > 0) {  // the right camera of a rectified pair, same intrinsics
    Motion right = m;
    right.c_cam += m.R_cam * vec3(p.stereo_baseline_m / p.world_scale, 0, 0);
    std::mt19937 right_rng(p.seed * 1000033u + frame * 7907u + 3u);
    std::normal_distribution<float> right_gauss(0.0f, 1.0f);
    f.right = s.shade(s.rasterise(right), right_rng, right_gauss, nullptr);
  }

  // Depth sensor: noise growing with depth squared, flying pixels at depth edges, holes at
  // specular highlights and in random blobs.
  f.depth_m = f.clean_depth_m;
  for (std::size_t i = 0; i < n; ++i) {
    const float z = f.clean_depth_m[i];
    const float zs = z / (0.1f * p.world_scale);  // the noise law scales with the scene
    if (z > 0) f.depth_m[i] = z + p.world_scale * p.depth_noise_m * zs * zs * gauss(rng);
  }
  if (p.flying_pixels)
    for (int y = 1; y + 1 < H; ++y)
      for (int x = 1; x + 1 < W; ++x) {
        const std::size_t i = static_cast<std::size_t>(y) * p.width + x;
        const float z = f.clean_depth_m[i];
        float other = z;
        for (const std::size_t j : {i - 1, i + 1, i - p.width, i + p.width})
          if (std::abs(f.clean_depth_m[j] - z) > std::abs(other - z)) other = f.clean_depth_m[j];
        if (std::abs(other - z) > 0.004f * p.world_scale && u01(rng) < 0.4f)
          f.depth_m[i] = z + (other - z) * (0.2f + 0.6f * u01(rng));
      }
  for (std::size_t i = 0; i < n; ++i)
    if (specular[i]) f.depth_m[i] = 0.0f;
  const float blob_r = 2.0f + 4.0f * static_cast<float>(p.width) / 640.0f;
  const int blobs =
      static_cast<int>(p.hole_fraction * static_cast<float>(n) / (kPi * blob_r * blob_r) + 0.5f);
  for (int k = 0; k < blobs; ++k) {
    const float bx = u01(rng) * static_cast<float>(W), by = u01(rng) * static_cast<float>(H);
    const float r = blob_r * (0.5f + u01(rng));
    for (int y = std::max(0, static_cast<int>(by - r));
         y <= std::min(H - 1, static_cast<int>(by + r)); ++y)
      for (int x = std::max(0, static_cast<int>(bx - r));
           x <= std::min(W - 1, static_cast<int>(bx + r)); ++x)
        if (std::hypot(static_cast<float>(x) - bx, static_cast<float>(y) - by) <= r)
          f.depth_m[static_cast<std::size_t>(y) * p.width + x] = 0.0f;
  }
  for (auto& z : f.depth_m) z = std::max(z, 0.0f);

  // Segmentation: clean labels, or labels seen through a smooth boundary displacement plus
  // misclassified blobs, part of it fixed over time and part new each frame (flicker). Then
  // soft probabilities: softmax of 6 x the blurred one-hot map.
  std::vector<std::uint8_t> seen = b.cls;
  const auto& sn = p.segmentation;
  if (sn.enabled) {
    const float scale = static_cast<float>(p.width) / 640.0f;
    const float period = 40.0f * scale;
    const std::uint32_t fixed_seed = p.seed * 31u + 5u, frame_seed = p.seed * 31u + 1000u + frame;
    for (int y = 0; y < H; ++y)
      for (int x = 0; x < W; ++x) {
        const float fxp = static_cast<float>(x) / period, fyp = static_cast<float>(y) / period;
        auto field = [&](std::uint32_t sd) { return 2.0f * fbm(fxp, fyp, sd) - 1.0f; };
        const float dx = sn.boundary_jitter_px * scale * 2.0f *
                         ((1 - sn.flicker) * field(fixed_seed) + sn.flicker * field(frame_seed));
        const float dy =
            sn.boundary_jitter_px * scale * 2.0f *
            ((1 - sn.flicker) * field(fixed_seed + 77) + sn.flicker * field(frame_seed + 77));
        const int sx =
            std::clamp(static_cast<int>(std::lround(static_cast<float>(x) + dx)), 0, W - 1);
        const int sy =
            std::clamp(static_cast<int>(std::lround(static_cast<float>(y) + dy)), 0, H - 1);
        seen[static_cast<std::size_t>(y) * p.width + x] =
            b.cls[static_cast<std::size_t>(sy) * p.width + sx];
      }
    std::mt19937 fixed_rng(fixed_seed);
    for (int k = 0; k < sn.blobs_per_frame; ++k) {
      const bool flickers = u01(rng) < sn.flicker;
      std::mt19937& r = flickers ? rng : fixed_rng;
      const float bx = u01(r) * static_cast<float>(W), by = u01(r) * static_cast<float>(H);
      const float rad = sn.blob_radius_px * scale * (0.5f + u01(r));
      const auto centre =
          b.cls[static_cast<std::size_t>(std::min(H - 1, static_cast<int>(by))) * p.width +
                std::min(W - 1, static_cast<int>(bx))];
      const auto wrong = static_cast<std::uint8_t>((centre + 1 + r() % 3) % 4);
      for (int y = std::max(0, static_cast<int>(by - rad));
           y <= std::min(H - 1, static_cast<int>(by + rad)); ++y)
        for (int x = std::max(0, static_cast<int>(bx - rad));
             x <= std::min(W - 1, static_cast<int>(bx + rad)); ++x)
          if (std::hypot(static_cast<float>(x) - bx, static_cast<float>(y) - by) <= rad)
            seen[static_cast<std::size_t>(y) * p.width + x] = wrong;
    }
  }
  constexpr int C = 4;
  f.probabilities.assign(C * n, 0.0f);
  const float g[5] = {0.0545f, 0.2442f, 0.4026f, 0.2442f, 0.0545f};  // Gaussian, sigma 1 px
  std::vector<float> tmp(C * n, 0.0f);
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x)
      for (int k = -2; k <= 2; ++k) {
        const int xx = std::clamp(x + k, 0, W - 1);
        tmp[seen[static_cast<std::size_t>(y) * p.width + xx] * n +
            static_cast<std::size_t>(y) * p.width + x] += g[k + 2];
      }
  for (int c = 0; c < C; ++c)
    for (int y = 0; y < H; ++y)
      for (int x = 0; x < W; ++x) {
        float v = 0;
        for (int k = -2; k <= 2; ++k)
          v += g[k + 2] *
               tmp[c * n + static_cast<std::size_t>(std::clamp(y + k, 0, H - 1)) * p.width + x];
        f.probabilities[c * n + static_cast<std::size_t>(y) * p.width + x] = v;
      }
  for (std::size_t i = 0; i < n; ++i) {
    float sum = 0;
    for (int c = 0; c < C; ++c)
      sum += (f.probabilities[c * n + i] = std::exp(6.0f * f.probabilities[c * n + i]));
    for (int c = 0; c < C; ++c) f.probabilities[c * n + i] /= sum;
  }

  // Ground truth of the tracks: exact positions from the deformation, visibility from the
  // rendered depth (occluded by the tool or the other layer, or out of view).
  for (const auto& t : s.tracks) {
    const vec3 q = s.material_to_camera(t.layer, t.material, m);
    io::TrackPoint tp;
    tp.x = s.fx * q.x / q.z + s.cx;
    tp.y = s.fy * q.y / q.z + s.cy;
    tp.has_xyz = true;
    tp.xyz = {q.x, q.y, q.z};
    const long px = std::lround(tp.x), py = std::lround(tp.y);
    if (px >= 0 && py >= 0 && px < W && py < H) {
      const std::size_t i = static_cast<std::size_t>(py) * p.width + static_cast<std::size_t>(px);
      tp.visible = b.cls[i] == t.layer && std::abs(b.z[i] - q.z) < 0.0015f * p.world_scale;
    }
    f.track_points.push_back(tp);
  }
  return f;
}

io::Tracks SceneGenerator::tracks() const {
  io::Tracks t;
  t.point_count = impl_->tracks.size();
  t.boundary_distance_px = impl_->boundary_distance;
  for (std::uint32_t k = 0; k < params_.frames; ++k) {
    t.frame_ids.push_back(k);
    const auto f = render(k);
    t.entries.insert(t.entries.end(), f.track_points.begin(), f.track_points.end());
  }
  return t;
}

namespace {
std::string frame_name(std::uint32_t k) {
  char buf[16];
  std::snprintf(buf, sizeof buf, "%06u", k);
  return buf;
}
}  // namespace

namespace {
// The grasper's kinematics as a robot would report them (corrupted) and as they are.
void write_kinematics(const SceneGenerator& gen, const std::filesystem::path& out,
                      const std::vector<std::int64_t>& tool_pixels) {
  const SynthParams& p = gen.params();
  const std::string yaml = gen.tool_model_yaml();
  const tool::ToolModel model = tool::parse_tool_model(yaml, out / "kinematics" / "tool.yaml");
  io::write_text_file(out / "kinematics" / "tool.yaml", yaml);
  const auto Tm = gen.T_camera_base();
  Eigen::Isometry3d T_true = Eigen::Isometry3d::Identity();
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 4; ++c) T_true.matrix()(r, c) = Tm[static_cast<std::size_t>(r * 4 + c)];
  tool::JointReadings truth, reported;
  truth.joint_names = reported.joint_names = model.actuated_names();
  const auto& e = p.kinematics_error;
  const double deg = std::numbers::pi / 180.0;
  const double last = std::max(1.0, static_cast<double>(p.frames) - 1);
  const int roll = model.find("roll"), wrist = model.find("wrist");
  const auto act = model.actuated();
  for (std::uint32_t k = 0; k < p.frames; ++k) {
    const auto q = gen.tool_joints(k);
    auto r = q;
    const double drift = e.drift_mm / 1000.0 * static_cast<double>(k) / last;
    r[0] += 0.6 * drift;
    r[2] += 0.8 * drift;
    for (std::size_t j = 0; j < act.size(); ++j) {
      if (act[j] == roll) r[j] += e.joint_bias_deg * deg;
      if (act[j] == wrist) r[j] -= e.joint_bias_deg * deg;
    }
    truth.frame_ids.push_back(k);
    reported.frame_ids.push_back(k);
    truth.values.push_back(q);
    reported.values.push_back(r);
  }
  // The hand-eye error: a rotation about the jaws' opening direction (tilting the shaft) and a
  // translation along it, in the base frame; at the tip they add up to about 7.5 mm.
  const Eigen::Vector3d side = model.joints[static_cast<std::size_t>(roll)].origin.linear().col(0);
  Eigen::Isometry3d error = Eigen::Isometry3d::Identity();
  error.linear() = Eigen::AngleAxisd(e.hand_eye_rotation_deg * deg, side).toRotationMatrix();
  error.translation() = e.hand_eye_translation_mm / 1000.0 * side;
  tool::write_joint_readings(out / "kinematics" / "joints.csv", reported);
  tool::write_hand_eye(out / "kinematics" / "hand_eye.json", T_true * error);
  tool::write_joint_readings(out / "ground_truth" / "kinematics" / "joints.csv", truth);
  tool::write_hand_eye(out / "ground_truth" / "kinematics" / "hand_eye.json", T_true);

  const io::CameraInfo cam = gen.camera();
  tool::ToolTrack t = tool::tool_track_for(model, cam);
  for (std::uint32_t k = 0; k < p.frames; ++k) {
    tool::ToolFrame f;
    f.frame = k;
    f.tool_pixels = tool_pixels.at(k);
    f.observed = f.tool_pixels > 0;
    f.estimates["truth"] =
        tool::tool_pose(model, truth.values[k], T_true, cam.fx, cam.fy, cam.cx, cam.cy);
    t.frames.push_back(std::move(f));
  }
  tool::write_tool_track(out / "ground_truth" / "tools.json", t);
}
}  // namespace

void write_dataset(const SynthParams& params, const std::filesystem::path& out,
                   const std::function<void(std::uint32_t, std::uint32_t)>& progress) {
  const SceneGenerator gen(params);
  io::CameraInfo camera = gen.camera();
  if (params.stereo_baseline_m > 0)  // to the micrometre, so 5 mm reads 0.005
    camera.baseline_m = std::round(static_cast<double>(params.stereo_baseline_m) * 1e6) / 1e6;
  io::write_camera_json(out / "camera.json", camera);
  io::write_class_table(out / "classes.json", scene_classes());
  const std::size_t n = std::size_t{params.width} * params.height;
  io::Tracks tracks;
  std::vector<std::int64_t> tool_pixels;
  tracks.point_count = gen.boundary_distances_px().size();
  tracks.boundary_distance_px = gen.boundary_distances_px();
  for (std::uint32_t k = 0; k < params.frames; ++k) {
    const SynthFrame f = gen.render(k);
    const std::string id = frame_name(k);
    io::write_image(out / "rgb" / (id + ".png"), f.rgb);
    if (params.stereo_baseline_m > 0) io::write_image(out / "right" / (id + ".png"), f.right);
    io::write_image(out / "depth" / (id + ".exr"),
                    io::ImageF{params.width, params.height, 1, f.depth_m});
    io::ImageF prob{params.width, params.height, 4, std::vector<float>(4 * n)};
    for (std::size_t i = 0; i < n; ++i)
      for (int c = 0; c < 4; ++c) prob.pixels[i * 4 + c] = f.probabilities[c * n + i];
    io::write_image(out / "semantics" / (id + ".exr"), prob);
    io::write_image(out / "ground_truth" / "depth" / (id + ".exr"),
                    io::ImageF{params.width, params.height, 1, f.clean_depth_m});
    io::ImageF labels{params.width, params.height, 1, std::vector<float>(n)};
    for (std::size_t i = 0; i < n; ++i) labels.pixels[i] = static_cast<float>(f.labels[i]) / 255.0f;
    io::write_image(out / "ground_truth" / "labels" / (id + ".png"), labels);
    tracks.frame_ids.push_back(k);
    tracks.entries.insert(tracks.entries.end(), f.track_points.begin(), f.track_points.end());
    tool_pixels.push_back(std::count(f.labels.begin(), f.labels.end(), kTool));
    if (progress) progress(k + 1, params.frames);
  }
  io::write_tracks_json(out / "tracks.json", tracks);
  if (!params.camera_motion) write_kinematics(gen, out, tool_pixels);

  io::JsonWriter j;
  j.begin_object();
  j.key("generator").value("semsuper synth").key("preset").value(params.preset);
  j.key("seed").value(params.seed).key("frames").value(params.frames);
  j.key("width").value(params.width).key("height").value(params.height);
  j.key("push_amplitude_m").value(static_cast<double>(params.push_amplitude_m));
  j.key("tug_amplitude_m").value(static_cast<double>(params.tug_amplitude_m));
  j.key("period_frames").value(static_cast<double>(params.period_frames));
  j.key("slide_amplitude_m").value(static_cast<double>(params.slide_amplitude_m));
  j.key("slide_jerk").value(static_cast<double>(params.slide_jerk));
  j.key("world_scale").value(static_cast<double>(params.world_scale));
  j.key("cloth_texture").value(params.cloth_texture);
  j.key("camera_motion").value(params.camera_motion);
  j.key("depth_noise_m_at_10cm").value(static_cast<double>(params.depth_noise_m));
  j.key("hole_fraction").value(static_cast<double>(params.hole_fraction));
  j.key("flying_pixels").value(params.flying_pixels);
  j.key("segmentation_noise").value(params.segmentation.enabled);
  j.key("tracks").value(static_cast<std::uint64_t>(tracks.point_count));
  j.key("stereo_baseline_m").value(static_cast<double>(params.stereo_baseline_m));
  j.key("tool_leaves").value(params.tool_leaves);
  j.key("kinematics_error").begin_object();
  j.key("hand_eye_translation_mm")
      .value(static_cast<double>(params.kinematics_error.hand_eye_translation_mm));
  j.key("hand_eye_rotation_deg")
      .value(static_cast<double>(params.kinematics_error.hand_eye_rotation_deg));
  j.key("joint_bias_deg").value(static_cast<double>(params.kinematics_error.joint_bias_deg));
  j.key("drift_mm").value(static_cast<double>(params.kinematics_error.drift_mm));
  j.end_object();
  j.end_object();
  io::write_text_file(out / "synth.json", j.str() + "\n");
}

}  // namespace semsuper::synth
