#pragma once
// Raw row-major GEMM used by the dense kernels (conv2d, ...):
//   C[M, N] = alpha * op(A) * op(B) + beta * C,   op(X) = X or X^T.
// With MSSPLACE_HAS_BLAS (CMake option MSSPLACE_USE_OPENBLAS, the OpenMP build
// of OpenBLAS) it calls cblas_?gemm; otherwise Eigen's GEMM on Map views.
// Both share the one OpenMP pool: called outside a parallel region they use
// all its threads, called inside one (a kernel parallel over batch items)
// they run single-threaded in the calling thread. There, for float on an
// AVX-512 build, our own kernel (ops/gemm_avx512.hpp) runs instead where
// OpenBLAS has only its AVX2 kernels loaded (1.6-2x faster on the Winograd
// conv's products) or where there is no OpenBLAS; gemm_kernel() picks by hand.
#include <Eigen/Core>
#include <type_traits>

#include "mssplace/core/parallel.hpp"
#include "mssplace/core/shape.hpp"
#include "mssplace/ops/blas_kernels.hpp"
#include "mssplace/ops/gemm_avx512.hpp"

#ifdef MSSPLACE_HAS_BLAS
#include <cblas.h>
#endif

namespace mssplace::ops::detail {

/// Which kernel single-threaded float GEMMs use: automatic (see above), always
/// the library's (OpenBLAS / Eigen), or always our AVX-512 one (where compiled).
enum class GemmKernel { automatic, library, avx512 };
inline GemmKernel& gemm_kernel() {
  static GemmKernel k = GemmKernel::automatic;
  return k;
}

/// True where single-threaded float GEMMs go to avx512::sgemm.
inline bool use_avx512_sgemm() {
#if defined(__AVX512F__)
  if (gemm_kernel() != GemmKernel::automatic) return gemm_kernel() == GemmKernel::avx512;
  // OpenBLAS's AVX-512 kernel sets are as fast; every other set it may load is not
  static const bool weaker = !blas_has_avx512_kernels();
  return weaker;
#else
  return false;
#endif
}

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
template <class T>
void gemm(bool ta, bool tb, index_t M, index_t N, index_t K, T alpha, const T* A, index_t lda, const T* B,
          index_t ldb, T beta, T* C, index_t ldc) {
  if (M == 0 || N == 0) return;
#if defined(__AVX512F__)
  if constexpr (std::is_same_v<T, float>) {
    if ((in_parallel() || num_threads() == 1) && use_avx512_sgemm()) {
      avx512::sgemm(ta, tb, M, N, K, alpha, A, lda, B, ldb, beta, C, ldc);
      return;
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

}  // namespace mssplace::ops::detail
