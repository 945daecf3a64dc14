#pragma once
// Identity<V>: the layer that returns its input (Residual's default shortcut
// and post-op). V is the value type (Var<T>, or a sparse tensor type).
#include "mssplace/autograd/context.hpp"
#include "mssplace/contracts/layer.hpp"

namespace mssplace {

template <class V = Var<float>>
struct Identity {
  using scalar_type = scalar_of_t<V>;
  using input_type = V;
  using output_type = V;
  struct Options {};
  Identity() = default;
  explicit Identity(Rng&, Options = {}) {}
  output_type forward(Context<scalar_type>&, const input_type& x) { return x; }
};

namespace detail {
template <class L>
inline constexpr bool is_identity = false;
template <class V>
inline constexpr bool is_identity<Identity<V>> = true;
}  // namespace detail

}  // namespace mssplace
