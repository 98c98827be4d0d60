// Shared by the render-loss kernels; mirrored by tracker/src/render_loss_reference.cpp.
#ifndef SEMSUPER_RENDER_LOSS_GLSL
#define SEMSUPER_RENDER_LOSS_GLSL

const int RL_BUCKET_RADIUS = 2;  // a pixel blends the bucket surfels of its 5 x 5 neighbourhood

// A surfel's grey value: the mean of its colour's channels.
float rl_grey(vec4 colour) {
  return (colour.r + colour.g + colour.b) / 3.0;
}

// A surfel's contribution at offset d from its projected centre, and its derivative with respect
// to the centre: w = exp(-|d|^2 / (2 sigma^2)), dw/du = w d / sigma^2.
float rl_weight(vec2 d, float sigma) {
  return exp(-dot(d, d) / (2.0 * sigma * sigma));
}

vec2 rl_project(vec4 K, vec3 x) {
  return vec2(K.x * x.x / x.z + K.z, K.y * x.y / x.z + K.w);
}

#endif
