// Shared by the render-loss kernels; mirrored by tracker/src/render_loss_reference.cpp.
#ifndef SEMSUPER_RENDER_LOSS_GLSL
#define SEMSUPER_RENDER_LOSS_GLSL

const int RL_BUCKET_RADIUS = 2;  // a pixel blends the bucket surfels of its 5 x 5 neighbourhood

vec2 rl_project(vec4 K, vec3 x) {
  return vec2(K.x * x.x / x.z + K.z, K.y * x.y / x.z + K.w);
}

#endif
