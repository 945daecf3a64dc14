#pragma once
// Sparse efficient channel attention (OPR src/opr/modules/eca.py; reference §5.3-5.4):
//   ECA<C>:  s_b = mean over the voxels of sample b; a_b = sigmoid(conv1d_k(s_b));
//            y = x * a_b per sample. k from C: t = int(|(log2 C + 1) / 2|), k = t odd ? t : t + 1.
//            Parameter "conv.weight" [1, 1, k], PyTorch Conv1d default init U(+-1/sqrt(k)).
// The residual blocks that use it are models/sparse_blocks.hpp.
#include <cmath>
#include <string_view>

#include "mssplace/autograd/context.hpp"
#include "mssplace/layers/init.hpp"
#include "mssplace/ops/activation.hpp"
#include "mssplace/sparse/channel_conv.hpp"
#include "mssplace/sparse/elementwise.hpp"
#include "mssplace/sparse/pooling.hpp"

namespace mssplace {

template <int C, class T = float>
struct ECA {
  using scalar_type = T;
  using input_type = sparse::SparseTensor<3, T>;
  using output_type = sparse::SparseTensor<3, T>;
  static constexpr int in_channels = C, out_channels = C;
  struct Options {};

  static int kernel_size() {
    const int t = static_cast<int>(std::abs((std::log2(double(C)) + 1.0) / 2.0));
    return t % 2 ? t : t + 1;
  }

  explicit ECA(Rng& rng, Options = {}) : weight(Shape{1, 1, kernel_size()}) {
    init::default_uniform(weight.value, rng, kernel_size());
  }

  output_type forward(Context<T>& ctx, const input_type& x) {
    MSSPLACE_CHECK(x.channels() == C, ShapeError, "ECA: input has ", x.channels(), " channels, expected ", C);
    Var<T> a = ops::sigmoid(sparse::channel_conv1d(sparse::global_avg_pool(x), ctx.param(weight)));
    return sparse::broadcast_mul(x, a);
  }
  template <class V>
  void visit_parameters(V& v) {
    v(std::string_view("conv.weight"), weight);
  }

  Param<T> weight;
};

}  // namespace mssplace
