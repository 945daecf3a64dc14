#pragma once
// Squared L2 distances of float rows by explicit 16-lane accumulators, for
// EuclideanDistance. Lane l of a pair's accumulator sums (a_k - b_k)^2 over
// k = l (mod 16) in order of k; lane_sums() then folds the 16 lanes by one
// fixed tree. Every pair goes through the same operations whatever its place
// in a block, so equal pairs give bitwise equal sums (ties stay ties), a zero
// difference gives exactly 0, and (a, b) equals (b, a) bitwise.
// They run where active_isa() is avx512 (every function carries
// MSSPLACE_TARGET_AVX512, core/isa.hpp); elsewhere, or without vector extensions
// (MSSPLACE_VECTOR_EXT 0, core/simd.hpp), EuclideanDistance keeps its Eigen loop.
#include <algorithm>
#include <cmath>
#include <cstring>
#include <utility>

#include "mssplace/core/simd.hpp"

#if MSSPLACE_VECTOR_EXT
namespace mssplace::detail {

using simd::f32x16;

/// s[p] = sum of the lanes of a[p] by one tree for every p: each step adds lane
/// l + h to lane l of each accumulator, h = 8, 4, 2, 1.
MSSPLACE_TARGET_AVX512 inline f32x16 lane_sums(const f32x16 (&a)[16]) {
  f32x16 b[8], c[4], e[2];
  for (int m = 0; m < 8; ++m)
    b[m] = __builtin_shufflevector(a[2 * m], a[2 * m + 1], 0, 1, 2, 3, 4, 5, 6, 7, 16, 17, 18, 19, 20, 21, 22, 23) +
           __builtin_shufflevector(a[2 * m], a[2 * m + 1], 8, 9, 10, 11, 12, 13, 14, 15, 24, 25, 26, 27, 28, 29, 30, 31);
  for (int m = 0; m < 4; ++m)
    c[m] = __builtin_shufflevector(b[2 * m], b[2 * m + 1], 0, 1, 2, 3, 8, 9, 10, 11, 16, 17, 18, 19, 24, 25, 26, 27) +
           __builtin_shufflevector(b[2 * m], b[2 * m + 1], 4, 5, 6, 7, 12, 13, 14, 15, 20, 21, 22, 23, 28, 29, 30, 31);
  for (int m = 0; m < 2; ++m)
    e[m] = __builtin_shufflevector(c[2 * m], c[2 * m + 1], 0, 1, 4, 5, 8, 9, 12, 13, 16, 17, 20, 21, 24, 25, 28, 29) +
           __builtin_shufflevector(c[2 * m], c[2 * m + 1], 2, 3, 6, 7, 10, 11, 14, 15, 18, 19, 22, 23, 26, 27, 30, 31);
  return __builtin_shufflevector(e[0], e[1], 0, 2, 4, 6, 8, 10, 12, 14, 16, 18, 20, 22, 24, 26, 28, 30) +
         __builtin_shufflevector(e[0], e[1], 1, 3, 5, 7, 9, 11, 13, 15, 17, 19, 21, 23, 25, 27, 29, 31);
}

/// out[4r + c] = ||a[r] - b[c]||^2 for rows of length d (a 4 x 4 block of the
/// matrix: 8 loads per 16 lanes of 16 pairs).
MSSPLACE_TARGET_AVX512 inline void step_4x4(f32x16 (&acc)[16], const float* const (&a)[4], const float* const (&b)[4],
                                             index_t k, index_t n) {
  f32x16 va[4], vb[4];
  for (int r = 0; r < 4; ++r) va[r] = simd::load(a[r] + k, n), vb[r] = simd::load(b[r] + k, n);
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) {
      const f32x16 t = va[r] - vb[c];
      acc[4 * r + c] += t * t;
    }
}
MSSPLACE_TARGET_AVX512 inline void squared_distances_4x4(const float* const (&a)[4], const float* const (&b)[4],
                                                         index_t d, float* out) {
  f32x16 acc[16] = {};
  index_t k = 0;
  for (; k + 16 <= d; k += 16) step_4x4(acc, a, b, k, 16);
  if (k < d) step_4x4(acc, a, b, k, d - k);
  const f32x16 s = lane_sums(acc);
  std::memcpy(out, &s, sizeof s);
}

/// out[p] = ||a[p] - b[p]||^2 for 16 independent pairs, by the same per-pair
/// operations as squared_distances_4x4 (so a pair's value matches the matrix).
/// Four pairs at a time run through all of d: 8 row pointers stay in registers.
MSSPLACE_TARGET_AVX512 inline void step_16(f32x16 (&acc)[16], const float* const (&a)[16], const float* const (&b)[16],
                                            int g, index_t k, index_t n) {
  for (int p = g; p < g + 4; ++p) {
    const f32x16 t = simd::load(a[p] + k, n) - simd::load(b[p] + k, n);
    acc[p] += t * t;
  }
}
MSSPLACE_TARGET_AVX512 inline void squared_distances_16(const float* const (&a)[16], const float* const (&b)[16],
                                                        index_t d, float* out) {
  f32x16 acc[16] = {};
  for (int g = 0; g < 16; g += 4) {
    index_t k = 0;
    for (; k + 16 <= d; k += 16) step_16(acc, a, b, g, k, 16);
    if (k < d) step_16(acc, a, b, g, k, d - k);
  }
  const f32x16 s = lane_sums(acc);
  std::memcpy(out, &s, sizeof s);
}

