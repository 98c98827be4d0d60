// The build embeds every shaders/*.comp, validated, behind a typed id; push-constant layouts
// agree between C++ and GLSL (std430) by construction.
#include <semsuper/kernel_params.h>
#include <catch2/catch.hpp>

#include <cstddef>
#include <set>
#include <string>

#include "semsuper/shaders/kernel_id.h"

using namespace semsuper;

TEST_CASE("every kernel is embedded with valid SPIR-V under its own name", "[shaders]") {
  const auto kernels = shaders::embedded_kernels();
  REQUIRE(kernels.size() == shaders::kernel_count);
  std::set<std::string> names;
  for (std::size_t i = 0; i < kernels.size(); ++i) {
    const auto& k = kernels[i];
    CAPTURE(k.name);
    CHECK(static_cast<std::size_t>(k.id) == i);
    CHECK(&shaders::embedded_kernel(k.id) == &k);
    REQUIRE(k.spirv.size() > 5);
    CHECK(k.spirv[0] == 0x07230203u);        // SPIR-V magic
    CHECK((k.spirv[1] >> 16) == 1);          // SPIR-V 1.x
    CHECK(((k.spirv[1] >> 8) & 0xff) == 5);  // 1.5 = Vulkan 1.2 target
    names.insert(std::string(k.name));
  }
  CHECK(names.size() == kernels.size());
  for (const char* expected : {"depth_to_points", "estimate_normals", "partial_sums"})
    CHECK(names.count(expected) == 1);
}

TEST_CASE("push-constant structs have the std430 layout", "[shaders]") {
  // vec4 members are 16-byte aligned in GLSL; SS_VEC_ALIGN makes C++ agree.
  STATIC_REQUIRE(alignof(gpu::CameraParams) == 16);
  STATIC_REQUIRE(sizeof(gpu::CameraParams) == 32);
  STATIC_REQUIRE(offsetof(gpu::CameraParams, width) == 16);
  STATIC_REQUIRE(offsetof(gpu::DepthToPointsParams, min_depth_m) == 32);
  STATIC_REQUIRE(sizeof(gpu::DepthToPointsParams) == 48);
  STATIC_REQUIRE(sizeof(gpu::EstimateNormalsParams) == 16);
  STATIC_REQUIRE(sizeof(gpu::PartialSumsParams) == 16);
}
