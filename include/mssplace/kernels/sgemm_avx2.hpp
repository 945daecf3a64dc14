#pragma once
// Single-threaded AVX2 + FMA SGEMM: the AVX2 path's kernel for the GEMMs that
// run inside a parallel region (see kernels/sgemm_avx512.hpp for why our own),
// used where active_isa() is avx2 and OpenBLAS is absent or runs AVX-512
// kernels the path must not use. Same blocking (kernels/sgemm_blocked.hpp) with
// a 6 x 16 register tile: 12 accumulators, 2 B vectors and 1 broadcast of the
// 16 ymm registers. Packing is plain C++ compiled for AVX2 (it is O(MK + KN) per
// block against O(MNK) FMAs); partial tiles go through a local tile.
#include <algorithm>
#include <cmath>

#include "mssplace/core/shape.hpp"
#include "mssplace/core/isa.hpp"
#include "mssplace/kernels/sgemm_blocked.hpp"

#if MSSPLACE_X86_DISPATCH
#include <immintrin.h>

namespace mssplace::kernels::avx2 {

inline constexpr index_t MR = 6, NR = 16, KC = 256, MC = 120;  // A block 120 x 256: 120 KB

/// The blocked driver's kernel (kernels/sgemm_blocked.hpp): sizes, packing and the register tile.
struct Kernel {
  static constexpr index_t mr = MR, nr = NR, kc = KC, mc = MC;

  /// Ap[s][k][r] = op(A)(s*MR + r, k0 + k) for k < kc, zero for rows past M.
  MSSPLACE_TARGET_AVX2 static void pack_a(bool ta, index_t M, index_t k0, index_t kc, const float* A, index_t lda,
                                          float* Ap) {
    for (index_t i0 = 0; i0 < M; i0 += MR) {
      const index_t mr = std::min(MR, M - i0);
      float* dst = Ap + i0 * kc;
      for (index_t k = 0; k < kc; ++k)
        for (index_t r = 0; r < MR; ++r)
          dst[k * MR + r] = r < mr ? (ta ? A[(k0 + k) * lda + i0 + r] : A[(i0 + r) * lda + k0 + k]) : 0.0f;
    }
  }

  /// Bp[k][j] = op(B)(k0 + k, j0 + j) for k < kc, j < 16, zero past N.
  MSSPLACE_TARGET_AVX2 static void pack_b(bool tb, index_t N, index_t k0, index_t kc, index_t j0, const float* B,
                                          index_t ldb, float* Bp) {
    const index_t nr = std::min(NR, N - j0);
    for (index_t k = 0; k < kc; ++k) {
      float* dst = Bp + k * NR;
      if (!tb) {
        const float* src = B + (k0 + k) * ldb + j0;
        for (index_t j = 0; j < NR; ++j) dst[j] = j < nr ? src[j] : 0.0f;
      } else {
        for (index_t j = 0; j < NR; ++j) dst[j] = j < nr ? B[(j0 + j) * ldb + k0 + k] : 0.0f;
      }
    }
  }

  /// C[0..mr) x [0..nr) = alpha * (Ap strip . Bp) + beta * C (beta = 0: C not read); row k
  /// of the strip at Bp + k ldbp (NR packed, B's row stride in place).
  [[gnu::noinline]] MSSPLACE_TARGET_AVX2 static void micro(index_t kc, const float* Ap, const float* Bp, index_t ldbp,
                                                           float* C, index_t ldc, index_t mr, index_t nr, float alpha,
                                                           float beta) {
    __m256 acc[MR][2];
    for (int r = 0; r < MR; ++r) acc[r][0] = _mm256_setzero_ps(), acc[r][1] = _mm256_setzero_ps();
    for (index_t k = 0; k < kc; ++k) {
      const __m256 b0 = _mm256_loadu_ps(Bp + k * ldbp), b1 = _mm256_loadu_ps(Bp + k * ldbp + 8);
      const float* a = Ap + k * MR;
#pragma GCC unroll 6
      for (int r = 0; r < MR; ++r) {
        const __m256 av = _mm256_broadcast_ss(a + r);
        acc[r][0] = _mm256_fmadd_ps(av, b0, acc[r][0]);
        acc[r][1] = _mm256_fmadd_ps(av, b1, acc[r][1]);
      }
    }
    const __m256 va = _mm256_set1_ps(alpha), vb = _mm256_set1_ps(beta);
    if (mr == MR && nr == NR) {
      for (int r = 0; r < MR; ++r)
        for (int v = 0; v < 2; ++v) {
          float* c = C + r * ldc + 8 * v;
          __m256 y = _mm256_mul_ps(va, acc[r][v]);
          if (beta != 0.0f) y = _mm256_fmadd_ps(vb, _mm256_loadu_ps(c), y);
          _mm256_storeu_ps(c, y);
        }
      return;
    }
    alignas(32) float tile[MR][NR];  // a partial tile: through memory, then only the valid part
    for (int r = 0; r < MR; ++r)
      for (int v = 0; v < 2; ++v) _mm256_store_ps(&tile[r][8 * v], _mm256_mul_ps(va, acc[r][v]));
    for (index_t r = 0; r < mr; ++r)
      for (index_t j = 0; j < nr; ++j) {
        float& c = C[r * ldc + j];
        c = beta != 0.0f ? std::fma(beta, c, tile[r][j]) : tile[r][j];
      }
  }
};

/// C = alpha op(A) op(B) + beta C on one thread; only where cpu_isa() is at least avx2.
inline void sgemm(bool ta, bool tb, index_t M, index_t N, index_t K, float alpha, const float* A, index_t lda,
                  const float* B, index_t ldb, float beta, float* C, index_t ldc) {
  blocked_sgemm<Kernel>(ta, tb, M, N, K, alpha, A, lda, B, ldb, beta, C, ldc);
}

}  // namespace mssplace::kernels::avx2
#endif
