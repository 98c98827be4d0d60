#version 460
// splat_depth: two passes (depth, then index); the kernel is shaders/include/splat_depth.glsl.
#extension GL_GOOGLE_include_directive : require
#include "splat_depth.glsl"
