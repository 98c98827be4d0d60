#version 460
// warp_surfels for graphs of more than 1024 nodes: ED nodes in storage buffers. The kernel itself
// is shaders/include/warp_surfels.glsl.
#extension GL_GOOGLE_include_directive : require
#define SS_NODES_IN_STORAGE 1
#include "warp_surfels.glsl"
