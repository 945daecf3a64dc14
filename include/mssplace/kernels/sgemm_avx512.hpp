#pragma once
// Single-threaded AVX-512 SGEMM for the GEMMs that run inside a parallel region
// (the Winograd conv's per-tile-block products: every thread its own images).
// Why our own: OpenBLAS runs its AVX2 (Haswell) kernels wherever its CPU table
// or OPENBLAS_CORETYPE says so (kernels/blas.hpp), and there an AVX-512 CPU
// does half the work per instruction it could. Row-major
//   C[M, N] = alpha op(A) op(B) + beta C   (beta = 0: C is not read),
// blocked as BLIS does on one core: a K-block of op(A) packed into MR-row strips
// (k-major, so each step broadcasts MR values), a 32-column strip of op(B)
// packed k-major (two registers per k), an MR x 32 register tile of C
// accumulated over the K-block (MR x 2 = 24 accumulators: enough independent
// FMAs to cover their latency on two FMA pipes). Edges are zero-padded in the
// packs and masked in the stores.
// Every function carries MSSPLACE_TARGET_AVX512 (core/isa.hpp), so the kernel
// is compiled into every x86-64 build and runs where active_isa() is avx512; in a
// -march=native build on an AVX-512 CPU the attribute adds nothing.
#include <algorithm>
#include <cstring>

#include "mssplace/core/isa.hpp"
#include "mssplace/core/shape.hpp"
#include "mssplace/kernels/sgemm_blocked.hpp"

#if MSSPLACE_X86_DISPATCH
#include <immintrin.h>

namespace mssplace::kernels::avx512 {

inline constexpr index_t MR = 12, NR = 32, KC = 384, MC = 240;  // A block of MC x KC: 360 KB, L2-resident

/// r[c] = column c of the 16 x 16 block whose rows are r[0..15] (unpack within
/// 128-bit lanes to 4 x 4 blocks, then a 4 x 4 transpose of the lanes).
MSSPLACE_TARGET_AVX512 inline void transpose16(__m512 (&r)[16]) {
  __m512 t[16];
  for (int i = 0; i < 16; i += 4) {
    t[i] = _mm512_unpacklo_ps(r[i], r[i + 1]), t[i + 1] = _mm512_unpackhi_ps(r[i], r[i + 1]);
    t[i + 2] = _mm512_unpacklo_ps(r[i + 2], r[i + 3]), t[i + 3] = _mm512_unpackhi_ps(r[i + 2], r[i + 3]);
  }
  __m512 x[16];  // x[4i + c], lane L: rows 4i..4i+3 of column 4L + c
  for (int i = 0; i < 16; i += 4) {
    // (no lambda here: a lambda would not inherit the target attribute)
    const __m512d d0 = _mm512_castps_pd(t[i]), d1 = _mm512_castps_pd(t[i + 1]), d2 = _mm512_castps_pd(t[i + 2]),
                  d3 = _mm512_castps_pd(t[i + 3]);
    x[i] = _mm512_castpd_ps(_mm512_unpacklo_pd(d0, d2));
    x[i + 1] = _mm512_castpd_ps(_mm512_unpackhi_pd(d0, d2));
    x[i + 2] = _mm512_castpd_ps(_mm512_unpacklo_pd(d1, d3));
    x[i + 3] = _mm512_castpd_ps(_mm512_unpackhi_pd(d1, d3));
  }
  for (int c = 0; c < 4; ++c) {
    const __m512 p0 = _mm512_shuffle_f32x4(x[c], x[4 + c], 0x44), p1 = _mm512_shuffle_f32x4(x[c], x[4 + c], 0xEE);
    const __m512 p2 = _mm512_shuffle_f32x4(x[8 + c], x[12 + c], 0x44),
                 p3 = _mm512_shuffle_f32x4(x[8 + c], x[12 + c], 0xEE);
    r[c] = _mm512_shuffle_f32x4(p0, p2, 0x88), r[4 + c] = _mm512_shuffle_f32x4(p0, p2, 0xDD);
    r[8 + c] = _mm512_shuffle_f32x4(p1, p3, 0x88), r[12 + c] = _mm512_shuffle_f32x4(p1, p3, 0xDD);
  }
}

MSSPLACE_TARGET_AVX512 inline __mmask16 first_lanes(index_t n) { return n >= 16 ? __mmask16(0xFFFF) : __mmask16((1u << n) - 1); }

/// dst[k * stride + q] = src[q * lds + k] for q < rows (zero for rows <= q < width),
/// k < kc: rows of a row-major matrix become k-major columns, 16 x 16 at a time.
[[gnu::always_inline]] MSSPLACE_TARGET_AVX512 inline void pack_transposed(const float* src, index_t lds, index_t rows, index_t width, index_t kc, float* dst,
                            index_t stride) {
  for (index_t k0 = 0; k0 < kc; k0 += 16) {
    const index_t kn = std::min<index_t>(16, kc - k0);
    const __mmask16 mk = first_lanes(kn), mq = first_lanes(width);
    __m512 r[16];
    for (index_t q = 0; q < 16; ++q)
      r[q] = q < rows ? _mm512_maskz_loadu_ps(mk, src + q * lds + k0) : _mm512_setzero_ps();
    transpose16(r);
    for (index_t k = 0; k < kn; ++k) _mm512_mask_storeu_ps(dst + (k0 + k) * stride, mq, r[k]);
  }
}

/// C[0..mr) x [0..nr) = alpha * (Ap strip . Bp) + beta * C (beta = 0: C not read),
/// with NV = 2 registers per row (nr <= 32) or, for a narrow last strip, NV = 1
/// (nr <= 16: half the FMAs; 12 chains still cover the FMA latency). Row k of the
/// strip is at Bp + k ldbp: NR when packed, B's own row stride when read in place.
template <int NV>
[[gnu::noinline]] MSSPLACE_TARGET_AVX512 void micro_kernel(index_t kc, const float* Ap, const float* Bp, index_t ldbp,
                                                           float* C, index_t ldc, index_t mr, index_t nr, float alpha,
                                                           float beta) {
  __m512 acc[MR][NV];
#pragma GCC unroll 12
  for (int r = 0; r < MR; ++r)
    for (int v = 0; v < NV; ++v) acc[r][v] = _mm512_setzero_ps();
  for (index_t k = 0; k < kc; ++k) {
    __m512 b[NV];
    for (int v = 0; v < NV; ++v) b[v] = _mm512_loadu_ps(Bp + k * ldbp + 16 * v);
    const float* a = Ap + k * MR;
#pragma GCC unroll 12
    for (int r = 0; r < MR; ++r) {
      const __m512 av = _mm512_set1_ps(a[r]);
      for (int v = 0; v < NV; ++v) acc[r][v] = _mm512_fmadd_ps(av, b[v], acc[r][v]);
    }
  }
  __mmask16 m[NV];
  for (int v = 0; v < NV; ++v) m[v] = nr > 16 * v ? first_lanes(nr - 16 * v) : __mmask16(0);
  const __m512 va = _mm512_set1_ps(alpha), vb = _mm512_set1_ps(beta);
#pragma GCC unroll 12
  for (int r = 0; r < MR; ++r) {
    if (r >= mr) break;
    float* c = C + r * ldc;
    for (int v = 0; v < NV; ++v) {
      __m512 y = _mm512_mul_ps(va, acc[r][v]);
      if (beta != 0.0f) y = _mm512_fmadd_ps(vb, _mm512_maskz_loadu_ps(m[v], c + 16 * v), y);
      _mm512_mask_storeu_ps(c + 16 * v, m[v], y);
    }
  }
}

/// The blocked driver's kernel (kernels/sgemm_blocked.hpp): sizes, packing and the register tile.
struct Kernel {
  static constexpr index_t mr = MR, nr = NR, kc = KC, mc = MC;

