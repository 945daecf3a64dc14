#pragma once
// MaxPool2d<T>: nn.MaxPool2d over [N, C, H, W] (padding counts as -inf, floor
// mode). Options default to ResNet's stem pool: kernel 3, stride 2, padding 1.
// Channel-agnostic; no parameters.
#include "mssplace/autograd/context.hpp"
#include "mssplace/ops/pool2d.hpp"

namespace mssplace {

template <class T = float>
struct MaxPool2d {
  using scalar_type = T;
  using input_type = Var<T>;
  using output_type = Var<T>;
  struct Options {
    int kernel = 3;
    int stride = 2;
    int padding = 1;
  };
  explicit MaxPool2d(Rng&, Options o = {}) : opt(o) {}
  output_type forward(Context<T>&, const input_type& x) {
    return ops::max_pool2d(x, ops::Pool2dOptions{.kernel = opt.kernel, .stride = opt.stride, .padding = opt.padding});
  }
  Options opt;
};

}  // namespace mssplace
