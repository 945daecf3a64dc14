#pragma once
// Layer normalisation over the last dimension (torch.nn.functional.layer_norm
// with normalized_shape = [D]): x [.., D], weight [D], bias [D];
//   y = (x - mean) / sqrt(var + eps) * weight + bias, var biased (divide by D).
#include <cmath>
#include <vector>

#include "mssplace/autograd/context.hpp"
#include "mssplace/core/parallel.hpp"

namespace mssplace::ops {

/// Backward, per row with xhat = (x - mu) r, r = 1/sqrt(var + eps), h = g * weight:
///   dx = r (h - mean(h) - xhat mean(h xhat))   (the mean and var terms of d xhat / dx),
///   dweight += sum_rows g xhat,  dbias += sum_rows g.
template <class T>
Var<T> layer_norm(const Var<T>& x, const Var<T>& weight, const Var<T>& bias, double eps = 1e-5) {
  const Shape& s = x.shape();
  MSSPLACE_CHECK(s.rank() >= 1, ShapeError, "layer_norm: x has shape ", s.str(), ", expected rank >= 1");
  const index_t D = s[s.rank() - 1];
  MSSPLACE_CHECK(D > 0, ShapeError, "layer_norm: x ", s.str(), " has an empty last dim");
  check_shape("layer_norm", "weight", weight.shape(), Shape{D});
  check_shape("layer_norm", "bias", bias.shape(), Shape{D});
  const index_t rows = s.numel() / D;
  const Tensor<T> xv = x.value();
  Tensor<T> xhat = Tensor<T>::empty(Shape{rows, D});
  Tensor<T> rstd = Tensor<T>::empty(Shape{rows});
  Tensor<T> out = Tensor<T>::empty(s);
  const auto w = weight.value().row_vector();
  const auto b = bias.value().row_vector();
  const index_t min_par = rows * D >= (1 << 14) ? 2 : rows + 1;
  const auto xm = xv.matrix(rows, D);
  auto hm = xhat.matrix();
  auto om = out.matrix(rows, D);
  parallel_for(0, rows, [&](index_t r) {
    const T mu = xm.row(r).sum() / T(D);
    hm.row(r) = xm.row(r).array() - mu;
    const T var = hm.row(r).squaredNorm() / T(D);
    const T rs = T(1) / std::sqrt(var + T(eps));
    rstd[r] = rs;
    hm.row(r) *= rs;
    om.row(r) = hm.row(r).cwiseProduct(w) + b;
  }, min_par);
  auto& ctx = x.context();
  return ctx.record("layer_norm", std::move(out), {x, weight, bias},
                    [x, weight, bias, xhat, rstd, rows, D, min_par](Context<T>& c, const Tensor<T>& g) {
    const auto gm = g.matrix(rows, D);
    const auto hm = xhat.matrix();
    if (auto* gx = c.grad_sink(x)) {
      const auto w = weight.value().row_vector();
      auto dm = gx->matrix(rows, D);
      parallel_for(0, rows, [&](index_t r) {
        const Eigen::Matrix<T, 1, Eigen::Dynamic> h = gm.row(r).cwiseProduct(w);
        const T mh = h.sum() / T(D);
        const T mhx = h.dot(hm.row(r)) / T(D);
        dm.row(r).array() += rstd[r] * (h.array() - mh - hm.row(r).array() * mhx);
      }, min_par);
    }
    if (auto* gw = c.grad_sink(weight)) gw->row_vector() += gm.cwiseProduct(hm).colwise().sum();
    if (auto* gb = c.grad_sink(bias)) gb->row_vector() += gm.colwise().sum();
  });
}

}  // namespace mssplace::ops
