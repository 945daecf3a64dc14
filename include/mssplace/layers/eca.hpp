#pragma once
// Sparse efficient channel attention and the residual blocks of MinkFPN
// (OPR src/opr/modules/eca.py, ME modules/resnet_block.py; reference §5.3-5.4):
//   ECA<C>:  s_b = mean over the voxels of sample b; a_b = sigmoid(conv1d_k(s_b));
//            y = x * a_b per sample. k from C: t = int(|(log2 C + 1) / 2|), k = t odd ? t : t + 1.
//            Parameter "conv.weight" [1, 1, k], PyTorch Conv1d default init U(+-1/sqrt(k)).
//   SparseBasicBlock<D, Cin, P> (ME BasicBlock) / ECABasicBlock<D, Cin, P> (stride 1):
//            h = relu(norm1(conv1(x))); h = norm2(conv2(h)); [h = eca(h)];
//            r = Cin != P ? downsample(x) = BN(Conv1x1(x)) : x;  out = relu(h + r).
//   Names: conv1.kernel, norm1.bn.*, conv2.kernel, norm2.bn.*, eca.conv.weight,
//          downsample.0.kernel, downsample.1.bn.*.
#include <cmath>
#include <string_view>
#include <type_traits>

#include "mssplace/layers/sparse_batch_norm.hpp"
#include "mssplace/layers/sparse_conv.hpp"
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

namespace detail {
struct NoLayer {
  NoLayer(Rng&) {}
};

template <int D, int Cin, int P, bool UseEca, class T>
struct MinkBasicBlock {
  using scalar_type = T;
  using input_type = sparse::SparseTensor<D, T>;
  using output_type = sparse::SparseTensor<D, T>;
  static constexpr int in_channels = Cin, out_channels = P;
  static constexpr bool has_downsample = Cin != P;
  struct Options {
    double bn_momentum = 0.1;
  };
  struct Downsample {
    SparseConv<D, Cin, P, T> conv;
    SparseBatchNorm<P, T> bn;
    Downsample(Rng& rng, double m) : conv(rng, {.kernel = 1}), bn(rng, {.momentum = m}) {}
    template <class V>
    void visit_parameters(V& v) {
      visit_child(v, "0", conv);
      visit_child(v, "1", bn);
    }
  };

  explicit MinkBasicBlock(Rng& rng, Options o = {})
      : conv1(rng, {.kernel = 3}), norm1(rng, {.momentum = o.bn_momentum}), conv2(rng, {.kernel = 3}),
        norm2(rng, {.momentum = o.bn_momentum}), eca(rng), downsample(make_downsample(rng, o)) {}

  output_type forward(Context<T>& ctx, const input_type& x) {
    auto h = sparse::relu(norm1.forward(ctx, conv1.forward(ctx, x)));
    h = norm2.forward(ctx, conv2.forward(ctx, h));
    if constexpr (UseEca) h = eca.forward(ctx, h);
    if constexpr (has_downsample) {
      auto r = downsample.bn.forward(ctx, downsample.conv.forward(ctx, x));
      return sparse::relu(sparse::add(h, r));
    } else {
      return sparse::relu(sparse::add(h, x));
    }
  }
  template <class V>
  void visit_parameters(V& v) {
    visit_child(v, "conv1", conv1);
    visit_child(v, "norm1", norm1);
    visit_child(v, "conv2", conv2);
    visit_child(v, "norm2", norm2);
    if constexpr (UseEca) visit_child(v, "eca", eca);
    if constexpr (has_downsample) visit_child(v, "downsample", downsample);
  }

  SparseConv<D, Cin, P, T> conv1;
  SparseBatchNorm<P, T> norm1;
  SparseConv<D, P, P, T> conv2;
  SparseBatchNorm<P, T> norm2;
  std::conditional_t<UseEca, ECA<P, T>, NoLayer> eca;
  std::conditional_t<has_downsample, Downsample, NoLayer> downsample;

 private:
  static auto make_downsample(Rng& rng, const Options& o) {
    if constexpr (has_downsample)
      return Downsample(rng, o.bn_momentum);
    else
      return NoLayer(rng);
  }
};
}  // namespace detail

/// MinkowskiEngine's BasicBlock (two 3x3x3 convs, BN, residual); "Sparse" avoids the dense ResNet BasicBlock.
template <int D, int Cin, int P, class T = float>
struct SparseBasicBlock : detail::MinkBasicBlock<D, Cin, P, false, T> {
  using detail::MinkBasicBlock<D, Cin, P, false, T>::MinkBasicBlock;
};
/// OPR's MinkECABasicBlock: BasicBlock with ECA after the second BN (MinkLoc3Dv2).
template <int D, int Cin, int P, class T = float>
struct ECABasicBlock : detail::MinkBasicBlock<D, Cin, P, true, T> {
  using detail::MinkBasicBlock<D, Cin, P, true, T>::MinkBasicBlock;
};

}  // namespace mssplace
