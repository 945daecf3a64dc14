#pragma once
// kernels::gemm, the one GEMM entry point of the library (ops' dense kernels,
// sparse convolution, eval's k-NN): raw row-major
//   C[M, N] = alpha * op(A) * op(B) + beta * C,   op(X) = X or X^T.
// With MSSPLACE_HAS_BLAS (CMake option MSSPLACE_USE_OPENBLAS, the OpenMP build
// of OpenBLAS) it calls cblas_?gemm; otherwise Eigen's GEMM on Map views.
// Both share the one OpenMP pool: called outside a parallel region they use
// all its threads, called inside one (a kernel parallel over batch items)
// they run single-threaded in the calling thread. There, for float, our own
// kernels run where OpenBLAS's loaded set would be weaker than the active path
// (core/isa.hpp): kernels/sgemm_avx512.hpp on the avx512 path where OpenBLAS
// has only its AVX2 kernels loaded (1.6-2x faster on the Winograd conv's
// products) or no OpenBLAS, kernels/sgemm_avx2.hpp on the avx2 path without
// OpenBLAS or where OpenBLAS runs AVX-512 (so that MSSPLACE_ISA=avx2 runs AVX2);
// gemm_kernel() picks by hand (tests, benchmarks).
#include <Eigen/Core>
#include <type_traits>

#include "mssplace/core/isa.hpp"
#include "mssplace/core/parallel.hpp"
#include "mssplace/core/shape.hpp"
#include "mssplace/kernels/blas.hpp"
#include "mssplace/kernels/sgemm_avx2.hpp"
#include "mssplace/kernels/sgemm_avx512.hpp"

#ifdef MSSPLACE_HAS_BLAS
#include <cblas.h>
#endif

