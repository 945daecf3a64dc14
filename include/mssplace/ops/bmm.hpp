#pragma once
// Batched matrix product (torch.bmm): a [B, M, K] x b [B, K, N] -> [B, M, N].
// With B >= threads the batch is split over the OpenMP pool (each GEMM then
// runs single-threaded); otherwise the GEMMs run one after another and Eigen
// parallelises each one itself.
#include "mssplace/autograd/context.hpp"
#include "mssplace/core/parallel.hpp"

namespace mssplace::ops {

namespace detail {
template <class T>
using UMat = Eigen::Map<RowMatrix<T>>;  // unaligned: batch slices start anywhere
template <class T>
using ConstUMat = Eigen::Map<const RowMatrix<T>>;
template <class F>
void for_batch(index_t B, index_t work_per_item, F&& f) {
  const bool split = B >= num_threads() && B * work_per_item >= (1 << 15);
  parallel_for(0, B, f, split ? 2 : B + 1);
}
}  // namespace detail

/// Backward, per batch item: da_b += g_b b_b^T, db_b += a_b^T g_b.
template <class T>
Var<T> bmm(const Var<T>& a, const Var<T>& b) {
  check_rank("bmm", "a", a.shape(), 3);
  check_rank("bmm", "b", b.shape(), 3);
  MSSPLACE_CHECK(a.dim(0) == b.dim(0) && a.dim(2) == b.dim(1), ShapeError, "bmm: a is ", a.shape().str(),
                 " and b is ", b.shape().str(), "; expected a [B, M, K] and b [B, K, N] with the same B and K");
  const index_t B = a.dim(0), M = a.dim(1), K = a.dim(2), N = b.dim(2);
  const Tensor<T> av = a.value(), bv = b.value();
  Tensor<T> out = Tensor<T>::empty(Shape{B, M, N});
  const T* ap = av.data();
  const T* bp = bv.data();
  T* op = out.data();
  detail::for_batch(B, M * K * N, [&](index_t i) {
    detail::UMat<T>(op + i * M * N, M, N).noalias() =
        detail::ConstUMat<T>(ap + i * M * K, M, K) * detail::ConstUMat<T>(bp + i * K * N, K, N);
  });
  auto& ctx = a.context();
  return ctx.record("bmm", std::move(out), {a, b}, [a, b, av, bv, B, M, K, N](Context<T>& c, const Tensor<T>& g) {
    Tensor<T>* ga = c.grad_sink(a);
    Tensor<T>* gb = c.grad_sink(b);
    const T* gp = g.data();
    detail::for_batch(B, M * K * N, [&](index_t i) {
      const detail::ConstUMat<T> gi(gp + i * M * N, M, N);
      if (ga)
        detail::UMat<T>(ga->data() + i * M * K, M, K).noalias() +=
            gi * detail::ConstUMat<T>(bv.data() + i * K * N, K, N).transpose();
      if (gb)
        detail::UMat<T>(gb->data() + i * K * N, K, N).noalias() +=
            detail::ConstUMat<T>(av.data() + i * M * K, M, K).transpose() * gi;
    });
  });
}

}  // namespace mssplace::ops
