#pragma once
// EuclideanDistance: the distance policy of MSSPlace's metric learning
// (pytorch-metric-learning LpDistance(p=2, power=1, normalize_embeddings=False)):
// plain L2 on raw descriptors, never normalised (reference §1.2, §8.2).
//   matrix(x): the detached [B, B] distance matrix the miner reads;
//   pairs(x, i, j): a differentiable vector d_k = ||x_{i_k} - x_{j_k}||.
#include <cmath>
#include <vector>

#include "mssplace/autograd/context.hpp"
#include "mssplace/core/parallel.hpp"

namespace mssplace {

struct EuclideanDistance {
  /// [B, D] -> [B, B] (no gradient). Computed per pair (not by the ||a||^2 - 2ab
  /// + ||b||^2 expansion) so zero and tiny distances are exact, as torch.cdist is.
  template <class T>
  Tensor<T> matrix(const Tensor<T>& x) const {
    check_rank("EuclideanDistance", "embeddings", x.shape(), 2);
    const index_t b = x.dim(0);
    Tensor<T> out = Tensor<T>::empty(Shape{b, b});
    const auto m = x.matrix();
    // Upper triangle only, mirrored: ||a - b|| and ||b - a|| are bitwise equal.
    // Rows r and b-1-r go to the same task so the triangle splits evenly.
    auto row = [&](index_t i) {
      out[i * b + i] = (m.row(i) - m.row(i)).norm();  // 0, or NaN for a non-finite row
      for (index_t j = i + 1; j < b; ++j) out[i * b + j] = out[j * b + i] = (m.row(i) - m.row(j)).norm();
    };
    parallel_for(0, (b + 1) / 2, [&](index_t r) {
      row(r);
      if (b - 1 - r != r) row(b - 1 - r);
    }, 32);
    return out;
  }

  /// d_k = ||x_{i_k} - x_{j_k}||, shape [K].
  /// Backward: with u_k = (x_i - x_j) / d_k, dx_i += g_k u_k and dx_j -= g_k u_k;
  /// at d_k = 0 the subgradient 0 is used (torch.cdist does the same).
  template <class T>
  Var<T> pairs(const Var<T>& x, const std::vector<index_t>& i, const std::vector<index_t>& j) const {
    check_rank("EuclideanDistance::pairs", "embeddings", x.shape(), 2);
    MSSPLACE_CHECK(i.size() == j.size(), ShapeError, "EuclideanDistance::pairs: ", i.size(), " first indices but ",
                   j.size(), " second indices");
    const index_t b = x.dim(0), k = static_cast<index_t>(i.size());
    for (std::size_t t = 0; t < i.size(); ++t)
      MSSPLACE_CHECK(i[t] >= 0 && i[t] < b && j[t] >= 0 && j[t] < b, ShapeError,
                     "EuclideanDistance::pairs: index pair (", i[t], ", ", j[t], ") outside a batch of ", b);
    const auto m = x.value().matrix();
    Tensor<T> out = Tensor<T>::empty(Shape{k});
    for (index_t t = 0; t < k; ++t) out[t] = (m.row(i[t]) - m.row(j[t])).norm();
    Tensor<T> xv = x.value(), dv = out;
    return x.context().record("euclidean_pairs", std::move(out), {x},
                              [x, i, j, xv, dv](Context<T>& c, const Tensor<T>& g) {
                                auto* gx = c.grad_sink(x);
                                if (!gx) return;
                                auto gm = gx->matrix();
                                const auto xm = xv.matrix();
                                for (std::size_t t = 0; t < i.size(); ++t) {
                                  const T d = dv[static_cast<index_t>(t)];
                                  if (d == T(0)) continue;
                                  const T s = g[static_cast<index_t>(t)] / d;
                                  gm.row(i[t]) += s * (xm.row(i[t]) - xm.row(j[t]));
                                  gm.row(j[t]) -= s * (xm.row(i[t]) - xm.row(j[t]));
                                }
                              });
  }
};

}  // namespace mssplace
