#version 460
// flow_terms for graphs of more than 1024 nodes: ED nodes in storage buffers. The kernel itself
// is shaders/include/flow_terms.glsl.
#extension GL_GOOGLE_include_directive : require
#define SS_NODES_IN_STORAGE 1
#include "flow_terms.glsl"
