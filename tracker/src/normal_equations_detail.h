// Shared by the normal equations' assembly (normal_equations.cpp) and their solve
// (linear_solve.cpp): the vector type of the hot loops and the assembled blocks.
#pragma once
#include <Eigen/Core>

#include <cstdint>
#include <cstring>
#include <utility>
#include <vector>

#include "semsuper/tracker/solver.h"

namespace semsuper::tracker {

namespace detail {
// Four doubles (GCC / Clang vector extensions: one AVX register, two SSE2 ones where AVX is
// not there), for the hot loops' whole-vector arithmetic.
using V4 = double __attribute__((vector_size(32)));
// Unaligned loads and stores (V4s by reference: by value they would change the ABI).
inline void load4(V4& v, const double* p) {
  std::memcpy(&v, p, sizeof v);
}
inline void store4(double* p, const V4& v) {
  std::memcpy(p, &v, sizeof v);
}
// Eight doubles: a padded block row, one AVX-512 register (two AVX ones elsewhere). Lane for
// lane the arithmetic of two V4s, so the sums are the same bit for bit in either clone.
using V8 = double __attribute__((vector_size(64)));
inline void load8(V8& v, const double* p) {
  std::memcpy(&v, p, sizeof v);
}
inline void store8(double* p, const V8& v) {
  std::memcpy(p, &v, sizeof v);
}
// Four floats as doubles, in two vector instructions instead of four scalar conversions and
// inserts (the solver rows', the coarse prolongation's).
using F4 = float __attribute__((vector_size(16)));
inline void widen(V4& v, const float* p) {
  F4 f;
  std::memcpy(&f, p, sizeof f);
  v = __builtin_convertvector(f, V4);
}
}  // namespace detail
using detail::load4;
using detail::load8;
using detail::store4;
using detail::store8;
using detail::V4;
using detail::V8;
using detail::widen;

// AVX-512 and AVX2 / FMA clones of the hot loops, chosen at load time (x86-64 GCC / Clang); the
// AVX-512 one for its 32 vector registers (the CG product's accumulators spilled under AVX2's
// 16), its vectors still four doubles. Not under ThreadSanitizer: it instruments the clones'
// resolver, which runs before it starts.
#if defined(__x86_64__) && defined(__GNUC__) && !defined(__SANITIZE_THREAD__)
#define SEMSUPER_VECTOR_CLONES \
  __attribute__((target_clones("arch=x86-64-v4", "arch=x86-64-v3", "default")))
#else
#define SEMSUPER_VECTOR_CLONES
#endif

struct NormalEquations::Assembled {
  std::vector<std::pair<std::uint32_t, std::uint32_t>> pairs;  // (a, b), a <= b
  // 56 per pair: the 7x7 block row-major, each row padded to 8 (CG's product reads a row as
  // two vectors); diagonal blocks without their diagonal.
  std::vector<double> values;
  std::vector<std::int64_t> diagonal;  // per block: its (b, b) entry of `pairs`, -1 if none
  struct Stored {                      // the assembly's sort of the parts' blocks
    std::pair<std::uint32_t, std::uint32_t> key;
    const double* values;
  };
  std::vector<Stored> stored;
};

}  // namespace semsuper::tracker
