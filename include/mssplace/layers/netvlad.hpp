#pragma once
// NetVLAD<C, K, T>: the trainable VLAD pooling of Arandjelović et al. (CVPR 2016), as
// OpenPlaceRecognition's opr.modules.NetVLAD computes it:
//   x [N, C, H, W] -> (optionally) x / ||x|| over channels per location
//   soft assignment a = softmax_k(conv1x1(x))                      [N, K, HW]
//   V[n, k, c] = sum_p a[n, k, p] (x[n, c, p] - centroid[k, c])    [N, K, C]
//   intra-normalisation (L2 over c per cluster), flatten to [N, K*C], L2 normalisation,
//   then OPR's out_projection Linear(K*C -> C) (Options::projection; without it the
//   output is the [N, K*C] VLAD vector itself).
// State-dict names as in OPR, so its weights convert: "conv.weight" [K, C, 1, 1]
// ("conv.bias" [K] with Options::vladv2), "centroids" [K, C], "out_projection.weight"
// [C, K*C], "out_projection.bias" [C]. Initialisation like torch: the conv and the
// projection U(+-1/sqrt(fan_in)), centroids U[0, 1) (torch.rand).
// Built from ops (forward only); V is computed as a x^T - (sum_p a) centroid, two bmm's.
#include <optional>
#include <string_view>

#include "mssplace/autograd/context.hpp"
#include "mssplace/autograd/param.hpp"
#include "mssplace/layers/conv2d.hpp"
#include "mssplace/layers/linear.hpp"
#include "mssplace/ops/bmm.hpp"
#include "mssplace/ops/elementwise.hpp"
#include "mssplace/ops/normalize.hpp"
#include "mssplace/ops/reduce.hpp"
#include "mssplace/ops/shape.hpp"
#include "mssplace/ops/softmax.hpp"

namespace mssplace {

template <int C, int K = 64, class T = float>
struct NetVLAD {
  static_assert(C > 0 && K > 0, "NetVLAD<C, K>: the channel count C and the cluster count K must be positive");
  using scalar_type = T;
  using input_type = Var<T>;
  using output_type = Var<T>;
  static constexpr int in_channels = C;
  static constexpr int clusters = K;

  struct Options {
    bool normalize_input = true;  ///< L2-normalise every location's descriptor first (OPR default)
    bool vladv2 = false;          ///< a bias in the assignment conv (OPR's vladv2 variant)
    bool projection = true;       ///< OPR's out_projection Linear(K*C -> C); false: output [N, K*C]
  };

  explicit NetVLAD(Rng& rng, Options o = {})
      : opt(o), conv(rng, {.kernel = 1, .stride = 1, .padding = 0, .bias = o.vladv2}), centroids(Shape{K, C}) {
    for (index_t i = 0; i < centroids.value.numel(); ++i) centroids.value[i] = static_cast<T>(rng.uniform(0.0, 1.0));
    if (opt.projection) out_projection.emplace(rng);
  }

  /// Output dimension: C with the projection, K*C without.
  index_t dim() const { return opt.projection ? C : index_t(K) * C; }

  /// x [N, C, H, W] -> [N, C] (projection) or [N, K*C].
  output_type forward(Context<T>& ctx, const input_type& x_in) {
    MSSPLACE_CHECK(x_in.shape().rank() == 4 && x_in.dim(1) == C, ShapeError, "NetVLAD<", C, ", ", K,
                   ">: input has shape ", x_in.shape().str(), ", expected [N, ", C, ", H, W]");
    const index_t N = x_in.dim(0), P = x_in.dim(2) * x_in.dim(3);
    MSSPLACE_CHECK(P > 0, ShapeError, "NetVLAD: input ", x_in.shape().str(), " has no spatial locations");
    const Var<T> x = opt.normalize_input ? ops::l2_normalize(x_in, 1) : x_in;
    const Var<T> a = ops::softmax(ops::reshape(conv.forward(ctx, x), Shape{N, K, P}), 1);   // [N, K, P]
    const Var<T> ax = ops::bmm(a, ops::transpose(ops::reshape(x, Shape{N, C, P}), 1, 2));  // [N, K, C]
    // (sum_p a[n, k, p]) centroid[k, c] as [N, K, 1] x [N, 1, C] outer products times the centroids
    const Var<T> mass = ops::bmm(ops::reshape(ops::sum(a, 2), Shape{N, K, 1}),
                                 ctx.input(Tensor<T>::full(Shape{N, 1, C}, T(1))));
    const Var<T> mu = ops::stack(std::vector<Var<T>>(static_cast<std::size_t>(N), ctx.param(centroids)), 0);
    Var<T> v = ops::l2_normalize(ops::sub(ax, ops::mul(mass, mu)), 2);  // intra-normalisation
    v = ops::l2_normalize(ops::reshape(v, Shape{N, index_t(K) * C}), 1);
    return opt.projection ? out_projection->forward(ctx, v) : v;
  }

  template <class V>
  void visit_parameters(V& v) {
    visit_child(v, "conv", conv);
    v(std::string_view("centroids"), centroids);
    if (out_projection) visit_child(v, "out_projection", *out_projection);
  }

  Options opt;
  Conv2d<C, K, T> conv;
  Param<T> centroids;
  std::optional<Linear<K * C, C, T>> out_projection;
};

}  // namespace mssplace
