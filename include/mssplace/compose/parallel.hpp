#pragma once
// Parallel<Fusion, Branches...>: every branch sees the same input; their
// outputs, in branch order, go to the fusion as a std::vector:
//   y = fusion.forward(ctx, {b0(x), b1(x), ...})
// A Fusion is a type with `using output_type = ...;` and
// `output_type forward(Context<T>&, const std::vector<branch output>&)`; it may
// have parameters (visited under its Named name or "fusion"). SumFusion<T>
// (elementwise sum, MSSPlace's Add) is provided here. Branches are named
// "0", "1", ... or by Named.
#include <cstddef>
#include <tuple>
#include <utility>
#include <vector>

#include "mssplace/compose/checks.hpp"
#include "mssplace/compose/named.hpp"
#include "mssplace/contracts/layer.hpp"
#include "mssplace/contracts/metric_learning.hpp"
#include "mssplace/ops/elementwise.hpp"

namespace mssplace {

// The Fusion concept: contracts/metric_learning.hpp.

/// Elementwise sum of same-shape inputs (opr.modules.Add).
template <class T = float>
struct SumFusion {
  using scalar_type = T;
  using output_type = Var<T>;
  struct Options {};
  SumFusion() = default;
  explicit SumFusion(Rng&, Options = {}) {}
  output_type forward(Context<T>&, const std::vector<Var<T>>& xs) { return ops::sum(xs); }
};

namespace detail {
template <class Fz, class... Bs, std::size_t... Is>
constexpr bool parallel_checks(std::index_sequence<Is...>) {
  static_assert(sizeof...(Bs) > 0, "Parallel: needs at least one branch");
  constexpr bool layers = (check_layer<Is, Bs>::value && ...);
  if constexpr (layers) {
    using B0 = std::tuple_element_t<0, std::tuple<Bs...>>;
    constexpr bool in = (check_branch_input<Is, typename B0::input_type, typename Bs::input_type>::value && ...);
    constexpr bool out = (check_branch_output<Is, typename B0::output_type, typename Bs::output_type>::value && ...);
    static_assert(Fusion<Fz, typename B0::output_type>,
                  "Parallel: the Fusion needs `using output_type = ...;` and `output_type forward(Context<T>&, const "
                  "std::vector<branch output_type>&)`");
    return in && out;
  }
  return layers;
}
}  // namespace detail

template <class Fz, class... Bs>
struct Parallel {
  static_assert(detail::parallel_checks<Fz, Bs...>(std::index_sequence_for<Bs...>{}),
                "Parallel: see the error above");
  using B0 = std::tuple_element_t<0, std::tuple<Bs...>>;
  using scalar_type = scalar_of_t<B0>;
  using input_type = typename B0::input_type;
  using output_type = typename Fz::output_type;
  static constexpr std::size_t size = sizeof...(Bs);

  struct Options {
    std::tuple<options_of_t<Bs>...> branches{};
    options_of_t<Fz> fusion{};
  };

  /// Builds the branches in order, then the fusion: Parallel<..>(rng, {.branches = {{..}, {..}}}).
  explicit Parallel(Rng& rng, const Options& o = {})
      : Parallel(rng, o, std::index_sequence_for<Bs...>{}) {}

  output_type forward(Context<scalar_type>& ctx, const input_type& x) {
    std::vector<typename B0::output_type> outs;
    outs.reserve(sizeof...(Bs));
    std::apply([&](auto&... b) { (outs.push_back(b.forward(ctx, x)), ...); }, branches);
    return fusion.forward(ctx, outs);
  }

  template <class V>
  void visit_parameters(V& v) {
    visit_impl(v, std::index_sequence_for<Bs...>{});
    visit_child(v, detail::role_name<Fz>("fusion"), fusion);
  }

  template <std::size_t I>
  auto& get() {
    return std::get<I>(branches);
  }

  std::tuple<Bs...> branches;
  Fz fusion;

 private:
  template <std::size_t... Is>
  Parallel(Rng& rng, const Options& o, std::index_sequence<Is...>)
      : branches{make_layer<Bs>(rng, std::get<Is>(o.branches))...}, fusion(make_layer<Fz>(rng, o.fusion)) {}
  template <class V, std::size_t... Is>
  void visit_impl(V& v, std::index_sequence<Is...>) {
    (visit_child(v, detail::child_name<Is, Bs>(), std::get<Is>(branches)), ...);
  }
};

}  // namespace mssplace
