#version 460
// icp_terms for graphs of more than 1024 nodes: ED nodes in storage buffers. The kernel itself
// is shaders/include/icp_terms.glsl.
#extension GL_GOOGLE_include_directive : require
#define SS_NODES_IN_STORAGE 1
#include "icp_terms.glsl"
