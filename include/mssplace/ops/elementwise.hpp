#pragma once
// Elementwise ops on same-shape tensors: add, sub, mul, scale, sum and maximum of a list,
// and full reductions (sum_all, mean_all). Shapes must match exactly (no
// implicit broadcasting: a shape mistake is an error, not a silent broadcast).
#include <algorithm>
#include <memory>
#include <vector>

#include "mssplace/autograd/context.hpp"
#include "mssplace/core/dispatch.hpp"
#include "mssplace/core/parallel.hpp"

namespace mssplace::ops {

namespace detail {
template <class T>
void same_shape(const char* op, const Var<T>& a, const Var<T>& b) {
  MSSPLACE_CHECK(a.shape() == b.shape(), ShapeError, op, ": operands have shapes ", a.shape().str(), " and ",
                 b.shape().str(), "; they must be equal");
}
// y += s * x, parallel for large tensors.
template <class T>
void axpy(Tensor<T>& y, const Tensor<T>& x, T s) {
  const index_t n = x.numel();
  constexpr index_t chunk = 1 << 16;
  T* yp = y.data();
  const T* xp = x.data();
  parallel_for_isa(0, (n + chunk - 1) / chunk, [&](index_t c) {
    const index_t lo = c * chunk, hi = std::min(n, lo + chunk);
    for (index_t i = lo; i < hi; ++i) yp[i] += s * xp[i];
  });
}
// out = a + s * b, parallel for large tensors.
template <class T>
Tensor<T> add_scaled(const Tensor<T>& a, const Tensor<T>& b, T s) {
  Tensor<T> out = Tensor<T>::empty(a.shape());
  const index_t n = a.numel();
  constexpr index_t chunk = 1 << 16;
  T* op = out.data();
  const T *ap = a.data(), *bp = b.data();
  parallel_for_isa(0, (n + chunk - 1) / chunk, [&](index_t c) {
    for (index_t i = c * chunk, e = std::min(n, i + chunk); i < e; ++i) op[i] = ap[i] + s * bp[i];
  });
  return out;
}
}  // namespace detail

/// a + b. Backward: da += g, db += g (g itself is passed on: no copy).
template <class T>
Var<T> add(const Var<T>& a, const Var<T>& b) {
  detail::same_shape("add", a, b);
  return a.context().record("add", detail::add_scaled(a.value(), b.value(), T(1)), {a, b},
                            [a, b](Context<T>& c, const Tensor<T>& g) {
                              c.grad_add(a, g);
                              c.grad_add(b, g);
                            });
}

/// a - b. Backward: da += g, db -= g.
template <class T>
Var<T> sub(const Var<T>& a, const Var<T>& b) {
  detail::same_shape("sub", a, b);
  return a.context().record("sub", detail::add_scaled(a.value(), b.value(), T(-1)), {a, b},
                            [a, b](Context<T>& c, const Tensor<T>& g) {
                              c.grad_add(a, g);
                              if (auto* gb = c.grad_sink(b)) detail::axpy(*gb, g, T(-1));
                            });
}

/// a * b (Hadamard). Backward: da += g*b, db += g*a.
template <class T>
Var<T> mul(const Var<T>& a, const Var<T>& b) {
  detail::same_shape("mul", a, b);
  auto& ctx = a.context();
  Tensor<T> out = Tensor<T>::empty(a.shape());
  out.array() = a.value().array() * b.value().array();
  Tensor<T> av = a.value(), bv = b.value();
  return ctx.record("mul", std::move(out), {a, b}, [a, b, av, bv](Context<T>& c, const Tensor<T>& g) {
    if (auto* ga = c.grad_sink(a)) ga->array() += g.array() * bv.array();
    if (auto* gb = c.grad_sink(b)) gb->array() += g.array() * av.array();
  });
}

/// s * x for a constant s. Backward: dx += s*g.
template <class T>
Var<T> scale(const Var<T>& x, T s) {
  auto& ctx = x.context();
  Tensor<T> out = Tensor<T>::empty(x.shape());
  out.array() = x.value().array() * s;
  return ctx.record("scale", std::move(out), {x}, [x, s](Context<T>& c, const Tensor<T>& g) {
    if (auto* gx = c.grad_sink(x)) detail::axpy(*gx, g, s);
  });
}

/// Sum of a non-empty list of same-shape values. Backward: every input += g (passed on, no copy).
template <class T>
Var<T> sum(const std::vector<Var<T>>& xs) {
  MSSPLACE_CHECK(!xs.empty(), ShapeError, "sum: empty list");
  for (const auto& x : xs) detail::same_shape("sum", xs[0], x);
  auto& ctx = xs[0].context();
  Tensor<T> out = xs[0].value().clone();
  for (std::size_t i = 1; i < xs.size(); ++i) out.array() += xs[i].value().array();
  return ctx.record_n("sum", std::move(out), xs, [xs](Context<T>& c, const Tensor<T>& g) {
    for (const auto& x : xs) c.grad_add(x, g);
  });
}

/// Elementwise maximum of a non-empty list of same-shape values (torch.stack(xs).max(0).values).
/// Backward: each element's gradient goes to the first input holding the maximum, dx_k += g where
/// argmax = k (like torch.max(dim)'s indices; a tie between real-valued features is measure-zero).
template <class T>
Var<T> maximum(const std::vector<Var<T>>& xs) {
  MSSPLACE_CHECK(!xs.empty(), ShapeError, "maximum: empty list");
  MSSPLACE_CHECK(xs.size() <= 255, ShapeError, "maximum: at most 255 inputs, got ", xs.size());
  for (const auto& x : xs) detail::same_shape("maximum", xs[0], x);
  auto& ctx = xs[0].context();
  Tensor<T> out = xs[0].value().clone();
  const index_t n = out.numel();
  auto arg = std::make_shared<std::vector<unsigned char>>(static_cast<std::size_t>(n), 0);
  T* o = out.data();
  for (std::size_t k = 1; k < xs.size(); ++k) {
    const T* x = xs[k].value().data();
    for (index_t i = 0; i < n; ++i)
      if (x[i] > o[i]) {
        o[i] = x[i];
        (*arg)[static_cast<std::size_t>(i)] = static_cast<unsigned char>(k);
      }
  }
  return ctx.record_n("maximum", std::move(out), xs, [xs, arg, n](Context<T>& c, const Tensor<T>& g) {
    for (std::size_t k = 0; k < xs.size(); ++k)
      if (auto* gx = c.grad_sink(xs[k])) {
        T* d = gx->data();
        const T* gp = g.data();
        for (index_t i = 0; i < n; ++i)
          if ((*arg)[static_cast<std::size_t>(i)] == k) d[i] += gp[i];
      }
  });
}

/// Sum of all elements, shape []. Backward: dx += g (broadcast).
template <class T>
Var<T> sum_all(const Var<T>& x) {
  auto& ctx = x.context();
  Tensor<T> out = Tensor<T>::full(Shape{}, x.value().array().sum());
  return ctx.record("sum_all", std::move(out), {x}, [x](Context<T>& c, const Tensor<T>& g) {
    if (auto* gx = c.grad_sink(x)) gx->array() += g[0];
  });
}

/// Mean of all elements, shape []. Backward: dx += g / n.
template <class T>
Var<T> mean_all(const Var<T>& x) {
  auto& ctx = x.context();
  const index_t n = x.value().numel();
  MSSPLACE_CHECK(n > 0, ShapeError, "mean_all: empty tensor");
  Tensor<T> out = Tensor<T>::full(Shape{}, x.value().array().sum() / T(n));
  return ctx.record("mean_all", std::move(out), {x}, [x, n](Context<T>& c, const Tensor<T>& g) {
    if (auto* gx = c.grad_sink(x)) gx->array() += g[0] / T(n);
  });
}

}  // namespace mssplace::ops
