#pragma once
// Residual<Main, Shortcut = Identity, Post = Identity>:
//   y = post(main(x) + shortcut(x))        (ResNet's BasicBlock with Post = ReLU)
// Names: Main's parameters sit at the Residual's own level (a Sequential of
// Named children gives "conv1.weight", "bn1.weight", ...); Shortcut and Post
// appear under their Named name or "shortcut" / "post", so
//   Residual<Sequential<Named<"conv1",..>, ...>, Named<"downsample", Sequential<..>>, ReLU<>>
// has exactly torchvision BasicBlock's state-dict keys.
#include <string_view>
#include <utility>

#include "mssplace/compose/checks.hpp"
#include "mssplace/compose/identity.hpp"
#include "mssplace/compose/named.hpp"
#include "mssplace/contracts/layer.hpp"
#include "mssplace/ops/elementwise.hpp"

namespace mssplace {

namespace detail {
/// Adds two values of a layer output type: ops::add for Var, else an ADL add(a, b).
template <class X>
X add_values(const X& a, const X& b) {
  if constexpr (requires { ops::add(a, b); })
    return ops::add(a, b);
  else
    return add(a, b);
}

template <class Main, class Shortcut, class Post>
constexpr bool residual_checks() {
  static_assert(Layer<Main>, "Residual: Main is not a Layer (needs input_type, output_type and forward)");
  static_assert(Layer<Shortcut>, "Residual: Shortcut is not a Layer (needs input_type, output_type and forward)");
  static_assert(Layer<Post>, "Residual: Post is not a Layer (needs input_type, output_type and forward)");
  if constexpr (Layer<Main> && Layer<Shortcut> && Layer<Post>) {
    static_assert(std::is_same_v<typename Main::input_type, typename Shortcut::input_type>,
                  "Residual: the shortcut must take the main path's input_type");
    static_assert(std::is_same_v<typename Main::output_type, typename Shortcut::output_type>,
                  "Residual: the shortcut must return the main path's output_type so they can be added");
    static_assert(std::is_same_v<typename Main::output_type, typename Post::input_type>,
                  "Residual: Post must take the main path's output_type");
    if constexpr (ChannelLayer<Main> && ChannelLayer<Shortcut>) {
      return check_residual_channels<Main::out_channels, Shortcut::out_channels>::value;
    } else if constexpr (ChannelLayer<Main> && is_identity<Shortcut>) {
      return check_residual_channels<Main::out_channels, Main::in_channels>::value;
    }
  }
  return true;
}
}  // namespace detail

template <class Main, class Shortcut = Identity<typename Main::input_type>,
          class Post = Identity<typename Main::output_type>>
struct Residual : detail::channel_info<in_channels_of<Main>(), (out_channels_of<Post>() >= 0 ? out_channels_of<Post>()
                                                                                             : out_channels_of<Main>())> {
  static_assert(detail::residual_checks<Main, Shortcut, Post>(), "Residual: see the error above");

  using scalar_type = scalar_of_t<Main>;
  using input_type = typename Main::input_type;
  using output_type = typename Post::output_type;

  struct Options {
    options_of_t<Main> main{};
    options_of_t<Shortcut> shortcut{};
    options_of_t<Post> post{};
  };

  /// Builds main, shortcut and post in that order: Residual<..>(rng, {.main = {..}, .shortcut = {..}}).
  explicit Residual(Rng& rng, const Options& o = {})
      : main(make_layer<Main>(rng, o.main)), shortcut(make_layer<Shortcut>(rng, o.shortcut)),
        post(make_layer<Post>(rng, o.post)) {}

  output_type forward(Context<scalar_type>& ctx, const input_type& x) {
    auto y = main.forward(ctx, x);
    auto s = shortcut.forward(ctx, x);
    return post.forward(ctx, detail::add_values(y, s));
  }

  template <class V>
  void visit_parameters(V& v) {
    if constexpr (requires { Main::layer_name; })
      visit_child(v, Main::layer_name, main);
    else
      mssplace::visit_parameters(main, v);
    visit_child(v, detail::role_name<Shortcut>("shortcut"), shortcut);
    visit_child(v, detail::role_name<Post>("post"), post);
  }

  Main main;
  Shortcut shortcut;
  Post post;
};

}  // namespace mssplace
