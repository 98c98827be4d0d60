// Helpers shared by the compute kernels. Workgroup sizes are specialisation constants
// (constant_id 0, 1, 2), set by the C++ Kernel at pipeline creation.
#ifndef SEMSUPER_COMMON_GLSL
#define SEMSUPER_COMMON_GLSL

#define SS_LOCAL_SIZE_2D layout(local_size_x_id = 0, local_size_y_id = 1, local_size_z = 1) in;
#define SS_LOCAL_SIZE_1D layout(local_size_x_id = 0, local_size_y = 1, local_size_z = 1) in;

// Back-projection of pixel (u, v) at depth z with intrinsics (fx, fy, cx, cy).
vec3 backproject(vec4 intrinsics, vec2 uv, float z) {
  return vec3((uv.x - intrinsics.z) * z / intrinsics.x, (uv.y - intrinsics.w) * z / intrinsics.y, z);
}

#endif
