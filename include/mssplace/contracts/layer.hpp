#pragma once
// The layer and module contract as C++20 concepts, one concept per requirement
// so that a failed check names exactly what is missing (ensmallen's granularity).
// contracts/ sits above autograd (a forward takes a Context) and below every
// folder that implements a contract (layers, compose, fusion, loss, mining, optim, train).
//
//   struct L {
//     using input_type  = Var<T>;          // what forward takes (Var<T>, a sparse tensor, ...)
//     using output_type = Var<T>;          // what forward returns
//     struct Options { ... };              // run-time hyperparameters (designated initialisers)
//     L(Rng& rng, Options o = {});         // PyTorch-default initialisation drawn from rng
//     output_type forward(Context<T>& ctx, const input_type& x);   // forward only; ops record backward
//     template <class V> void visit_parameters(V& v);              // v("weight", Param<T>&), PyTorch names
//     static constexpr int in_channels = ..., out_channels = ...;  // optional (ChannelLayer)
//   };
#include <concepts>
#include <string_view>
#include <type_traits>

#include "mssplace/autograd/context.hpp"
#include "mssplace/autograd/param.hpp"

namespace mssplace {

// ---- scalar_of: the element type behind a value, a tensor or a layer -------

/// scalar_of<X>::type is X::scalar_type (Var<T>, Tensor<T>, Param<T>, sparse tensors, layers
/// that declare it); for a layer without scalar_type it is the scalar of its input_type.
template <class X, class = void>
struct scalar_of {};
template <class X>
  requires requires { typename X::scalar_type; }
struct scalar_of<X> {
  using type = typename X::scalar_type;
};
template <class X>
  requires(!requires { typename X::scalar_type; } && requires { typename X::input_type::scalar_type; })
struct scalar_of<X> {
  using type = typename X::input_type::scalar_type;
};
template <class X>
using scalar_of_t = typename scalar_of<X>::type;

// ---- the requirements, one concept each ------------------------------------

/// L declares `using input_type = ...;` (the type forward takes).
template <class L>
concept HasInputType = requires { typename L::input_type; };
/// L declares `using output_type = ...;` (the type forward returns).
template <class L>
concept HasOutputType = requires { typename L::output_type; };
/// A scalar type can be found for L (from L::scalar_type or input_type::scalar_type).
template <class L>
concept HasScalar = requires { typename scalar_of<L>::type; };
/// L has `output_type forward(Context<T>&, const input_type&)`.
template <class L>
concept HasForward = HasInputType<L> && HasOutputType<L> && HasScalar<L> &&
                     requires(L& l, Context<scalar_of_t<L>>& ctx, const typename L::input_type& x) {
                       { l.forward(ctx, x) } -> std::same_as<typename L::output_type>;
                     };

/// A layer: typed input and output and a forward pass on a Context.
template <class L>
concept Layer = HasInputType<L> && HasOutputType<L> && HasForward<L>;

/// A layer with static channel counts (checked when layers are chained).
template <class L>
concept ChannelLayer = Layer<L> && requires {
  { L::in_channels } -> std::convertible_to<int>;
  { L::out_channels } -> std::convertible_to<int>;
};

namespace detail {
/// A visitor that accepts anything: probes whether visit_parameters exists.
struct AnyParamVisitor {
  template <class P>
  void operator()(std::string_view, P&) {}
};
}  // namespace detail

/// L exposes its parameters and buffers via visit_parameters(v) (v(name, Param&)).
template <class L>
concept HasParameters = requires(L& l, detail::AnyParamVisitor& v) { l.visit_parameters(v); };

/// L has a nested Options struct (run-time hyperparameters).
template <class L>
concept HasOptions = requires { typename L::Options; };

/// L can be built from an Rng (the contract constructor L(Rng&, Options = {})).
template <class L>
concept RngConstructible = std::constructible_from<L, Rng&>;

namespace detail {
struct NoOptions {};
template <class L>
struct options_of {
  using type = NoOptions;
};
template <HasOptions L>
struct options_of<L> {
  using type = typename L::Options;
};
}  // namespace detail

/// L::Options, or an empty struct for a layer without options.
template <class L>
using options_of_t = typename detail::options_of<L>::type;

/// Builds a layer from an Rng and its options (layers without Options take just the Rng).
template <class L>
L make_layer(Rng& rng, const options_of_t<L>& o) {
  if constexpr (HasOptions<L>)
    return L(rng, o);
  else
    return L(rng);
}

/// Static channel counts, or -1 for channel-agnostic layers (ReLU, Dropout, ...).
template <class L>
constexpr int in_channels_of() {
  if constexpr (ChannelLayer<L>)
    return L::in_channels;
  else
    return -1;
}
template <class L>
constexpr int out_channels_of() {
  if constexpr (ChannelLayer<L>)
    return L::out_channels;
  else
    return -1;
}

}  // namespace mssplace
