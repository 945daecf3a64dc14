#pragma once
// Sequential<Ls...>: layers applied in order, stored flat in a std::tuple and
// run with a fold expression (no recursion, so no template-depth limits and
// short symbols). At compile time it checks, per link, that every element is a
// Layer, that each output_type is the next input_type, and that static channel
// counts agree (carried through channel-agnostic layers such as ReLU):
//   Sequential<Conv2d<3, 64>, ReLU<>, Conv2d<32, 64>>  ->  check_link<1, 64, 32>
// Parameter names follow nn.Sequential: "0.weight", "1.running_mean", ... or
// the given name for Named<"conv1", L> children ("conv1.weight").
// One fusion rule: a layer with forward_relu (BatchNorm2d, BatchNorm1d) followed by ReLU<>
// runs as one op when the context keeps a tape (ops::batch_norm_relu: one pass over memory,
// no intermediate kept); without a tape the two run as written, so inference is unchanged
// bit for bit. The pair keeps both indices ("1.running_mean"; the ReLU has no parameters).
#include <array>
#include <concepts>
#include <cstddef>
#include <tuple>
#include <type_traits>
#include <utility>

#include "mssplace/compose/checks.hpp"
#include "mssplace/compose/named.hpp"
#include "mssplace/contracts/layer.hpp"
#include "mssplace/layers/activation.hpp"

