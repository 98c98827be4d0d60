#version 460
// splat_depth64: one pass with 64-bit atomics (devices that have them); the kernel is
// shaders/include/splat_depth.glsl.
#extension GL_GOOGLE_include_directive : require
#define SPLAT_DEPTH_INT64
#include "splat_depth.glsl"