namespace mssplace::kernels {

/// Which kernel single-threaded float GEMMs use: automatic (see above), always
/// the library's (OpenBLAS / Eigen), or always one of ours (where the CPU runs it;
/// else the library's).
enum class GemmKernel { automatic, library, avx512, avx2 };
inline GemmKernel& gemm_kernel() {
  static GemmKernel k = GemmKernel::automatic;
  return k;
}

/// The kernel single-threaded float GEMMs go to now.
inline GemmKernel single_thread_sgemm() {
#if MSSPLACE_X86_DISPATCH
  const Isa cpu = cpu_isa();
  switch (gemm_kernel()) {
    case GemmKernel::library: return GemmKernel::library;
    case GemmKernel::avx512: return cpu >= Isa::avx512 ? GemmKernel::avx512 : GemmKernel::library;
    case GemmKernel::avx2: return cpu >= Isa::avx2 ? GemmKernel::avx2 : GemmKernel::library;
    case GemmKernel::automatic: break;
  }
  // OpenBLAS's AVX-512 sets are as fast as ours; every other set it may load is not
  static const bool blas_avx512 = blas_has_avx512_kernels();
#ifdef MSSPLACE_HAS_BLAS
  constexpr bool have_blas = true;
#else
  constexpr bool have_blas = false;
#endif
  switch (active_isa()) {
    case Isa::avx512: return blas_avx512 ? GemmKernel::library : GemmKernel::avx512;
    case Isa::avx2: return have_blas && !blas_avx512 ? GemmKernel::library : GemmKernel::avx2;
    default: return GemmKernel::library;
  }
#else
  return GemmKernel::library;
#endif
}

/// True where single-threaded float GEMMs go to avx512::sgemm.
inline bool use_avx512_sgemm() { return single_thread_sgemm() == GemmKernel::avx512; }

template <class T>
void gemm_eigen(bool ta, bool tb, index_t M, index_t N, index_t K, T alpha, const T* A, index_t lda, const T* B,
                index_t ldb, T beta, T* C, index_t ldc) {
  using Mat = Eigen::Matrix<T, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  using CMap = Eigen::Map<const Mat, Eigen::Unaligned, Eigen::OuterStride<>>;
  using OMap = Eigen::Map<Mat, Eigen::Unaligned, Eigen::OuterStride<>>;
  OMap c(C, M, N, Eigen::OuterStride<>(ldc));
  if (beta == T(0))
    c.setZero();
  else if (beta != T(1))
    c *= beta;
  if (K == 0) return;
  // A is stored M x K (no transpose) or K x M (transposed); likewise B.
  CMap a(A, ta ? K : M, ta ? M : K, Eigen::OuterStride<>(lda));
  CMap b(B, tb ? N : K, tb ? K : N, Eigen::OuterStride<>(ldb));
  if (!ta && !tb)
    c.noalias() += alpha * a * b;
  else if (!ta && tb)
    c.noalias() += alpha * a * b.transpose();
  else if (ta && !tb)
    c.noalias() += alpha * a.transpose() * b;
  else
    c.noalias() += alpha * a.transpose() * b.transpose();
}

/// C = alpha op(A) op(B) + beta C on row-major storage with leading dimensions lda/ldb/ldc.
/// noinline: a dispatch boundary of its own (core/dispatch.hpp's wrappers do not flatten it).
template <class T>
[[gnu::noinline]] void gemm(bool ta, bool tb, index_t M, index_t N, index_t K, T alpha, const T* A, index_t lda, const T* B,
          index_t ldb, T beta, T* C, index_t ldc) {
  if (M == 0 || N == 0) return;
#if MSSPLACE_X86_DISPATCH
  if constexpr (std::is_same_v<T, float>) {
    if (in_parallel() || num_threads() == 1) {
      switch (single_thread_sgemm()) {
        case GemmKernel::avx512: avx512::sgemm(ta, tb, M, N, K, alpha, A, lda, B, ldb, beta, C, ldc); return;
        case GemmKernel::avx2: avx2::sgemm(ta, tb, M, N, K, alpha, A, lda, B, ldb, beta, C, ldc); return;
        default: break;
      }
    }
  }
#endif
#ifdef MSSPLACE_HAS_BLAS
  if constexpr (std::is_same_v<T, float> || std::is_same_v<T, double>) {
    if (K > 0) {
      const auto tA = ta ? CblasTrans : CblasNoTrans, tB = tb ? CblasTrans : CblasNoTrans;
      const auto m = static_cast<blasint>(M), n = static_cast<blasint>(N), k = static_cast<blasint>(K);
      if constexpr (std::is_same_v<T, float>)
        cblas_sgemm(CblasRowMajor, tA, tB, m, n, k, alpha, A, static_cast<blasint>(lda), B,
                    static_cast<blasint>(ldb), beta, C, static_cast<blasint>(ldc));
      else
        cblas_dgemm(CblasRowMajor, tA, tB, m, n, k, alpha, A, static_cast<blasint>(lda), B,
                    static_cast<blasint>(ldb), beta, C, static_cast<blasint>(ldc));
      return;
    }
  }
#endif
  gemm_eigen(ta, tb, M, N, K, alpha, A, lda, B, ldb, beta, C, ldc);
}

/// op(A) [M, K] of float GEMMs that reuse one A with many B (the Winograd conv's
/// transformed weights over its tile blocks), packed once for the kernel that
/// single-threaded GEMMs use where it is made (inside a parallel region or with one
/// thread: the one gemm() would pick). Elsewhere (the library's kernel, or many
/// threads) it keeps only the pointer and gemm_packed is gemm. Results are bit for
/// bit those of gemm(): the same packs and micro-kernel calls, done once.
struct PackedA {
  GemmKernel kernel = GemmKernel::library;
  bool ta = false;
  index_t M = 0, K = 0, lda = 0;
  const float* A = nullptr;
  Tensor<float> panels;  ///< pack_a_whole's layout for `kernel` (empty for library)
};

/// (Templates, so that a translation unit that never packs instantiates nothing here.)
template <class T>
  requires std::is_same_v<T, float>
PackedA pack_a(bool ta, index_t M, index_t K, const T* A, index_t lda) {
  PackedA p{GemmKernel::library, ta, M, K, lda, A, {}};
#if MSSPLACE_X86_DISPATCH
  if (M > 0 && K > 0 && (in_parallel() || num_threads() == 1)) {
    p.kernel = single_thread_sgemm();
    if (p.kernel == GemmKernel::avx512) {
      p.panels = Tensor<float>::empty(Shape{packed_a_floats<avx512::Kernel>(M, K)});
      pack_a_whole<avx512::Kernel>(ta, M, K, A, lda, p.panels.data());
    } else if (p.kernel == GemmKernel::avx2) {
      p.panels = Tensor<float>::empty(Shape{packed_a_floats<avx2::Kernel>(M, K)});
      pack_a_whole<avx2::Kernel>(ta, M, K, A, lda, p.panels.data());
    }
  }
#endif
  return p;
}

/// C[M, N] = alpha op(A) op(B) + beta C with op(A) from pack_a.
template <class T>
  requires std::is_same_v<T, float>
void gemm_packed(const PackedA& a, bool tb, index_t N, T alpha, const T* B, index_t ldb, T beta, T* C, index_t ldc) {
#if MSSPLACE_X86_DISPATCH
  if (a.kernel == GemmKernel::avx512)
    return blocked_sgemm<avx512::Kernel>(a.ta, tb, a.M, N, a.K, alpha, a.A, a.lda, B, ldb, beta, C, ldc, a.panels.data());
  if (a.kernel == GemmKernel::avx2)
    return blocked_sgemm<avx2::Kernel>(a.ta, tb, a.M, N, a.K, alpha, a.A, a.lda, B, ldb, beta, C, ldc, a.panels.data());
#endif
  gemm<float>(a.ta, tb, a.M, N, a.K, alpha, a.A, a.lda, B, ldb, beta, C, ldc);
}

}  // namespace mssplace::kernels
