#pragma once
// Param<T>: a named tensor a layer owns. Trainable parameters (weight, bias,
// GeM p) carry a gradient; buffers (running_mean, running_var) do not, but
// still appear in state dicts under their PyTorch names.
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "mssplace/core/tensor.hpp"

namespace mssplace {

template <class T = float>
struct Param {
  using scalar_type = T;
  Tensor<T> value;
  Tensor<T> grad;  ///< same shape as value; undefined for buffers
  bool trainable = true;

  Param() = default;
  explicit Param(const Shape& shape, bool is_trainable = true)
      : value(shape), grad(is_trainable ? Tensor<T>(shape) : Tensor<T>()), trainable(is_trainable) {}
  static Param buffer(const Shape& shape) { return Param(shape, false); }

  const Shape& shape() const { return value.shape(); }
  void zero_grad() {
    if (grad.defined()) grad.zero();
  }
};

/// Calls child.visit_parameters with names prefixed "prefix." (PyTorch state-dict style).
template <class V>
struct PrefixVisitor {
  V& inner;
  std::string prefix;
  template <class P>
  void operator()(std::string_view name, P& p) {
    std::string full = prefix;
    full += '.';
    full += name;
    inner(std::string_view(full), p);
  }
};

/// Visits a sub-module's parameters under "name." (no-op for parameter-free layers).
template <class V, class L>
void visit_child(V& v, std::string_view name, L& child) {
  if constexpr (requires { child.visit_parameters(v); }) {
    PrefixVisitor<V> pv{v, std::string(name)};
    child.visit_parameters(pv);
  }
}

/// Visits every parameter and buffer of a layer: v(name, Param&).
template <class L, class V>
void visit_parameters(L& layer, V&& v) {
  if constexpr (requires { layer.visit_parameters(v); }) layer.visit_parameters(v);
}

template <class T, class L>
std::vector<std::pair<std::string, Param<T>*>> named_parameters(L& layer) {
  std::vector<std::pair<std::string, Param<T>*>> out;
  auto collect = [&](std::string_view name, Param<T>& p) { out.emplace_back(std::string(name), &p); };
  visit_parameters(layer, collect);
  return out;
}

/// Number of trainable scalars (what PyTorch's sum(p.numel() for p in parameters()) gives).
template <class L>
index_t parameter_count(L& layer) {
  index_t n = 0;
  auto count = [&](std::string_view, auto& p) {
    if (p.trainable) n += p.value.numel();
  };
  visit_parameters(layer, count);
  return n;
}

/// Zeroes every gradient of a layer.
template <class L>
void zero_grad(L& layer) {
  auto z = [](std::string_view, auto& p) { p.zero_grad(); };
  visit_parameters(layer, z);
}

}  // namespace mssplace
