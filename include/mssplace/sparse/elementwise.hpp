#pragma once
// Row-wise ops on sparse tensors: relu and addition on one coordinate map
// (the dense ops applied to the feature matrix; the map is carried along).
#include "mssplace/ops/activation.hpp"
#include "mssplace/ops/elementwise.hpp"
#include "mssplace/sparse/sparse_tensor.hpp"

namespace mssplace::sparse {

/// max(F, 0) on the features (backward: ops::relu).
template <int D, class T>
SparseTensor<D, T> relu(const SparseTensor<D, T>& x) {
  return x.with_feats(ops::relu(x.feats));
}

/// a + b on the same map (same manager, same stride, same rows). Backward: ops::add.
template <int D, class T>
SparseTensor<D, T> add(const SparseTensor<D, T>& a, const SparseTensor<D, T>& b) {
  check_same_map("sparse::add", a, b);
  return a.with_feats(ops::add(a.feats, b.feats));
}

}  // namespace mssplace::sparse
