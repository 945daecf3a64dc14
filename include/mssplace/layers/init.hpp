#pragma once
// Parameter initialisers matching PyTorch's defaults, drawn from an explicit Rng:
// nn.Conv2d / nn.Linear use kaiming_uniform_(a = sqrt(5)) for the weight, which
// is U(-1/sqrt(fan_in), 1/sqrt(fan_in)), and the same bound for the bias.
// Values differ from PyTorch's (another generator); the distribution is the same.
#include <cmath>

#include "mssplace/core/rng.hpp"
#include "mssplace/core/tensor.hpp"

namespace mssplace::init {

/// Fills t with U(lo, hi).
template <class T>
void uniform(Tensor<T>& t, Rng& rng, double lo, double hi) {
  for (index_t i = 0; i < t.numel(); ++i) t[i] = static_cast<T>(rng.uniform(lo, hi));
}

/// Fills t with N(mean, std).
template <class T>
void normal(Tensor<T>& t, Rng& rng, double mean, double std) {
  for (index_t i = 0; i < t.numel(); ++i) t[i] = static_cast<T>(rng.normal(mean, std));
}

/// PyTorch's default for conv/linear weights and biases: U(+-1/sqrt(fan_in)).
template <class T>
void default_uniform(Tensor<T>& t, Rng& rng, index_t fan_in) {
  const double bound = fan_in > 0 ? 1.0 / std::sqrt(static_cast<double>(fan_in)) : 0.0;
  uniform(t, rng, -bound, bound);
}

}  // namespace mssplace::init
