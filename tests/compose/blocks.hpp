#pragma once
// torchvision's ResNet BasicBlock written with the combinators (shared by the
// compose tests): Residual of a Named chain, a Named "downsample" projection
// and a ReLU after the sum. Same state-dict keys as torchvision.
#include <mssplace/compose.hpp>
#include <mssplace/layers.hpp>

namespace testing {

namespace ms = mssplace;

template <int Cin, int Cout, class T>
using BasicBlockMain =
    ms::Sequential<ms::Named<"conv1", ms::Conv2d<Cin, Cout, T>>, ms::Named<"bn1", ms::BatchNorm2d<Cout, T>>,
                   ms::Named<"relu", ms::ReLU<T>>, ms::Named<"conv2", ms::Conv2d<Cout, Cout, T>>,
                   ms::Named<"bn2", ms::BatchNorm2d<Cout, T>>>;

/// BasicBlock with a 1x1 projection shortcut (stride s on conv1 and on the shortcut).
template <int Cin, int Cout, class T = float>
struct DownBlock : ms::Residual<BasicBlockMain<Cin, Cout, T>,
                                ms::Named<"downsample", ms::Sequential<ms::Conv2d<Cin, Cout, T>, ms::BatchNorm2d<Cout, T>>>,
                                ms::ReLU<T>> {
  using Base = typename DownBlock::Residual;
  /// A named block defines its own Options (hiding the Residual's) and maps them down.
  struct Options {
    int stride = 2;
  };
  explicit DownBlock(ms::Rng& rng, Options o = {})
      : Base(rng, {.main = {{.stride = o.stride}, {}, {}, {}, {}}, .shortcut = {{.kernel = 1, .stride = o.stride}, {}}}) {}
};

/// BasicBlock with the identity shortcut.
template <int C, class T = float>
struct IdBlock : ms::Residual<BasicBlockMain<C, C, T>, ms::Identity<ms::Var<T>>, ms::ReLU<T>> {
  using Base = typename IdBlock::Residual;
  using Base::Base;
};

}  // namespace testing
