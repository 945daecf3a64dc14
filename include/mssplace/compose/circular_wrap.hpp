#pragma once
// CircularWrap<Backbone>: a backbone that sees its input's last dimension (W) as a circle.
// The `wrap` last columns are put before the input and the `wrap` first ones after it,
// the backbone runs over the W + 2 wrap columns, and the output columns that belong to
// the wrapped margins are cut off again:
//   y(x) = crop_c( f( [x[..., W-k:], x, x[..., :k]] ) ),  c = k w' / (W + 2k)
// (w' the backbone's output width). For a polar BEV image (columns = sectors) a heading
// change is a circular shift of the columns; with zero padding the backbone's features
// near the first and last sector see a border that is not in the scene, and a shift moves
// it. Within the margin the backbone's convolutions see the neighbouring sectors instead
// (as torch's padding_mode="circular" along W would), so a shift by a multiple of the
// backbone's stride shifts the kept features (exactly as long as their receptive field
// fits in the margin). wrap = 0 is the backbone itself (bitwise: no op is added).
// Names: like RotationMax, a transparent wrapper (inner(); the backbone's keys are its keys).
#include <type_traits>
#include <vector>

#include "mssplace/compose/checks.hpp"
#include "mssplace/contracts/layer.hpp"
#include "mssplace/ops/shape.hpp"

namespace mssplace {

template <class Backbone>
struct CircularWrap : detail::channel_info<in_channels_of<Backbone>(), out_channels_of<Backbone>()> {
  static_assert(Layer<Backbone>, "CircularWrap: Backbone is not a Layer (needs input_type, output_type and forward)");
  using scalar_type = scalar_of_t<Backbone>;
  using T = scalar_type;
  static_assert(std::is_same_v<typename Backbone::input_type, Var<T>> && std::is_same_v<typename Backbone::output_type, Var<T>>,
                "CircularWrap: the backbone must map Var [B, C, H, W] to Var [B, C', h, w] (a dense image backbone)");
  using input_type = Var<T>;
  using output_type = Var<T>;

  struct Options {
    int wrap = 0;  ///< columns wrapped around on each side (0: the backbone alone)
    options_of_t<Backbone> backbone{};
  };

  explicit CircularWrap(Rng& rng, const Options& o = {}) : wrap(o.wrap), backbone(make_layer<Backbone>(rng, o.backbone)) {
    MSSPLACE_CHECK(wrap >= 0, ValueError, "CircularWrap: wrap must be >= 0, got ", wrap);
  }

  output_type forward(Context<T>& ctx, const input_type& x) {
    if (wrap == 0) return backbone.forward(ctx, x);
    MSSPLACE_CHECK(x.shape().rank() == 4, ShapeError, "CircularWrap: input has shape ", x.shape().str(),
                   ", expected [B, C, H, W]");
    const index_t W = x.dim(3), k = wrap;
    MSSPLACE_CHECK(k <= W, ShapeError, "CircularWrap: wrap ", k, " is wider than the input's ", W,
                   " columns (use wrap <= W)");
    const Var<T> first = ops::split(x, {k, W - k}, 3)[0], last = ops::split(x, {W - k, k}, 3)[1];
    const Var<T> y = backbone.forward(ctx, ops::concat(std::vector<Var<T>>{last, x, first}, 3));
    const index_t wo = y.dim(3), wi = W + 2 * k;
    MSSPLACE_CHECK(k * wo % wi == 0 && wi % wo == 0, ShapeError, "CircularWrap: the backbone maps ", wi, " columns to ", wo,
                   ", so the wrapped ", k, " columns are not a whole number of output columns (make wrap a multiple of ",
                   wi / std::max<index_t>(wo, 1), ")");
    const index_t c = k * wo / wi;
    return ops::split(y, {c, wo - 2 * c, c}, 3)[1];
  }

  template <class V>
  void visit_parameters(V& v) {
    mssplace::visit_parameters(backbone, v);
  }

  /// A transparent wrapper: the backbone's keys are this layer's keys (see RotationMax::inner()).
  Backbone& inner() { return backbone; }

  int wrap;
  Backbone backbone;
};

}  // namespace mssplace
