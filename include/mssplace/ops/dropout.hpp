#pragma once
// Inverted dropout (torch.nn.functional.dropout): in train mode each element
// is kept with probability 1 - p and scaled by 1/(1 - p); in eval mode (or
// p = 0) it is the identity. The keep mask is drawn serially from the
// Context's Rng, so a given Context seed always gives the same mask. (PyTorch's
// generator stream cannot be reproduced, so masks never match torch's.)
#include "mssplace/autograd/context.hpp"

namespace mssplace::ops {

/// Dropout with drop probability p in [0, 1]; p = 1 gives zeros (and zero gradient).
/// Backward: y = x m with the fixed mask m in {0, 1/(1-p)}, so dx += g m.
template <class T>
Var<T> dropout(const Var<T>& x, double p) {
  MSSPLACE_CHECK(p >= 0.0 && p <= 1.0, ValueError, "dropout: p must be in [0, 1], got ", p);
  auto& ctx = x.context();
  if (!ctx.training() || p == 0.0) return x;
  const index_t n = x.value().numel();
  Tensor<T> mask = Tensor<T>::empty(x.shape());
  if (p == 1.0) {
    mask.zero();
  } else {
    const T scale = T(1.0 / (1.0 - p));
    Rng& rng = ctx.rng();
    for (index_t i = 0; i < n; ++i) mask[i] = rng.uniform() >= p ? scale : T(0);
  }
  Tensor<T> out = Tensor<T>::empty(x.shape());
  out.array() = x.value().array() * mask.array();
  return ctx.record("dropout", std::move(out), {x}, [x, mask](Context<T>& c, const Tensor<T>& g) {
    if (auto* gx = c.grad_sink(x)) gx->array() += g.array() * mask.array();
  });
}

}  // namespace mssplace::ops
