// The surfel map's shared types: ED nodes as the kernels read them, the surfel arrays (host) and
// the device views every kernel binds (surfel buffers, node tables, frame maps), the warp of one
// surfel and the solver-row layout shared by every energy term.
#pragma once
#include <glm/vec2.hpp>
#include <glm/vec3.hpp>
#include <glm/vec4.hpp>

#include <array>
#include <cstdint>
#include <span>
#include <vector>

#include "semsuper/engine/buffer.h"
#include "semsuper/engine/image.h"

namespace semsuper::tracker {

/// An ED node as the kernels read it (matches EdNode in shaders/include/warp.glsl).
struct GpuNode {
  glm::vec4 g{0.0f};                    ///< rest position xyz
  glm::vec4 q{0.0f, 0.0f, 0.0f, 1.0f};  ///< rotation (x, y, z, w)
  glm::vec4 b{0.0f};                    ///< translation xyz
};

/// A node's motion as the rows of [R | g + b - R g], R the rotation of q / |q| (matches EdAffine
/// in warp.glsl). The kernels warp with these; the Jacobians use GpuNode's q and g.
struct GpuNodeAffine {
  glm::vec4 rows[3];
};
GpuNodeAffine node_affine(const GpuNode& node);
std::vector<GpuNodeAffine> node_affines(std::span<const GpuNode> nodes);

/// A rigid transform: unit quaternion (x, y, z, w) and translation.
struct Rigid {
  glm::vec4 q{0.0f, 0.0f, 0.0f, 1.0f};
  glm::vec3 t{0.0f};
};

/// Surfels, structure of arrays, as on the device.
struct SurfelArrays {
  std::vector<glm::vec4> positions;  ///< xyz (m, current camera frame), radius (m)
  std::vector<glm::vec4> normals;    ///< xyz (unit), confidence
  std::vector<glm::vec4> colours;    ///< rgb (linear 0-1), frame last seen
  std::vector<glm::uvec4> node_ids;  ///< 4 ED nodes
  std::vector<glm::vec4> weights;    ///< skinning weights, sum 1
  /// Semantic scores: class_groups vec4s per surfel (classes 4g .. 4g + 3), summing to 1; empty
  /// when the frames carry no semantics (class_groups 0).
  std::uint32_t class_groups = 0;
  std::vector<glm::vec4> scores;
  std::size_t size() const { return positions.size(); }
  void resize(std::size_t n);
};

/// Semantic scores: up to 8 classes per surfel / pixel as 2 groups of 4 (glm::vec4).
inline constexpr std::uint32_t kMaxClassGroups = 2;
inline constexpr std::uint32_t kMaxClasses = 4 * kMaxClassGroups;
/// vec4 groups needed for `classes` class scores (0 for 0).
constexpr std::uint32_t class_groups_for(std::uint32_t classes) {
  return (classes + 3) / 4;
}
using ClassScores = std::array<glm::vec4, kMaxClassGroups>;

/// "No surfel" in index maps.
inline constexpr std::uint32_t kNoSurfel = 0xffffffffu;

/// Warp of one surfel (eqs. 1-2): p~ = T_g sum_k w_k [R_k (p - g_k) + g_k + b_k],
/// n~ = R_g normalise(sum_k w_k R_k n). Shared by the references.
void warp_surfel(const Rigid& global, std::span<const GpuNode> nodes, const glm::vec4& position,
                 const glm::vec4& normal, const glm::uvec4& ids, const glm::vec4& weights,
                 glm::vec3& out_position, glm::vec3& out_normal, glm::vec3* pre_global = nullptr);

/// One solver row (icp_terms' 48-float layout) for a residual whose derivative with respect to
/// the warped point is `a`; y is the node blend before T_g (see warp_surfel). Shared by the
/// ICP and morph references; mirrors shaders/include/jacobian_rows.glsl.
void write_jacobian_row(float* row, float residual, const glm::vec3& a, const Rigid& global,
                        std::span<const GpuNode> nodes, const glm::vec4& position,
                        const glm::vec3& y, const glm::uvec4& ids, const glm::vec4& weights);

/// Floats per solver row and their layout (see shaders/include/jacobian_rows.glsl): every term
/// (ICP, morph, render) writes rows of this shape.
inline constexpr std::uint32_t kIcpRowFloats = 48;
/// An energy term's rows at one linearisation point.
struct TermRows {
  std::vector<float> rows;  ///< row_count * kIcpRowFloats
  double cost = 0;          ///< sum of r^2
  std::uint32_t count = 0;  ///< valid residuals (ICP: correspondences)
};

// --- device views: what the kernels bind, by name --------------------------------------------

/// The surfel model on the device (SurfelArrays' buffers, `count` surfels).
struct SurfelBuffers {
  std::uint32_t count = 0;
  const engine::Buffer* positions = nullptr;  ///< vec4: xyz (m), radius
  const engine::Buffer* normals = nullptr;    ///< vec4: xyz, confidence
  const engine::Buffer* colours = nullptr;    ///< vec4: rgb, frame last seen
  const engine::Buffer* node_ids = nullptr;   ///< uvec4
  const engine::Buffer* weights = nullptr;    ///< vec4
  std::uint32_t class_groups = 0;             ///< 0: no scores
  const engine::Buffer* scores = nullptr;     ///< class_groups vec4s per surfel
};

/// The deformation being evaluated: T_g and the node tables (GpuNode, GpuNodeAffine per node).
struct NodeTables {
  Rigid global;
  const engine::Buffer* nodes = nullptr;
  const engine::Buffer* affines = nullptr;
};

/// A preprocessed frame on the device, one entry per pixel (camera frame).
struct FrameMaps {
  const engine::Image* points = nullptr;      ///< rgba32f: xyz (m), w = 1 where valid
  const engine::Image* normals = nullptr;     ///< rgba32f
  const engine::Image* attributes = nullptr;  ///< rgba32f: radius, confidence
  const engine::Buffer* colours = nullptr;    ///< vec4: rgb
  const engine::Buffer* excluded = nullptr;   ///< uint: 1 = masked (tool, border)
  const engine::Buffer* labels = nullptr;     ///< uint: class id
  std::uint32_t class_groups = 0;             ///< 0: this frame has no semantics
  const engine::Buffer* scores = nullptr;     ///< class_groups vec4s per pixel
};

}  // namespace semsuper::tracker
