#pragma once
// channel_conv1d: the ECA layer's 1-D convolution along the channel axis of a
// [B, C] matrix (PyTorch Conv1d(1, 1, k, padding=(k-1)/2, bias=False) applied
// to s.unsqueeze(1)): y[b, c] = sum_j w[j] s[b, c + j - pad], zero padding.
#include "mssplace/autograd/context.hpp"

namespace mssplace::sparse {

/// s [B, C], w [1, 1, k] (k odd) -> [B, C].
/// Backward: ds[b, c + j - pad] += g[b, c] w[j];  dw[j] += sum_{b,c} g[b, c] s[b, c + j - pad].
template <class T>
Var<T> channel_conv1d(const Var<T>& s, const Var<T>& w) {
  check_rank("sparse::channel_conv1d", "input", s.shape(), 2);
  MSSPLACE_CHECK(w.shape().rank() == 3 && w.dim(0) == 1 && w.dim(1) == 1 && w.dim(2) % 2 == 1, ShapeError,
                 "sparse::channel_conv1d: weight has shape ", w.shape().str(), ", expected [1, 1, k] with k odd");
  const index_t B = s.dim(0), C = s.dim(1), k = w.dim(2), pad = (k - 1) / 2;
  const Tensor<T> sv = s.value(), wv = w.value();
  Tensor<T> out(Shape{B, C});
  for (index_t b = 0; b < B; ++b)
    for (index_t c = 0; c < C; ++c) {
      T acc = 0;
      for (index_t j = 0; j < k; ++j) {
        const index_t i = c + j - pad;
        if (i >= 0 && i < C) acc += wv[j] * sv[b * C + i];
      }
      out[b * C + c] = acc;
    }
  return s.context().record("channel_conv1d", std::move(out), {s, w}, [s, w, sv, wv, B, C, k, pad](Context<T>& ctx, const Tensor<T>& g) {
    Tensor<T>* gs = ctx.grad_sink(s);
    Tensor<T>* gw = ctx.grad_sink(w);
    for (index_t b = 0; b < B; ++b)
      for (index_t c = 0; c < C; ++c)
        for (index_t j = 0; j < k; ++j) {
          const index_t i = c + j - pad;
          if (i < 0 || i >= C) continue;
          if (gs) (*gs)[b * C + i] += g[b * C + c] * wv[j];
          if (gw) (*gw)[j] += g[b * C + c] * sv[b * C + i];
        }
  });
}

}  // namespace mssplace::sparse
