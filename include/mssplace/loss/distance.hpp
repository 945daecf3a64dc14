#pragma once
// EuclideanDistance: the distance policy of MSSPlace's metric learning
// (pytorch-metric-learning LpDistance(p=2, power=1, normalize_embeddings=False)):
// plain L2 on raw descriptors, never normalised (reference §1.2, §8.2).
//   matrix(x): the detached [B, B] distance matrix the miner reads;
//   pairs(x, i, j): a differentiable vector d_k = ||x_{i_k} - x_{j_k}||.
#include <algorithm>
#include <cmath>
#include <cstring>
#include <type_traits>
#include <utility>
#include <vector>

#include "mssplace/autograd/context.hpp"
#include "mssplace/contracts/metric_learning.hpp"
#include "mssplace/core/isa.hpp"
#include "mssplace/core/parallel.hpp"
#include "mssplace/loss/distance_kernel.hpp"

namespace mssplace {

struct EuclideanDistance {
  /// [B, D] -> [B, B] (no gradient). Computed per pair (not by the ||a||^2 - 2ab
  /// + ||b||^2 expansion) so zero and tiny distances are exact, as torch.cdist is.
  template <class T>
  Tensor<T> matrix(const Tensor<T>& x) const {
    check_rank("EuclideanDistance", "embeddings", x.shape(), 2);
    const index_t b = x.dim(0);
    Tensor<T> out = Tensor<T>::empty(Shape{b, b});
#if MSSPLACE_VECTOR_EXT
    if constexpr (std::is_same_v<T, float>) {
      if (active_isa() == Isa::avx512) {
        // Block rows r and nb-1-r go to the same task so the triangle splits evenly;
        // threads from b ~ 60 as the Eigen loop below (at b = 16 the whole matrix is ~1.5 us).
        const index_t d = x.dim(1), nb = (b + 3) / 4;
        const float* xp = x.data();
        float* o = out.data();
        parallel_for(0, (nb + 1) / 2, [&](index_t r) {
          detail::distance_block_row(xp, b, d, r, o);
          if (nb - 1 - r != r) detail::distance_block_row(xp, b, d, nb - 1 - r, o);
        }, 8);
        return out;
      }
    }
#endif
    // Upper triangle only, mirrored: ||a - b|| and ||b - a|| are bitwise equal.
    // Rows r and b-1-r go to the same task so the triangle splits evenly.
    auto row = [&](index_t i) {
      out[i * b + i] = row_distance(x, i, i);  // 0, or NaN for a non-finite row
      for (index_t j = i + 1; j < b; ++j) out[i * b + j] = out[j * b + i] = row_distance(x, i, j);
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
  Var<T> pairs(const Var<T>& x, std::vector<index_t> i, std::vector<index_t> j) const {
    check_rank("EuclideanDistance::pairs", "embeddings", x.shape(), 2);
    MSSPLACE_CHECK(i.size() == j.size(), ShapeError, "EuclideanDistance::pairs: ", i.size(), " first indices but ",
                   j.size(), " second indices");
    const index_t b = x.dim(0), k = static_cast<index_t>(i.size());
    for (std::size_t t = 0; t < i.size(); ++t)
      MSSPLACE_CHECK(i[t] >= 0 && i[t] < b && j[t] >= 0 && j[t] < b, ShapeError,
                     "EuclideanDistance::pairs: index pair (", i[t], ", ", j[t], ") outside a batch of ", b);
    Tensor<T> out = Tensor<T>::empty(Shape{k});
    forward_pairs(x.value(), i, j, out);
    Tensor<T> xv = x.value(), dv = out;
    return x.context().record("euclidean_pairs", std::move(out), {x},
                              [x, i = std::move(i), j = std::move(j), xv, dv](Context<T>& c, const Tensor<T>& g) {
                                if (auto* gx = c.grad_sink(x)) backward_pairs(xv, i, j, dv, g, *gx);
                              });
  }

 private:
  /// ||x_a - x_b|| for rows a and b of x: the one norm that matrix() and pairs() both call
  /// (the Eigen path). Never inlined, so every entry is the same compiled code wherever it
  /// is called from: a pair distance equals the matrix entry bitwise by construction.
  template <class T>
  [[gnu::noinline]] static T row_distance(const Tensor<T>& x, index_t a, index_t b) {
    const auto m = x.matrix();
    return (m.row(a) - m.row(b)).norm();
  }

  /// gx_r += sum over the pairs t that touch row r of s_t (x_r - x_other), s_t = g_t / d_t
  /// (dx_i += g u, dx_j -= g u above). Gathered row by row, each row's pairs in order
  /// of t (so a row sums in the same order as a loop over t): a gradient row is built
  /// in registers instead of 2K scattered read-modify-writes of whole rows.
  template <class T>
  static void backward_pairs(const Tensor<T>& x, const std::vector<index_t>& i, const std::vector<index_t>& j,
                             const Tensor<T>& d, const Tensor<T>& g, Tensor<T>& gx) {
    const auto b = static_cast<std::size_t>(x.dim(0));
    // row r's pairs are touch[start[r], start[r + 1]) once filled (counting sort)
    std::vector<std::size_t> start(b + 2, 0);
    for (std::size_t t = 0; t < i.size(); ++t)
      if (d[static_cast<index_t>(t)] != T(0))
        ++start[static_cast<std::size_t>(i[t]) + 2], ++start[static_cast<std::size_t>(j[t]) + 2];
    for (std::size_t r = 2; r < b + 2; ++r) start[r] += start[r - 1];
    std::vector<std::pair<index_t, T>> touch(start[b + 1]);  // (other row, s_t)
    for (std::size_t t = 0; t < i.size(); ++t) {
      const T dist = d[static_cast<index_t>(t)];
      if (dist == T(0)) continue;  // subgradient 0
      const T s = g[static_cast<index_t>(t)] / dist;
      touch[start[static_cast<std::size_t>(i[t]) + 1]++] = {j[t], s};
      touch[start[static_cast<std::size_t>(j[t]) + 1]++] = {i[t], s};
    }
    for (std::size_t r = 0; r < b; ++r) {
      const std::pair<index_t, T>*lo = touch.data() + start[r], *hi = touch.data() + start[r + 1];
      const auto row = static_cast<index_t>(r);
#if MSSPLACE_VECTOR_EXT
      if constexpr (std::is_same_v<T, float>) {
        if (active_isa() == Isa::avx512) {
          const index_t dim = x.dim(1);
          detail::gather_row(gx.data() + row * dim, x.data() + row * dim, x.data(), dim, lo, hi);
          continue;
        }
      }
#endif
      auto gm = gx.matrix();
      const auto xm = x.matrix();
      for (auto* p = lo; p != hi; ++p) gm.row(row) += p->second * (xm.row(row) - xm.row(p->first));
    }
  }

  /// out[t] = ||x_{i_t} - x_{j_t}||; on the avx512 path float goes 16 pairs at a time
  /// through the matrix kernel, else row_distance: either way d(a, b) here equals
  /// matrix(x)(a, b) bitwise.
  template <class T>
  static void forward_pairs(const Tensor<T>& x, const std::vector<index_t>& i, const std::vector<index_t>& j,
                            Tensor<T>& out) {
#if MSSPLACE_VECTOR_EXT
    if constexpr (std::is_same_v<T, float>) {
      if (active_isa() == Isa::avx512) {
        detail::pair_distances(x.data(), x.dim(1), i.data(), j.data(), out.numel(), out.data());
        return;
      }
    }
#endif
    for (std::size_t t = 0; t < i.size(); ++t) out[static_cast<index_t>(t)] = row_distance(x, i[t], j[t]);
  }
};

static_assert(check_distance<EuclideanDistance>());

}  // namespace mssplace
