#pragma once
// Conv2d<Cin, Cout, T>: 2-D convolution over [N, Cin, H, W] -> [N, Cout, Ho, Wo]
// (PyTorch nn.Conv2d, dilation 1, groups 1). Parameters "weight" [Cout, Cin, k, k]
// and, with Options::bias, "bias" [Cout], both U(+-1/sqrt(Cin*k*k)) like PyTorch.
// Options (fixed at construction): kernel 3, stride 1, padding -1 = kernel/2.
#include <string_view>

#include "mssplace/autograd/context.hpp"
#include "mssplace/layers/init.hpp"
#include "mssplace/ops/conv2d.hpp"

namespace mssplace {

template <int Cin, int Cout, class T = float>
struct Conv2d {
  static_assert(Cin > 0 && Cout > 0, "Conv2d<Cin, Cout>: channel counts must be positive");
  using scalar_type = T;
  using input_type = Var<T>;
  using output_type = Var<T>;
  static constexpr int in_channels = Cin;
  static constexpr int out_channels = Cout;

  struct Options {
    int kernel = 3;
    int stride = 1;
    int padding = -1;   ///< -1: kernel / 2 ("same" for odd kernels at stride 1)
    bool bias = false;  ///< ResNet convs have none (BatchNorm follows)
  };

  explicit Conv2d(Rng& rng, Options o = {}) : opt(o) {
    MSSPLACE_CHECK(opt.kernel > 0 && opt.stride > 0, ValueError, "Conv2d: kernel ", opt.kernel, " and stride ",
                   opt.stride, " must be positive");
    if (opt.padding < 0) opt.padding = opt.kernel / 2;
    const index_t fan_in = index_t(Cin) * opt.kernel * opt.kernel;
    weight = Param<T>(Shape{Cout, Cin, opt.kernel, opt.kernel});
    init::default_uniform(weight.value, rng, fan_in);
    if (opt.bias) {
      bias = Param<T>(Shape{Cout});
      init::default_uniform(bias.value, rng, fan_in);
    }
  }

  /// x [N, Cin, H, W] -> [N, Cout, (H + 2p - k)/s + 1, (W + 2p - k)/s + 1].
  output_type forward(Context<T>& ctx, const input_type& x) {
    Var<T> w = ctx.param(weight);
    const ops::Conv2dOptions co{.stride = opt.stride, .padding = opt.padding};
    if (!opt.bias) return ops::conv2d(x, w, nullptr, co);
    Var<T> b = ctx.param(bias);
    return ops::conv2d(x, w, &b, co);
  }

  template <class V>
  void visit_parameters(V& v) {
    v(std::string_view("weight"), weight);
    if (opt.bias) v(std::string_view("bias"), bias);
  }

  Options opt;
  Param<T> weight;
  Param<T> bias;  ///< undefined when !opt.bias
};

}  // namespace mssplace
