#pragma once
// Parameter-free activation layers: ReLU<T>, GELU<T> (exact erf form, PyTorch's
// default), Sigmoid<T>. Channel-agnostic (any shape in, same shape out), so
// Sequential carries the channel count through them.
#include "mssplace/autograd/context.hpp"
#include "mssplace/ops/activation.hpp"

namespace mssplace {

namespace detail {
template <class T>
struct PointwiseLayer {
  using scalar_type = T;
  using input_type = Var<T>;
  using output_type = Var<T>;
  struct Options {};
  PointwiseLayer() = default;
  explicit PointwiseLayer(Rng&, Options = {}) {}
};
}  // namespace detail

/// max(x, 0).
template <class T = float>
struct ReLU : detail::PointwiseLayer<T> {
  using detail::PointwiseLayer<T>::PointwiseLayer;
  Var<T> forward(Context<T>&, const Var<T>& x) { return ops::relu(x); }
};

/// x * Phi(x) with the exact normal CDF (nn.GELU(approximate='none')).
template <class T = float>
struct GELU : detail::PointwiseLayer<T> {
  using detail::PointwiseLayer<T>::PointwiseLayer;
  Var<T> forward(Context<T>&, const Var<T>& x) { return ops::gelu(x); }
};

/// 1 / (1 + exp(-x)).
template <class T = float>
struct Sigmoid : detail::PointwiseLayer<T> {
  using detail::PointwiseLayer<T>::PointwiseLayer;
  Var<T> forward(Context<T>&, const Var<T>& x) { return ops::sigmoid(x); }
};

}  // namespace mssplace
