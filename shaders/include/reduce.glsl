// Deterministic per-workgroup reduction: the pattern every solver kernel uses to produce its
// partial sums (J^T J, J^T r, cost, count). Each invocation accumulates REDUCE_WIDTH floats in
// registers; the workgroup adds them with subgroupAdd and a fixed-order sum over subgroups, and
// writes one row of REDUCE_WIDTH floats per workgroup. The host adds the rows in double, in index
// order. No float atomics: the result is bit-identical on every run on the same device.
//
// Before including, define REDUCE_WIDTH (a constant or specialisation constant, at most 128) and
// REDUCE_OUTPUT (a float[] buffer member). Every invocation of the workgroup must call
// reduce_workgroup, in uniform control flow (out-of-range invocations contribute zeros).
#ifndef SEMSUPER_REDUCE_GLSL
#define SEMSUPER_REDUCE_GLSL

#extension GL_KHR_shader_subgroup_basic : require
#extension GL_KHR_shader_subgroup_arithmetic : require

// Slots for up to 64 subgroups: a subgroup size of 4 or more with 256 invocations. The C++
// wrapper checks this against the device at pipeline creation.
const uint REDUCE_MAX_SUBGROUPS = 64;
shared float reduce_scratch[REDUCE_MAX_SUBGROUPS * REDUCE_WIDTH];

void reduce_workgroup(inout float acc[REDUCE_WIDTH], uint group_index) {
  for (uint k = 0; k < REDUCE_WIDTH; ++k) {
    float s = subgroupAdd(acc[k]);
    if (subgroupElect()) reduce_scratch[gl_SubgroupID * REDUCE_WIDTH + k] = s;
  }
  barrier();
  const uint invocations = gl_WorkGroupSize.x * gl_WorkGroupSize.y * gl_WorkGroupSize.z;
  for (uint k = gl_LocalInvocationIndex; k < REDUCE_WIDTH; k += invocations) {
    float total = 0.0;
    for (uint sg = 0; sg < gl_NumSubgroups; ++sg) total += reduce_scratch[sg * REDUCE_WIDTH + k];
    REDUCE_OUTPUT[group_index * REDUCE_WIDTH + k] = total;
  }
}

#endif
