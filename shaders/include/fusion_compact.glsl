// The passes of fusion_compact_surfels.comp and fusion_compact_pixels.comp: order-preserving
// compaction by a prefix sum over runs. Each invocation owns a run of run_length consecutive
// elements: pass 0 counts the selected elements of its run, pass 1 (one invocation) turns the
// counts into exclusive offsets, pass 2 walks its run again and gives each selected element the
// next place from its run's offset. No shared memory or barriers (slow on lavapipe, where a
// workgroup scan cost ~10x these passes) and integer sums only, so the result is the CPU
// reference's sequential order on every run and device.
#ifndef SEMSUPER_FUSION_COMPACT_GLSL
#define SEMSUPER_FUSION_COMPACT_GLSL

// Pass 1: BUF[FIRST .. FIRST + RUNS) -> exclusive offsets, the total at BUF[FIRST + RUNS].
#define COMPACT_SCAN_COUNTS(BUF, FIRST, RUNS)  \
  if (gl_GlobalInvocationID.x == 0u) {         \
    uint sum_ = 0u;                            \
    for (uint r_ = 0u; r_ < (RUNS); ++r_) {    \
      const uint c_ = BUF[(FIRST) + r_];       \
      BUF[(FIRST) + r_] = sum_;                \
      sum_ += c_;                              \
    }                                          \
    BUF[(FIRST) + (RUNS)] = sum_;              \
  }

#endif
