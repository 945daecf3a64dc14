#pragma once
// SparseReLU<D>: max(f, 0) on a sparse tensor's features (sparse::relu), as a
// layer, so sparse blocks can be assembled with compose/ (models/sparse_blocks.hpp).
// No parameters.
#include "mssplace/core/rng.hpp"
#include "mssplace/sparse/elementwise.hpp"

namespace mssplace {

template <int D, class T = float>
struct SparseReLU {
  using scalar_type = T;
  using input_type = sparse::SparseTensor<D, T>;
  using output_type = sparse::SparseTensor<D, T>;
  SparseReLU() = default;
  explicit SparseReLU(Rng&) {}
  output_type forward(Context<T>&, const input_type& x) { return sparse::relu(x); }
  template <class V>
  void visit_parameters(V&) {}
};

}  // namespace mssplace
