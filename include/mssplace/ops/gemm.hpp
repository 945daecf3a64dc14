#pragma once
// Raw row-major GEMM used by the dense kernels (conv2d, ...):
//   C[M, N] = alpha * op(A) * op(B) + beta * C,   op(X) = X or X^T.
// With MSSPLACE_HAS_BLAS (CMake option MSSPLACE_USE_OPENBLAS, the OpenMP build
// of OpenBLAS) it calls cblas_?gemm; otherwise Eigen's GEMM on Map views.
// Both share the one OpenMP pool: called outside a parallel region they use
// all its threads, called inside one (a kernel parallel over batch items)
// they run single-threaded in the calling thread.
#include <Eigen/Core>
#include <type_traits>

#include "mssplace/core/shape.hpp"

#ifdef MSSPLACE_HAS_BLAS
#include <cblas.h>
#endif

namespace mssplace::ops::detail {

/// Name of the GEMM backend compiled in ("openblas" or "eigen").
inline const char* gemm_backend() {
#ifdef MSSPLACE_HAS_BLAS
  return "openblas";
#else
  return "eigen";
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