/// p[k] = sqrt(p[k]), correctly rounded in every lane (Eigen's float sqrt under
/// EIGEN_FAST_MATH is an approximation on AVX-512, and would differ between a
/// vector body and its scalar tail: a bitwise symmetric matrix would not stay so).
MSSPLACE_TARGET_AVX512 inline void sqrt_in_place(float* p, index_t n) {
  index_t k = 0;
  // (maskz: _mm512_sqrt_ps trips GCC 12's -Wmaybe-uninitialized on its own undefined operand)
  for (; k + 16 <= n; k += 16) _mm512_storeu_ps(p + k, _mm512_maskz_sqrt_ps(0xFFFF, _mm512_loadu_ps(p + k)));
  for (; k < n; ++k) p[k] = std::sqrt(p[k]);
}

/// up[4r + q] = s[4r + q] (rows of 4 at up + r * ld) and lo[q * ld + r] = s[4r + q]
/// (the mirror block below the diagonal), by 128-bit stores.
MSSPLACE_TARGET_AVX512 inline void store_4x4_and_transpose(const float* s, float* up, float* lo, index_t ld) {
  __m128 r0 = _mm_loadu_ps(s), r1 = _mm_loadu_ps(s + 4), r2 = _mm_loadu_ps(s + 8), r3 = _mm_loadu_ps(s + 12);
  _mm_storeu_ps(up, r0), _mm_storeu_ps(up + ld, r1), _mm_storeu_ps(up + 2 * ld, r2), _mm_storeu_ps(up + 3 * ld, r3);
  _MM_TRANSPOSE4_PS(r0, r1, r2, r3);
  _mm_storeu_ps(lo, r0), _mm_storeu_ps(lo + ld, r1), _mm_storeu_ps(lo + 2 * ld, r2), _mm_storeu_ps(lo + 3 * ld, r3);
}

/// Block rows bi of the 4 x 4 blocks on and above the diagonal of the [b, b]
/// distance matrix o of rows x (b x d), mirrored below it (bitwise symmetric);
/// each block's 16 square roots in one vector. Rows past b repeat row b - 1 and
/// their results are dropped.
MSSPLACE_TARGET_AVX512 inline void distance_block_row(const float* xp, index_t b, index_t d, index_t bi, float* o) {
  const index_t i0 = 4 * bi;
  const float* a[4];
  for (int r = 0; r < 4; ++r) a[r] = xp + std::min<index_t>(i0 + r, b - 1) * d;
  for (index_t j0 = i0; j0 < b; j0 += 4) {
    const float* c[4];
    for (int r = 0; r < 4; ++r) c[r] = xp + std::min<index_t>(j0 + r, b - 1) * d;
    float s[16];
    squared_distances_4x4(a, c, d, s);
    sqrt_in_place(s, 16);
    if (j0 != i0 && j0 + 4 <= b) {  // a whole block off the diagonal: four rows and their mirror
      store_4x4_and_transpose(s, o + i0 * b + j0, o + j0 * b + i0, b);
      continue;
    }
    for (index_t r = 0; r < 4 && i0 + r < b; ++r)
      for (index_t q = std::max<index_t>(0, i0 + r - j0); q < 4 && j0 + q < b; ++q)
        o[(i0 + r) * b + j0 + q] = o[(j0 + q) * b + i0 + r] = s[4 * r + q];
  }
}

/// out[t] = ||x_{i_t} - x_{j_t}|| (rows of length d), 16 pairs at a time through
/// the matrix kernel's per-pair operations.
MSSPLACE_TARGET_AVX512 inline void pair_distances(const float* xp, index_t d, const index_t* i, const index_t* j,
                                                  index_t k, float* out) {
  for (index_t t0 = 0; t0 < k; t0 += 16) {
    const float* a[16];
    const float* b[16];
    for (index_t p = 0; p < 16; ++p) {
      const index_t t = std::min(t0 + p, k - 1);  // past k: repeat, dropped
      a[p] = xp + i[t] * d;
      b[p] = xp + j[t] * d;
    }
    float s[16];
    squared_distances_16(a, b, d, s);
    for (index_t p = 0; p < 16 && t0 + p < k; ++p) out[t0 + p] = std::sqrt(s[p]);
  }
}

/// Columns [e0, e0 + 16 chunks) of gr += sum over (other, s) in [lo, hi) of
/// s (xr - x_other): chunks registers across the row's pairs (independent add
/// chains), one load and store of the gradient per 16 columns; n lanes (<= 16).
template <int chunks>
MSSPLACE_TARGET_AVX512 inline void gather_columns(float* gr, const float* xr, const float* x, index_t dim,
                                                  const std::pair<index_t, float>* lo,
                                                  const std::pair<index_t, float>* hi, index_t e0, index_t n) {
  f32x16 acc[chunks], xe[chunks];
  for (int c = 0; c < chunks; ++c) acc[c] = simd::load(gr + e0 + 16 * c, n), xe[c] = simd::load(xr + e0 + 16 * c, n);
  for (auto* p = lo; p != hi; ++p) {
    const float* xo = x + p->first * dim + e0;
    for (int c = 0; c < chunks; ++c) acc[c] += p->second * (xe[c] - simd::load(xo + 16 * c, n));
  }
  for (int c = 0; c < chunks; ++c) std::memcpy(gr + e0 + 16 * c, &acc[c], static_cast<std::size_t>(n) * sizeof(float));
}

/// One gradient row: 64 columns at a time, then 16 (the last ones masked).
MSSPLACE_TARGET_AVX512 inline void gather_row(float* gr, const float* xr, const float* x, index_t dim,
                                              const std::pair<index_t, float>* lo,
                                              const std::pair<index_t, float>* hi) {
  index_t e0 = 0;
  for (; e0 + 64 <= dim; e0 += 64) gather_columns<4>(gr, xr, x, dim, lo, hi, e0, 16);
  for (; e0 < dim; e0 += 16) gather_columns<1>(gr, xr, x, dim, lo, hi, e0, std::min<index_t>(16, dim - e0));
}

}  // namespace mssplace::detail
#endif
