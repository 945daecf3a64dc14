#pragma once
// Sparse batch norm: BatchNorm1d on the feature matrix [N, C], statistics over
// all active voxels of the whole batch (MinkowskiBatchNorm, reference §5.2,
// §12.7). The math is ops::batch_norm's (its [N, C] path: train normalises with
// the biased batch variance and puts the unbiased one into the running estimate,
// r <- (1 - momentum) r + momentum * batch; eval uses the running statistics).
#include "mssplace/ops/batch_norm.hpp"
#include "mssplace/sparse/sparse_tensor.hpp"

namespace mssplace::sparse {

using BatchNormOptions = ops::BatchNormOptions;

/// Batch norm of the features x [N, C] with affine weight/bias [C]; train mode from the context.
template <class T>
Var<T> batch_norm_rows(const Var<T>& x, const Var<T>& weight, const Var<T>& bias, Tensor<T>& running_mean,
                       Tensor<T>& running_var, BatchNormOptions o = {}) {
  check_rank("sparse::batch_norm", "features", x.shape(), 2);
  MSSPLACE_CHECK(!x.context().training() || x.dim(0) > 1, ValueError,
                 "sparse::batch_norm: training needs more than one voxel (got ", x.dim(0), ")");
  return ops::batch_norm(x, weight, bias, running_mean, running_var, o);
}

/// Sparse batch norm: batch_norm_rows on x's features, same map.
template <int D, class T>
SparseTensor<D, T> batch_norm(const SparseTensor<D, T>& x, const Var<T>& weight, const Var<T>& bias,
                              Tensor<T>& running_mean, Tensor<T>& running_var, BatchNormOptions o = {}) {
  return x.with_feats(batch_norm_rows(x.feats, weight, bias, running_mean, running_var, o));
}

}  // namespace mssplace::sparse
