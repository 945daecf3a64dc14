#pragma once
// Fixed-width vectors for the few kernels that need lane-exact control
// (which lanes add up in which order), by GCC/Clang vector extensions: 16 floats,
// one AVX-512 register. MSSPLACE_VECTOR_EXT is 1 on x86-64 GCC >= 12 or Clang
// (which have __builtin_shufflevector), in every build: the functions here and
// their callers carry MSSPLACE_TARGET_AVX512 (core/isa.hpp) and run only where
// active_isa() is avx512; elsewhere callers keep their portable path. (No
// lambdas over these vectors: a lambda would not inherit the target attribute.)
#include <cstring>

#include "mssplace/core/isa.hpp"
#include "mssplace/core/shape.hpp"

#if MSSPLACE_X86_DISPATCH && (defined(__clang__) || (defined(__GNUC__) && __GNUC__ >= 12))
#define MSSPLACE_VECTOR_EXT 1
#include <immintrin.h>
#else
#define MSSPLACE_VECTOR_EXT 0
#endif

#if MSSPLACE_VECTOR_EXT
namespace mssplace::simd {

using f32x16 = float __attribute__((vector_size(64)));
using i32x16 = int __attribute__((vector_size(64)));

/// Lanes [0, n) from p (n <= 16), the rest 0.
MSSPLACE_TARGET_AVX512 inline f32x16 load(const float* p, index_t n = 16) {
  f32x16 v{};
  std::memcpy(&v, p, static_cast<std::size_t>(n) * sizeof(float));
  return v;
}

/// 16 bytes as 16 int lanes: -1 where the byte is non-zero, else 0. (By the
/// intrinsic: GCC 12 builds the generic widening through the stack, a
/// store-forwarding stall; maskz, as the plain form trips -Wmaybe-uninitialized.)
MSSPLACE_TARGET_AVX512 inline i32x16 load_flags(const unsigned char* p) {
  const __m512i w = _mm512_maskz_cvtepu8_epi32(0xFFFF, _mm_loadu_si128(reinterpret_cast<const __m128i*>(p)));
  return reinterpret_cast<i32x16>(w) != 0;
}

// The 16 lanes folded by halves, quarters, ... (a fixed tree) with max, min or |.
#define MSSPLACE_SIMD_FOLD(v, OP)                                                                            \
  v = OP(v, __builtin_shufflevector(v, v, 8, 9, 10, 11, 12, 13, 14, 15, 0, 1, 2, 3, 4, 5, 6, 7));            \
  v = OP(v, __builtin_shufflevector(v, v, 4, 5, 6, 7, 0, 1, 2, 3, 12, 13, 14, 15, 8, 9, 10, 11));            \
  v = OP(v, __builtin_shufflevector(v, v, 2, 3, 0, 1, 6, 7, 4, 5, 10, 11, 8, 9, 14, 15, 12, 13));            \
  v = OP(v, __builtin_shufflevector(v, v, 1, 0, 3, 2, 5, 4, 7, 6, 9, 8, 11, 10, 13, 12, 15, 14));
#define MSSPLACE_SIMD_MAX(x, y) ((x) > (y) ? (x) : (y))
#define MSSPLACE_SIMD_MIN(x, y) ((x) < (y) ? (x) : (y))
#define MSSPLACE_SIMD_OR(x, y) ((x) | (y))

/// The lanes' max, min (floats or ints) and bitwise or.
MSSPLACE_TARGET_AVX512 inline float reduce_max(f32x16 v) {
  MSSPLACE_SIMD_FOLD(v, MSSPLACE_SIMD_MAX)
  return v[0];
}
MSSPLACE_TARGET_AVX512 inline float reduce_min(f32x16 v) {
  MSSPLACE_SIMD_FOLD(v, MSSPLACE_SIMD_MIN)
  return v[0];
}
MSSPLACE_TARGET_AVX512 inline int reduce_min(i32x16 v) {
  MSSPLACE_SIMD_FOLD(v, MSSPLACE_SIMD_MIN)
  return v[0];
}
MSSPLACE_TARGET_AVX512 inline int reduce_or(i32x16 v) {
  MSSPLACE_SIMD_FOLD(v, MSSPLACE_SIMD_OR)
  return v[0];
}
#undef MSSPLACE_SIMD_FOLD
#undef MSSPLACE_SIMD_MAX
#undef MSSPLACE_SIMD_MIN
#undef MSSPLACE_SIMD_OR

}  // namespace mssplace::simd
#endif
