#version 460
// warp_surfels: ED nodes in uniform buffers (graphs of up to 1024 nodes). The kernel itself is
// shaders/include/warp_surfels.glsl.
#extension GL_GOOGLE_include_directive : require
#include "warp_surfels.glsl"
