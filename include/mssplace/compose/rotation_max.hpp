#pragma once
// RotationMax<Backbone>: a shared backbone over R turns of the input, each output turned
// back, and the elementwise maximum over the turns (BEVPlace's rotation-equivariant
// module, Luo et al. ICCV 2023, with exact quarter turns instead of resampled angles):
//   y(x) = max_r rot(f(rot(x, r s)), -r s),   s = 4 / R quarter turns, R in {1, 2, 4}
// y(rot(x, s)) = rot(y(x), s) holds exactly whatever f is (the turns form a group of order
// R), so any orderless head (GeM, NetVLAD) gives a descriptor that is exactly invariant
// to turning the input by 360 / R degrees; the maximum makes each local feature the
// strongest response over the R orientations. The R copies run as one batch of R x B
// (one pass through the backbone, batch-norm statistics over all of them). R = 1 is the
// backbone itself (bitwise: no op is added). R = 4 needs square inputs.
// Names: a transparent wrapper (compose/wrapper.hpp): the turns add no parameter, so a
// RotationMax model has the plain backbone's state-dict keys.
#include <vector>

#include "mssplace/compose/wrapper.hpp"
#include "mssplace/ops/elementwise.hpp"
#include "mssplace/ops/shape.hpp"

namespace mssplace {

template <class Backbone>
struct RotationMax : detail::TransparentWrapper<Backbone> {
  using T = scalar_of_t<Backbone>;
  using typename detail::TransparentWrapper<Backbone>::input_type;
  using typename detail::TransparentWrapper<Backbone>::output_type;
  using detail::TransparentWrapper<Backbone>::backbone;

  struct Options {
    int rotations = 1;  ///< R: 1 (the backbone alone), 2 (0 and 180 degrees) or 4 (quarter turns)
    options_of_t<Backbone> backbone{};
  };

  explicit RotationMax(Rng& rng, const Options& o = {}) : detail::TransparentWrapper<Backbone>(rng, o.backbone), rotations(o.rotations) {
    MSSPLACE_CHECK(rotations == 1 || rotations == 2 || rotations == 4, ValueError, "RotationMax: rotations must be 1, 2 or 4, got ",
                   rotations);
  }

  output_type forward(Context<T>& ctx, const input_type& x) {
    if (rotations == 1) return backbone.forward(ctx, x);
    MSSPLACE_CHECK(x.shape().rank() == 4, ShapeError, "RotationMax: input has shape ", x.shape().str(), ", expected [B, C, H, W]");
    MSSPLACE_CHECK(rotations == 2 || x.dim(2) == x.dim(3), ShapeError, "RotationMax: ", rotations,
                   " rotations need a square input, got ", x.shape().str(), " (use rotations = 2, or square images)");
    const int step = 4 / rotations;
    std::vector<Var<T>> turned{x};
    for (int r = 1; r < rotations; ++r) turned.push_back(ops::rot90(x, r * step));
    const Var<T> y = backbone.forward(ctx, ops::concat(turned, 0));
    std::vector<Var<T>> back = ops::split(y, std::vector<index_t>(static_cast<std::size_t>(rotations), x.dim(0)), 0);
    for (int r = 1; r < rotations; ++r) back[static_cast<std::size_t>(r)] = ops::rot90(back[static_cast<std::size_t>(r)], -r * step);
    return ops::maximum(back);
  }

  int rotations;
};

}  // namespace mssplace
