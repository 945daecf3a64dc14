#pragma once
// Fixed-width vectors for the few kernels that need lane-exact control
// (which lanes add up in which order), by GCC/Clang vector extensions.
// MSSPLACE_VECTOR_EXT is 1 only where AVX-512 is enabled (e.g. -march=native
// on an AVX-512 CPU): there 16 floats are one register. Elsewhere (GCC would
// split the vector and warns -Wpsabi about passing it by value) or without
// __builtin_shufflevector (GCC < 12) it is 0 and callers keep their portable path.
#include <cstring>

#include "mssplace/core/shape.hpp"

#if defined(__AVX512F__) && (defined(__clang__) || (defined(__GNUC__) && __GNUC__ >= 12))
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
inline f32x16 load(const float* p, index_t n = 16) {
  f32x16 v{};
  std::memcpy(&v, p, static_cast<std::size_t>(n) * sizeof(float));
  return v;
}

/// 16 bytes as 16 int lanes: -1 where the byte is non-zero, else 0. (By the
/// intrinsic: GCC 12 builds the generic widening through the stack, a
/// store-forwarding stall; maskz, as the plain form trips -Wmaybe-uninitialized.)
inline i32x16 load_flags(const unsigned char* p) {
  const __m512i w = _mm512_maskz_cvtepu8_epi32(0xFFFF, _mm_loadu_si128(reinterpret_cast<const __m128i*>(p)));
  return reinterpret_cast<i32x16>(w) != 0;
}

/// op folded over the 16 lanes of v (halves, quarters, ...), e.g. the lanes' max.
template <class V, class Op>
auto reduce(V v, Op op) {
  v = op(v, __builtin_shufflevector(v, v, 8, 9, 10, 11, 12, 13, 14, 15, 0, 1, 2, 3, 4, 5, 6, 7));
  v = op(v, __builtin_shufflevector(v, v, 4, 5, 6, 7, 0, 1, 2, 3, 12, 13, 14, 15, 8, 9, 10, 11));
  v = op(v, __builtin_shufflevector(v, v, 2, 3, 0, 1, 6, 7, 4, 5, 10, 11, 8, 9, 14, 15, 12, 13));
  v = op(v, __builtin_shufflevector(v, v, 1, 0, 3, 2, 5, 4, 7, 6, 9, 8, 11, 10, 13, 12, 15, 14));
  return v[0];
}

}  // namespace mssplace::simd
#endif