namespace mssplace {

namespace detail {

struct NotALayer {
  using scalar_type = float;
};
template <class L>
struct layer_types {
  using input_type = NotALayer;
  using output_type = NotALayer;
  using scalar_type = float;
};
template <Layer L>
struct layer_types<L> {
  using input_type = typename L::input_type;
  using output_type = typename L::output_type;
  using scalar_type = scalar_of_t<L>;
};

/// Channel count flowing into each layer (index i) and out of the last (index N); -1 = unknown.
template <class... Ls>
constexpr std::array<int, sizeof...(Ls) + 1> channel_flow() {
  std::array<int, sizeof...(Ls) + 1> a{};
  int c = -1;
  std::size_t i = 0;
  ((a[i++] = c, c = out_channels_of<Ls>() >= 0 ? out_channels_of<Ls>() : c), ...);
  a[i] = c;
  return a;
}
/// The input channel count of the whole chain: the first static in_channels, if no
/// earlier layer fixed the count.
template <class... Ls>
constexpr int chain_in_channels() {
  int c = -1;
  bool done = false;
  ((done ? void() : (in_channels_of<Ls>() >= 0 ? (c = in_channels_of<Ls>(), done = true, void())
                                                 : (out_channels_of<Ls>() >= 0 ? (done = true, void()) : void()))),
   ...);
  return c;
}

template <std::size_t I, class Tuple>
constexpr bool check_type_link_at() {
  if constexpr (I + 1 >= std::tuple_size_v<Tuple>) {
    return true;
  } else {
    using A = std::tuple_element_t<I, Tuple>;
    using B = std::tuple_element_t<I + 1, Tuple>;
    return check_type_link<I, typename A::output_type, typename B::input_type>::value;
  }
}
template <std::size_t I, int Incoming, class L>
constexpr bool check_link_at() {
  if constexpr (I == 0 || Incoming < 0 || in_channels_of<L>() < 0)
    return true;
  else
    return check_link<I - 1, Incoming, in_channels_of<L>()>::value;
}

template <class Seq, class... Ls>
struct sequential_checks;
template <std::size_t... Is, class... Ls>
struct sequential_checks<std::index_sequence<Is...>, Ls...> {
  static constexpr bool layers_ok = (check_layer<Is, Ls>::value && ...);
  static constexpr bool types_ok() {
    if constexpr (layers_ok)
      return (check_type_link_at<Is, std::tuple<Ls...>>() && ...);
    else
      return false;
  }
  static constexpr bool channels_ok() {
    if constexpr (layers_ok) {
      constexpr auto flow = channel_flow<Ls...>();
      return (check_link_at<Is, flow[Is], Ls>() && ...);
    } else {
      return false;
    }
  }
  static constexpr bool value = layers_ok && types_ok() && channels_ok();
};

/// Value threaded through the forward fold: (carry >> layer0 >> layer1 ...).
template <class C, class X>
struct Carry {
  C& ctx;
  X value;
};
/// The fold's temporaries all live until the chain returns, so each step drops its input as
/// soon as the layer is done: without a tape (eval) that activation is then freed at once.
template <class C, class X, class L>
Carry<C, typename L::output_type> operator>>(Carry<C, X>&& c, L& layer) {
  Carry<C, typename L::output_type> next{c.ctx, layer.forward(c.ctx, c.value)};
  { X done = std::move(c.value); }
  return next;
}

/// A layer that can run itself and a following ReLU as one op.
template <class L>
concept ReluFusable = requires(L& l, Context<scalar_of_t<L>>& c, const typename L::input_type& x) {
  { l.forward_relu(c, x) } -> std::same_as<typename L::output_type>;
};
template <class L>
inline constexpr bool is_relu = false;
template <class T>
inline constexpr bool is_relu<ReLU<T>> = true;

/// The fold after a ReluFusable layer: the layer and its input, not run yet, so that the
/// next step can run both it and a ReLU at once.
template <class C, class X, class L>
struct Pending {
  C& ctx;
  X input;
  L& layer;
  /// Runs the layer alone (not followed by a ReLU, or no tape).
  Carry<C, typename L::output_type> run() && {
    Carry<C, typename L::output_type> next{ctx, layer.forward(ctx, input)};
    { X done = std::move(input); }
    return next;
  }
};
template <class C, class X, class L>
  requires ReluFusable<L>
Pending<C, X, L> operator>>(Carry<C, X>&& c, L& layer) {
  return {c.ctx, std::move(c.value), layer};
}
template <class C, class X, class L, class N>
auto operator>>(Pending<C, X, L>&& p, N& next) {
  if constexpr (is_relu<N>) {
    if (p.ctx.keeps_tape()) {
      Carry<C, typename N::output_type> fused{p.ctx, p.layer.forward_relu(p.ctx, p.input)};
      { X done = std::move(p.input); }
      return fused;
    }
  }
  return std::move(p).run() >> next;
}
/// The chain's result: the last value, or the last layer run if it is still pending.
template <class C, class X>
X finish(Carry<C, X>&& c) {
  return std::move(c.value);
}
template <class C, class X, class L>
typename L::output_type finish(Pending<C, X, L>&& p) {
  return std::move(p).run().value;
}

template <class... Ls>
using first_t = std::tuple_element_t<0, std::tuple<Ls...>>;
template <class... Ls>
using last_t = std::tuple_element_t<sizeof...(Ls) - 1, std::tuple<Ls...>>;

}  // namespace detail

template <class... Ls>
struct Sequential
    : detail::channel_info<detail::chain_in_channels<Ls...>(), detail::channel_flow<Ls...>()[sizeof...(Ls)]> {
  static_assert(sizeof...(Ls) > 0, "Sequential: needs at least one layer");
  static_assert(detail::sequential_checks<std::index_sequence_for<Ls...>, Ls...>::value,
                "Sequential: see the check_* error above");

  using scalar_type = typename detail::layer_types<detail::first_t<Ls...>>::scalar_type;
  using input_type = typename detail::layer_types<detail::first_t<Ls...>>::input_type;
  using output_type = typename detail::layer_types<detail::last_t<Ls...>>::output_type;
  static constexpr std::size_t size = sizeof...(Ls);
  /// Options of the whole chain when it is nested in another combinator: a std::tuple of the
  /// layers' Options (or the single layer's Options for a one-layer chain).
  using Options = std::conditional_t<sizeof...(Ls) == 1, options_of_t<detail::first_t<Ls...>>,
                                     std::tuple<options_of_t<Ls>...>>;

  /// Every layer built with its default Options, drawing its initial weights from rng in order.
  explicit Sequential(Rng& rng) : layers{make_layer<Ls>(rng, options_of_t<Ls>{})...} {}
  /// One Options per layer, in order: Sequential<Conv2d<3, 8>, ReLU<>>(rng, {.kernel = 1}, {}).
  Sequential(Rng& rng, options_of_t<Ls>... opts) : layers{make_layer<Ls>(rng, opts)...} {}
  /// The same from a tuple of Options (what Residual / Parallel / Repeat pass down).
  Sequential(Rng& rng, const Options& opts)
    requires(sizeof...(Ls) > 1)
      : Sequential(rng, opts, std::index_sequence_for<Ls...>{}) {}

  output_type forward(Context<scalar_type>& ctx, const input_type& x) {
    return forward_impl(ctx, x, std::index_sequence_for<Ls...>{});
  }

  template <class V>
  void visit_parameters(V& v) {
    visit_impl(v, std::index_sequence_for<Ls...>{});
  }

  template <std::size_t I>
  auto& get() {
    return std::get<I>(layers);
  }
  template <std::size_t I>
  const auto& get() const {
    return std::get<I>(layers);
  }

  std::tuple<Ls...> layers;

 private:
  template <std::size_t... Is>
  Sequential(Rng& rng, const Options& opts, std::index_sequence<Is...>)
      : layers{make_layer<Ls>(rng, std::get<Is>(opts))...} {}
  template <std::size_t... Is>
  output_type forward_impl(Context<scalar_type>& ctx, const input_type& x, std::index_sequence<Is...>) {
    return detail::finish((detail::Carry<Context<scalar_type>, input_type>{ctx, x} >> ... >> std::get<Is>(layers)));
  }
  template <class V, std::size_t... Is>
  void visit_impl(V& v, std::index_sequence<Is...>) {
    (visit_child(v, detail::child_name<Is, Ls>(), std::get<Is>(layers)), ...);
  }
};

}  // namespace mssplace
