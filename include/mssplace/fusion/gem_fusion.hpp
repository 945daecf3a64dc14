#pragma once
// GeMFusion<T>: generalised mean over the n descriptors (OPR fusion.py
// `GeMFusion`, the `camera2_gem` ablation): stack n x [B, D] to [B, D, n], then
//   y[b, d] = (mean_k clamp(x[b, d, k], eps)^p)^(1/p)
// with one learnable p (init 3). State-dict name "gem.p" (OPR wraps a SeqGeM).
#include <string_view>
#include <vector>

#include "mssplace/autograd/context.hpp"
#include "mssplace/ops/gem.hpp"
#include "mssplace/ops/shape.hpp"

namespace mssplace {

template <class T = float>
struct GeMFusion {
  using scalar_type = T;
  using output_type = Var<T>;
  struct Options {
    double p = 3.0;     ///< initial exponent
    double eps = 1e-6;  ///< clamp floor
  };
  explicit GeMFusion(Rng&, Options o = {}) : opt(o), p(Shape{1}) { p.value[0] = static_cast<T>(o.p); }

  /// xs: n >= 1 tensors [B, D] -> [B, D].
  output_type forward(Context<T>& ctx, const std::vector<Var<T>>& xs) {
    MSSPLACE_CHECK(!xs.empty(), ShapeError, "GeMFusion: no inputs");
    for (std::size_t k = 0; k < xs.size(); ++k)
      MSSPLACE_CHECK(xs[k].shape().rank() == 2 && xs[k].shape() == xs[0].shape(), ShapeError, "GeMFusion: input ", k,
                     " has shape ", xs[k].shape().str(), ", expected ", xs[0].shape().str(), " like input 0 ([B, D])");
    return ops::gem1d(ops::stack(xs, 2), ctx.param(p), opt.eps);
  }

  template <class V>
  void visit_parameters(V& v) {
    v(std::string_view("gem.p"), p);
  }
  static constexpr int out_dim(int d, int /*n*/) { return d; }

  Options opt;
  Param<T> p;
};

}  // namespace mssplace
