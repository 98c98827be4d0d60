#version 460
// icp_terms: ED nodes in uniform buffers (graphs of up to 1024 nodes). The kernel itself is
// shaders/include/icp_terms.glsl.
#extension GL_GOOGLE_include_directive : require
#include "icp_terms.glsl"
