// CPU reference of flow_terms.comp (shaders/include/flow_terms.glsl): the readable spec.
#include <glm/geometric.hpp>

#include <cmath>

#include "semsuper/tracker/flow_terms.h"

namespace semsuper::tracker {

TermRows flow_terms_reference(const CameraIntrinsics& cam, const Rigid& global,
                              std::span<const GpuNode> nodes, const SurfelArrays& surfels,
                              std::span<const glm::vec4> flow_map, std::uint32_t stride,
                              const FlowSettings& s) {
  const auto n = static_cast<std::uint32_t>(surfels.size());
  const std::uint32_t samples = (n + stride - 1) / stride;
  TermRows out;
  out.rows.assign(std::size_t{2} * samples * kIcpRowFloats, 0.0f);
  for (std::uint32_t k = 0; k < samples; ++k) {
    const std::uint32_t i = k * stride;
    const glm::vec3 x(surfels.positions[i]);
    if (x.z <= 1e-4f) continue;
    const glm::vec2 u0(cam.fx * x.x / x.z + cam.cx, cam.fy * x.y / x.z + cam.cy);
    const long qx = std::lround(u0.x), qy = std::lround(u0.y);
    if (qx < 0 || qy < 0 || qx >= static_cast<long>(cam.width) ||
        qy >= static_cast<long>(cam.height))
      continue;
    const glm::vec4 f = flow_map[static_cast<std::size_t>(qy) * cam.width + qx];
    if (f.w <= 0.5f || std::abs(x.z - f.z) > s.max_depth_gap_rel * x.z) continue;
    glm::vec3 pw, nw, y;
    warp_surfel(global, nodes, surfels.positions[i], surfels.normals[i], surfels.node_ids[i],
                surfels.weights[i], pw, nw, &y);
    if (pw.z <= 1e-4f) continue;
    const glm::vec2 uv(cam.fx * pw.x / pw.z + cam.cx, cam.fy * pw.y / pw.z + cam.cy);
    const glm::vec2 t = u0 + glm::vec2(f.x, f.y);
    const glm::vec2 e = uv - t;
    const float len = glm::length(e);
    const float sw = s.sqrt_weight * (len > s.huber_px ? std::sqrt(s.huber_px / len) : 1.0f);
    const float ru = sw * pw.z / cam.fx * e.x, rv = sw * pw.z / cam.fy * e.y;
    float* row = &out.rows[std::size_t{2} * k * kIcpRowFloats];
    // r_u = sw (x + z (c_x - t_u) / f_x) is linear in the warped point: the derivative is exact.
    write_jacobian_row(row, ru, sw * glm::vec3(1.0f, 0.0f, (cam.cx - t.x) / cam.fx), global, nodes,
                       surfels.positions[i], y, surfels.node_ids[i], surfels.weights[i]);
    write_jacobian_row(row + kIcpRowFloats, rv, sw * glm::vec3(0.0f, 1.0f, (cam.cy - t.y) / cam.fy),
                       global, nodes, surfels.positions[i], y, surfels.node_ids[i],
                       surfels.weights[i]);
    out.cost += static_cast<double>(ru) * ru + static_cast<double>(rv) * rv;
    ++out.count;
  }
  return out;
}

}  // namespace semsuper::tracker
