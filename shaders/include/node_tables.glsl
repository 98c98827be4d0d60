// ED node tables (EdNode, EdAffine; 48 bytes each, the same stride in std140 and std430).
// Kernels read them from uniform buffers, which lavapipe serves about 3x faster than storage
// buffers (warp_surfels on lab: 83 -> 28 ms; LAVAPIPE.md), for graphs of up to
// SS_MAX_UNIFORM_NODES nodes (48 KiB, under the 64 KiB uniform range GPUs guarantee). Each such
// kernel has a *_many twin that defines SS_NODES_IN_STORAGE for larger graphs.
#ifndef SEMSUPER_NODE_TABLES_GLSL
#define SEMSUPER_NODE_TABLES_GLSL

#define SS_MAX_UNIFORM_NODES 1024

#ifdef SS_NODES_IN_STORAGE
#define SS_NODE_TABLE(index, Block, Type, name) \
  layout(set = 0, binding = index, std430) readonly buffer Block { Type name[]; };
#else
#define SS_NODE_TABLE(index, Block, Type, name) \
  layout(set = 0, binding = index, std140) uniform Block { Type name[SS_MAX_UNIFORM_NODES]; };
#endif

#endif
