#pragma once
// SparseGeM<T>: OPR's MinkGeM head, per sample (mean over its voxels of
// max(f, eps)^p)^(1/p) -> [B, C] ordered by batch index; learnable "p" [1], init 3.
#include <string_view>

#include "mssplace/sparse/pooling.hpp"

namespace mssplace {

template <class T = float>
struct SparseGeM {
  using scalar_type = T;
  using input_type = sparse::SparseTensor<3, T>;
  using output_type = Var<T>;
  struct Options {
    double p = 3.0;
    double eps = 1e-6;
  };
  explicit SparseGeM(Rng&, Options o = {}) : opt(o), p(Shape{1}) { p.value[0] = T(o.p); }

  output_type forward(Context<T>& ctx, const input_type& x) { return sparse::gem(x, ctx.param(p), opt.eps); }
  template <class V>
  void visit_parameters(V& v) {
    v(std::string_view("p"), p);
  }

  Options opt;
  Param<T> p;
};

}  // namespace mssplace
