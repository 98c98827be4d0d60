// CPU references of splat_depth.comp and splat_shade.comp (shaders/include/splat.glsl).
#include <glm/geometric.hpp>
#include <glm/trigonometric.hpp>

#include <algorithm>
#include <cmath>
#include <cstring>

#include "semsuper/tracker/splat_renderer.h"

namespace semsuper::tracker {

namespace {

struct ViewRows {
  glm::vec4 r0, r1, r2;
};
ViewRows rows_of(const RenderView& v) {
  // glm is column-major: rotation[c][r].
  auto row = [&](int r) {
    return glm::vec4(v.rotation[0][r], v.rotation[1][r], v.rotation[2][r], v.translation[r]);
  };
  return {row(0), row(1), row(2)};
}
glm::vec3 view_point(const ViewRows& m, const glm::vec3& x) {
  return {glm::dot(glm::vec3(m.r0), x) + m.r0.w, glm::dot(glm::vec3(m.r1), x) + m.r1.w,
          glm::dot(glm::vec3(m.r2), x) + m.r2.w};
}
glm::vec3 view_direction(const ViewRows& m, const glm::vec3& n) {
  return {glm::dot(glm::vec3(m.r0), n), glm::dot(glm::vec3(m.r1), n), glm::dot(glm::vec3(m.r2), n)};
}
float splat_radius(const glm::vec4& K, float radius, float z) {
  return std::max(radius, 0.75f * z / std::min(K.x, K.y));
}
// A disc point p = c + e, |e| <= r, projects at an offset f (e.xy - t e.z) / p.z from the
// centre's projection, t = c.xy / c.z; |e.xy - t e.z| <= r sqrt(1 + |t|^2) and p.z >= c.z - r.
float splat_reach(const glm::vec4& K, const glm::vec3& c, float r, float near_m) {
  const glm::vec2 t = glm::vec2(c) / c.z;
  return std::max(K.x, K.y) * r * std::sqrt(1.0f + glm::dot(t, t)) / std::max(c.z - r, near_m);
}
bool disc_depth(const glm::vec4& K, const glm::vec2& pix, const glm::vec3& c, const glm::vec3& n,
                float r, float& z) {
  const glm::vec3 d((pix.x - K.z) / K.x, (pix.y - K.w) / K.y, 1.0f);
  const float nd = glm::dot(n, d);
  z = 0.0f;
  if (std::abs(nd) < 1e-4f) return false;
  z = glm::dot(n, c) / nd;
  if (!(z > 0.0f)) return false;
  const glm::vec3 e = z * d - c;
  return glm::dot(e, e) <= r * r;
}
std::uint32_t bits_of(float f) {
  std::uint32_t b;
  std::memcpy(&b, &f, sizeof b);
  return b;
}

}  // namespace

RenderView RenderView::orbit(const CameraIntrinsics& camera, const glm::vec3& target,
                             float distance_m, float yaw_deg, float pitch_deg) {
  const float yaw = glm::radians(yaw_deg), pitch = glm::radians(pitch_deg);
  // The camera centre, from the target towards the tracking camera (-z), turned.
  const glm::vec3 back(std::sin(yaw) * std::cos(pitch), -std::sin(pitch),
                       -std::cos(yaw) * std::cos(pitch));
  const glm::vec3 centre = target + distance_m * back;
  const glm::vec3 forward = glm::normalize(target - centre);
  const glm::vec3 right = glm::normalize(glm::cross(forward, glm::vec3(0, -1, 0)));  // y is down
  const glm::vec3 down = glm::cross(forward, right);
  RenderView v;
  v.camera = camera;
  // Rows of R are the camera axes in the model frame (x right, y down, z forward).
  for (int c = 0; c < 3; ++c) {
    v.rotation[c][0] = right[c];
    v.rotation[c][1] = down[c];
    v.rotation[c][2] = forward[c];
  }
  v.translation = -(v.rotation * centre);
  return v;
}

Palette make_palette(std::span<const std::array<std::uint8_t, 3>> rgb) {
  Palette p;
  for (std::size_t k = 0; k < 8; ++k) {
    if (k < rgb.size())
      p[k] = glm::vec4(rgb[k][0] / 255.0f, rgb[k][1] / 255.0f, rgb[k][2] / 255.0f, 1.0f);
    else
      p[k] = glm::vec4(0.7f, 0.7f, 0.7f, 1.0f);
  }
  p[8] = glm::vec4(0.5f, 0.5f, 0.5f, 1.0f);
  return p;
}

SplatImages splat_render_reference(const RenderView& view, const SplatSettings& settings,
                                   const SurfelArrays& surfels, const Palette& palette) {
  const auto& cam = view.camera;
  const std::size_t n = std::size_t{cam.width} * cam.height;
  const glm::vec4 K(cam.fx, cam.fy, cam.cx, cam.cy);
  const ViewRows m = rows_of(view);
  std::vector<std::uint32_t> depth_bits(n, kNoSurfel);
  SplatImages out;
  out.width = cam.width;
  out.height = cam.height;
  out.index.assign(n, kNoSurfel);
  // Both passes of splat_depth, one surfel at a time (the result does not depend on order).
  for (int pass = 0; pass < 2; ++pass)
    for (std::size_t s = 0; s < surfels.size(); ++s) {
      const glm::vec3 c = view_point(m, glm::vec3(surfels.positions[s]));
      const glm::vec3 nn = view_direction(m, glm::vec3(surfels.normals[s]));
      if (!(c.z > settings.near_m) || !(surfels.positions[s].w > 0.0f)) continue;
      const float r = splat_radius(K, surfels.positions[s].w, c.z);
      const float reach = std::min(settings.max_splat_px, splat_reach(K, c, r, settings.near_m));
      const glm::vec2 centre(K.x * c.x / c.z + K.z, K.y * c.y / c.z + K.w);
      const int x0 = std::max(static_cast<int>(std::ceil(centre.x - reach)), 0),
                y0 = std::max(static_cast<int>(std::ceil(centre.y - reach)), 0);
      const int x1 = std::min(static_cast<int>(std::floor(centre.x + reach)),
                              static_cast<int>(cam.width) - 1),
                y1 = std::min(static_cast<int>(std::floor(centre.y + reach)),
                              static_cast<int>(cam.height) - 1);
      for (int y = y0; y <= y1; ++y)
        for (int x = x0; x <= x1; ++x) {
          float z;
          if (!disc_depth(K, glm::vec2(x, y), c, nn, r, z) || !(z > settings.near_m)) continue;
          const std::size_t i = static_cast<std::size_t>(y) * cam.width + x;
          if (pass == 0)
            depth_bits[i] = std::min(depth_bits[i], bits_of(z));
          else if (depth_bits[i] == bits_of(z))
            out.index[i] = std::min(out.index[i], static_cast<std::uint32_t>(s));
        }
    }
  // splat_shade.
  out.depth.assign(n, 0.0f);
  out.colour.assign(n, glm::vec4(0));
  if (!settings.colour_only) {
    out.semantic.assign(n, glm::vec4(0));
    out.normal_depth.assign(n, glm::vec4(0));
  }
  out.attributes.assign(n, glm::vec4(0));
  const std::uint32_t G = surfels.class_groups;
  for (std::uint32_t y = 0; y < cam.height; ++y)
    for (std::uint32_t x = 0; x < cam.width; ++x) {
      const std::size_t i = std::size_t{y} * cam.width + x;
      const std::uint32_t s = out.index[i];
      if (s == kNoSurfel) continue;
      float z;
      std::memcpy(&z, &depth_bits[i], sizeof z);
      std::uint32_t label = 255;
      if (G > 0) {
        float best = -1.0f;
        for (std::uint32_t g = 0; g < G; ++g) {
          const glm::vec4 v = surfels.scores[s * G + g];
          for (int k = 0; k < 4; ++k)
            if (v[k] > best) {
              best = v[k];
              label = 4 * g + static_cast<std::uint32_t>(k);
            }
        }
      }
      out.depth[i] = z;
      out.colour[i] = glm::vec4(glm::vec3(surfels.colours[s]), 1.0f);
      if (settings.colour_only) {
        out.attributes[i] = glm::vec4(static_cast<float>(label), 0.0f, 0.0f, 1.0f);
        continue;
      }
      glm::vec3 nn = glm::normalize(view_direction(m, glm::vec3(surfels.normals[s])));
      const glm::vec3 ray = glm::normalize(glm::vec3((static_cast<float>(x) - K.z) / K.x,
                                                     (static_cast<float>(y) - K.w) / K.y, 1.0f));
      if (glm::dot(nn, ray) > 0.0f) nn = -nn;
      const glm::vec3 base(palette[std::min(label, 8u)]);
      const float light = 0.35f + 0.65f * std::abs(glm::dot(nn, ray));
      out.semantic[i] = glm::vec4(base * light, 1.0f);
      out.normal_depth[i] = glm::vec4(nn, z);
      out.attributes[i] =
          glm::vec4(static_cast<float>(label), surfels.normals[s].w, surfels.positions[s].w, 1.0f);
    }
  return out;
}

}  // namespace semsuper::tracker
