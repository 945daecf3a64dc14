#pragma once
// The blocked single-threaded SGEMM loop shared by the AVX-512 and AVX2 kernels
// (kernels/sgemm_avx512.hpp, kernels/sgemm_avx2.hpp), as BLIS blocks on one core:
// for each K-block of KC, each MC-row block of op(A) is packed into mr-row strips,
// each nr-column strip of op(B) is packed k-major, and the kernel's mr x nr
// register tile of C accumulates one strip pair. A Kernel provides the sizes
// mr, nr, kc, mc and pack_a, pack_b, micro (which carry the target attribute:
// this loop only calls them). Row-major C[M, N] = alpha op(A) op(B) + beta C;
// beta = 0: C is not read.
#include <algorithm>
#include <cstdint>

#include "mssplace/core/shape.hpp"
#include "mssplace/core/tensor.hpp"

namespace mssplace::kernels {

/// Floats of op(A) [M, K] packed whole for Kernel (pack_a_whole): every K-block's strips.
template <class Kernel>
index_t packed_a_floats(index_t M, index_t K) {
  return (M + Kernel::mr - 1) / Kernel::mr * Kernel::mr * K;
}
/// Where blocked_sgemm reads the (k0, m0) block of a whole pack: K-block k0 starts at
/// Mpad k0 (each of its strips holds kc columns), its row block m0 at m0 kc within it.
template <class Kernel>
index_t packed_a_offset(index_t M, index_t K, index_t k0, index_t m0) {
  static_assert(Kernel::mc % Kernel::mr == 0, "Kernel: mc must be a multiple of mr");
  const index_t kc = std::min(Kernel::kc, K - k0);
  return (M + Kernel::mr - 1) / Kernel::mr * Kernel::mr * k0 + m0 * kc;
}
/// Packs all of op(A) [M, K] once, the way blocked_sgemm packs it block by block, for
/// products that reuse one A with many B (the Winograd conv's transformed weights).
template <class Kernel>
void pack_a_whole(bool ta, index_t M, index_t K, const float* A, index_t lda, float* Ap) {
  for (index_t k0 = 0; k0 < K; k0 += Kernel::kc)
    for (index_t m0 = 0; m0 < M; m0 += Kernel::mc)
      Kernel::pack_a(ta, std::min(Kernel::mc, M - m0), k0, std::min(Kernel::kc, K - k0), ta ? A + m0 : A + m0 * lda, lda,
                     Ap + packed_a_offset<Kernel>(M, K, k0, m0));
}

/// packed_a: op(A) packed whole by pack_a_whole (then A, lda and ta are not read), or null.
template <class Kernel>
void blocked_sgemm(bool ta, bool tb, index_t M, index_t N, index_t K, float alpha, const float* A, index_t lda,
                   const float* B, index_t ldb, float beta, float* C, index_t ldc, const float* packed_a = nullptr) {
  constexpr index_t MR = Kernel::mr, NR = Kernel::nr, KC = Kernel::kc, MC = Kernel::mc;
  if (M <= 0 || N <= 0) return;
  if (K <= 0) {  // C = beta C
    for (index_t i = 0; i < M; ++i)
      for (index_t j = 0; j < N; ++j) C[i * ldc + j] = beta == 0.0f ? 0.0f : beta * C[i * ldc + j];
    return;
  }
  // Row blocks of MC, except that an op(A) of up to 1.5 MC rows packed here is one block: then
  // each B strip is packed once instead of once per row block (the Winograd weight gradient at
  // 256 channels packed its B twice, the second time for 16 rows). Bits are unchanged: every
  // C element sums the same K-blocks in the same order. A whole pack keeps MC blocks.
  const index_t Mpad = (M + MR - 1) / MR * MR;
  const index_t MCb = !packed_a && Mpad <= MC + MC / 2 ? Mpad : MC;  // 405 KB of A at 256 rows: still in L2
  const index_t mc = std::min(MCb, Mpad), kcmax = std::min(K, KC);
  // Full strips of a row-major B are read in place, unpacked (the same values in the same
  // order: bit for bit what packing gives), when its rows start on 64-byte lines an odd
  // number of lines apart: such a stride spreads the strip's rows over every L1 set, where
  // a power-of-two stride would pile them into a few (then the copy is cheaper).
  const bool in_place = !tb && ldb % 32 == 16 && reinterpret_cast<std::uintptr_t>(B) % 64 == 0;
  // Pool storage: no page faults per call (core/allocator.hpp).
  Tensor<float> packs = Tensor<float>::empty(Shape{(packed_a ? 0 : mc * kcmax) + kcmax * NR});
  float* Ap = packs.data();
  float* Bp = Ap + (packed_a ? 0 : mc * kcmax);
  for (index_t k0 = 0; k0 < K; k0 += KC) {
    const index_t kc = std::min(KC, K - k0);
    const float b = k0 == 0 ? beta : 1.0f;  // later K-blocks accumulate onto the first's result
    for (index_t m0 = 0; m0 < M; m0 += MCb) {
      const index_t mb = std::min(MCb, M - m0);
      const float* Ab = Ap;
      if (packed_a)
        Ab = packed_a + packed_a_offset<Kernel>(M, K, k0, m0);
      else
        Kernel::pack_a(ta, mb, k0, kc, ta ? A + m0 : A + m0 * lda, lda, Ap);
      for (index_t j0 = 0; j0 < N; j0 += NR) {
        const index_t nr = std::min(NR, N - j0);
        const float* Bs = B + k0 * ldb + j0;
        index_t ldbs = ldb;
        if (!(in_place && nr == NR)) {
          Kernel::pack_b(tb, N, k0, kc, j0, B, ldb, Bp);  // again per A block: K x N x M / MC copies, << 2 M N K flops
          Bs = Bp, ldbs = NR;
        }
        for (index_t i0 = 0; i0 < mb; i0 += MR)
          Kernel::micro(kc, Ab + i0 * kc, Bs, ldbs, C + (m0 + i0) * ldc + j0, ldc, std::min(MR, mb - i0), nr, alpha, b);
      }
    }
  }
}

}  // namespace mssplace::kernels
