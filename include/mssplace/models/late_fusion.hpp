#pragma once
// LateFusion<Fusion, Modules...>: the MSSPlace / OPR LateFusionModel. Each modality
// branch runs on its own input and the descriptors are fused, by default
// concatenated, in the order the modules are listed (mssplace-reference.md §1.2, §7):
//   in: std::tuple<input of module 0, input of module 1, ...>  ->  Fusion({m_k(in_k)}) [B, sum D_k]
// Every module must be a Named<"image_module" | "semantic_module" | "cloud_module" |
// "text_module" | ..., Branch>: the name is its state-dict prefix ("image_module.backbone...").
// Known modality names must appear in MSSPlace's order image, semantic, cloud, text (the
// concatenation order the authors' checkpoints and descriptors use); this is checked at
// compile time. The fusion's parameters, if any, are under "fusion_module".
#include <cstddef>
#include <string_view>
#include <tuple>
#include <utility>
#include <vector>

#include "mssplace/autograd/context.hpp"
#include "mssplace/compose/named.hpp"
#include "mssplace/contracts/layer.hpp"
#include "mssplace/fusion/concat.hpp"

namespace mssplace {

namespace detail {
/// Position of a modality name in MSSPlace's concatenation order, -1 for other names.
constexpr int modality_rank(std::string_view n) {
  return n == "image_module" ? 0 : n == "semantic_module" ? 1 : n == "cloud_module" ? 2 : n == "text_module" ? 3 : -1;
}
template <class... Ms>
constexpr bool modality_order_ok() {
  int last = -1;
  bool ok = true;
  ((ok = ok && (modality_rank(Ms::layer_name) < 0 || modality_rank(Ms::layer_name) > last),
    last = modality_rank(Ms::layer_name) < 0 ? last : modality_rank(Ms::layer_name)),
   ...);
  return ok;
}
template <class M>
struct check_named_module {
  static_assert(requires { M::layer_name; },
                "LateFusion: every module needs a state-dict name; wrap it: Named<\"image_module\", ImageModel<>>");
  static constexpr bool value = requires { M::layer_name; };
};
}  // namespace detail

template <class Fusion, class... Modules>
struct LateFusion {
  static_assert(sizeof...(Modules) > 0, "LateFusion: needs at least one modality module");
  static_assert((detail::check_named_module<Modules>::value && ...), "LateFusion: see the error above");
  static_assert(detail::modality_order_ok<Modules...>(),
                "LateFusion: modalities must be listed in MSSPlace's order image_module, semantic_module, "
                "cloud_module, text_module (the descriptor concatenation order); reorder the template arguments");
  using M0 = std::tuple_element_t<0, std::tuple<Modules...>>;
  using scalar_type = scalar_of_t<M0>;
  using T = scalar_type;
  using input_type = std::tuple<typename Modules::input_type...>;
  using output_type = typename Fusion::output_type;
  static constexpr std::size_t size = sizeof...(Modules);

  struct Options {
    std::tuple<options_of_t<Modules>...> modules{};
    options_of_t<Fusion> fusion{};
  };

  // Defined out of the class (not inline): with MSSPLACE_PREBUILT the float MSSPlace variants
  // come compiled from mssplace::prebuilt (models/prebuilt.hpp) instead of being instantiated here.
  explicit LateFusion(Rng& rng, Options o = {});

  /// The descriptors of every modality, in module order (before fusion).
  std::vector<Var<T>> descriptors(Context<T>& ctx, const input_type& in);
  /// Fused descriptor, e.g. Concat: [B, sum_k D_k].
  output_type forward(Context<T>& ctx, const input_type& in);

  template <class V>
  void visit_parameters(V& v) {
    std::apply([&](auto&... m) { (visit_child(v, std::remove_reference_t<decltype(m)>::layer_name, m), ...); },
               modules);
    visit_child(v, "fusion_module", fusion_module);
  }

  template <std::size_t I>
  auto& get() {
    return std::get<I>(modules);
  }

  std::tuple<Modules...> modules;
  Fusion fusion_module;

 private:
  template <std::size_t... Is>
  static std::tuple<Modules...> make(Rng& rng, const Options& o, std::index_sequence<Is...>) {
    return std::tuple<Modules...>{make_layer<Modules>(rng, std::get<Is>(o.modules))...};
  }
  template <std::size_t... Is>
  void run(Context<T>& ctx, const input_type& in, std::vector<Var<T>>& d, std::index_sequence<Is...>) {
    (d.push_back(std::get<Is>(modules).forward(ctx, std::get<Is>(in))), ...);
  }
};

template <class Fusion, class... Modules>
LateFusion<Fusion, Modules...>::LateFusion(Rng& rng, Options o)
    : modules(make(rng, o, std::index_sequence_for<Modules...>{})), fusion_module(make_layer<Fusion>(rng, o.fusion)) {}

template <class Fusion, class... Modules>
auto LateFusion<Fusion, Modules...>::descriptors(Context<T>& ctx, const input_type& in) -> std::vector<Var<T>> {
  std::vector<Var<T>> d;
  d.reserve(size);
  run(ctx, in, d, std::index_sequence_for<Modules...>{});
  return d;
}

template <class Fusion, class... Modules>
auto LateFusion<Fusion, Modules...>::forward(Context<T>& ctx, const input_type& in) -> output_type {
  return fusion_module.forward(ctx, descriptors(ctx, in));
}

}  // namespace mssplace
