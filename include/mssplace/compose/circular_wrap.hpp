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
// Names: a transparent wrapper (compose/wrapper.hpp): the backbone's keys are its keys.
#include <algorithm>
#include <vector>

#include "mssplace/compose/wrapper.hpp"
#include "mssplace/ops/shape.hpp"

namespace mssplace {

template <class Backbone>
struct CircularWrap : detail::TransparentWrapper<Backbone> {
  using T = scalar_of_t<Backbone>;
  using typename detail::TransparentWrapper<Backbone>::input_type;
  using typename detail::TransparentWrapper<Backbone>::output_type;
  using detail::TransparentWrapper<Backbone>::backbone;

  struct Options {
    int wrap = 0;  ///< columns wrapped around on each side (0: the backbone alone)
    options_of_t<Backbone> backbone{};
  };

  explicit CircularWrap(Rng& rng, const Options& o = {}) : detail::TransparentWrapper<Backbone>(rng, o.backbone), wrap(o.wrap) {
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

  int wrap;
};

}  // namespace mssplace
