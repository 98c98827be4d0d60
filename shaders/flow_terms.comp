#version 460
// flow_terms: ED nodes in uniform buffers (graphs of up to 1024 nodes). The kernel itself is
// shaders/include/flow_terms.glsl.
#extension GL_GOOGLE_include_directive : require
#include "flow_terms.glsl"