  /// Ap[s][k][r] = op(A)(s*MR + r, k0 + k) for k < kc, zero for rows past M.
  MSSPLACE_TARGET_AVX512 static void pack_a(bool ta, index_t M, index_t k0, index_t kc, const float* A, index_t lda,
                                            float* Ap) {
    for (index_t i0 = 0; i0 < M; i0 += MR) {
      const index_t mr = std::min(MR, M - i0);
      float* dst = Ap + i0 * kc;
      if (ta) {  // op(A)(i, k) = A[k][i]: each k's MR values are contiguous
        const __mmask16 m = first_lanes(mr);
        for (index_t k = 0; k < kc; ++k)
          _mm512_mask_storeu_ps(dst + k * MR, first_lanes(MR), _mm512_maskz_loadu_ps(m, A + (k0 + k) * lda + i0));
      } else {  // op(A)(i, k) = A[i][k]: the strip's rows, transposed
        pack_transposed(A + i0 * lda + k0, lda, mr, MR, kc, dst, MR);
      }
    }
  }

  /// Bp[k][j] = op(B)(k0 + k, j0 + j) for k < kc, j < 32, zero past N.
  MSSPLACE_TARGET_AVX512 static void pack_b(bool tb, index_t N, index_t k0, index_t kc, index_t j0, const float* B,
                                            index_t ldb, float* Bp) {
    const index_t nr = std::min(NR, N - j0);
    if (!tb) {  // rows of B: two (masked) vector copies per k
      const __mmask16 m0 = first_lanes(nr), m1 = nr > 16 ? first_lanes(nr - 16) : __mmask16(0);
      for (index_t k = 0; k < kc; ++k) {
        const float* src = B + (k0 + k) * ldb + j0;
        _mm512_storeu_ps(Bp + k * NR, _mm512_maskz_loadu_ps(m0, src));
        _mm512_storeu_ps(Bp + k * NR + 16, _mm512_maskz_loadu_ps(m1, src + 16));
      }
    } else {  // op(B)(k, j) = B[j][k]: rows j of B, transposed, 16 columns of the pack at a time
      for (index_t h = 0; h < NR; h += 16)
        pack_transposed(B + (j0 + h) * ldb + k0, ldb, std::max<index_t>(0, std::min<index_t>(16, nr - h)), 16, kc,
                        Bp + h, NR);
    }
  }

  /// The MR x 32 tile, or MR x 16 for a last strip of at most 16 columns.
  static void micro(index_t kc, const float* Ap, const float* Bp, index_t ldbp, float* C, index_t ldc, index_t mr,
                    index_t nr, float alpha, float beta) {
    if (nr > 16)
      micro_kernel<2>(kc, Ap, Bp, ldbp, C, ldc, mr, nr, alpha, beta);
    else
      micro_kernel<1>(kc, Ap, Bp, ldbp, C, ldc, mr, nr, alpha, beta);
  }
};

/// C = alpha op(A) op(B) + beta C on one thread (see the file comment); only
/// where cpu_isa() is avx512.
inline void sgemm(bool ta, bool tb, index_t M, index_t N, index_t K, float alpha, const float* A, index_t lda,
                  const float* B, index_t ldb, float beta, float* C, index_t ldc) {
  blocked_sgemm<Kernel>(ta, tb, M, N, K, alpha, A, lda, B, ldb, beta, C, ldc);
}

}  // namespace mssplace::kernels::avx512
#endif
