#pragma once
// TransparentWrapper<Backbone>: what RotationMax and CircularWrap share. A layer that runs one
// dense image backbone (Var [B, C, H, W] -> Var [B, C', h, w]) inside its own forward and adds
// no parameter: the backbone's parameters sit at the wrapper's own level (the plain backbone's
// state-dict keys), and inner() returns it, so code that looks for a named part of a backbone
// (ImageBranch::load_trunk) looks through the wrapper. A wrapper derives from it, defines its
// Options (with `backbone`) and forward, and passes o.backbone to this constructor.
#include <type_traits>

#include "mssplace/compose/checks.hpp"
#include "mssplace/contracts/layer.hpp"

namespace mssplace::detail {

template <class Backbone>
struct TransparentWrapper : channel_info<in_channels_of<Backbone>(), out_channels_of<Backbone>()> {
  static_assert(Layer<Backbone>, "the wrapped Backbone is not a Layer (needs input_type, output_type and forward)");
  using scalar_type = scalar_of_t<Backbone>;
  static_assert(std::is_same_v<typename Backbone::input_type, Var<scalar_type>> &&
                    std::is_same_v<typename Backbone::output_type, Var<scalar_type>>,
                "the wrapped Backbone must map Var [B, C, H, W] to Var [B, C', h, w] (a dense image backbone)");
  using input_type = Var<scalar_type>;
  using output_type = Var<scalar_type>;

  TransparentWrapper(Rng& rng, const options_of_t<Backbone>& o) : backbone(make_layer<Backbone>(rng, o)) {}

  template <class V>
  void visit_parameters(V& v) {
    mssplace::visit_parameters(backbone, v);
  }
  /// The wrapped backbone: its keys are the wrapper's keys.
  Backbone& inner() { return backbone; }

  Backbone backbone;
};

}  // namespace mssplace::detail
