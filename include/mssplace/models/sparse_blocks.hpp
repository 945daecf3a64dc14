#pragma once
// The residual blocks of MinkFPN (ME modules/resnet_block.py, OPR src/opr/modules/eca.py;
// reference §5.3-5.4), assembled from compose/ (Residual, Sequential, Named), not written out:
//   SparseBasicBlock<D, Cin, P> (ME BasicBlock) / ECABasicBlock<D, Cin, P> (stride 1):
//            h = relu(norm1(conv1(x))); h = norm2(conv2(h)); [h = eca(h)];
//            r = Cin != P ? downsample(x) = BN(Conv1x1(x)) : x;  out = relu(h + r).
//   Names: conv1.kernel, norm1.bn.*, conv2.kernel, norm2.bn.*, eca.conv.weight,
//          downsample.0.kernel, downsample.1.bn.*.
// Residual builds (and runs) the main path, then the shortcut, then the ReLU: the
// order of the Rng draws and of the ops of the hand-written block it replaced.
#include <tuple>
#include <type_traits>

#include "mssplace/compose/identity.hpp"
#include "mssplace/compose/named.hpp"
#include "mssplace/compose/residual.hpp"
#include "mssplace/compose/sequential.hpp"
#include "mssplace/layers/eca.hpp"
#include "mssplace/layers/sparse_batch_norm.hpp"
#include "mssplace/layers/sparse_conv.hpp"
#include "mssplace/layers/sparse_relu.hpp"

namespace mssplace {

namespace detail {
template <int D, int Cin, int P, bool UseEca, class T>
struct MinkBlockParts {
  using Conv1 = Named<"conv1", SparseConv<D, Cin, P, T>>;
  using Norm1 = Named<"norm1", SparseBatchNorm<P, T>>;
  using Conv2 = Named<"conv2", SparseConv<D, P, P, T>>;
  using Norm2 = Named<"norm2", SparseBatchNorm<P, T>>;
  using Main = std::conditional_t<UseEca, Sequential<Conv1, Norm1, SparseReLU<D, T>, Conv2, Norm2, Named<"eca", ECA<P, T>>>,
                                  Sequential<Conv1, Norm1, SparseReLU<D, T>, Conv2, Norm2>>;
  static constexpr bool has_downsample = Cin != P;
  using Shortcut = std::conditional_t<has_downsample,
                                      Named<"downsample", Sequential<SparseConv<D, Cin, P, T>, SparseBatchNorm<P, T>>>,
                                      Identity<sparse::SparseTensor<D, T>>>;
  using Block = Residual<Main, Shortcut, SparseReLU<D, T>>;
};

template <int D, int Cin, int P, bool UseEca, class T>
struct MinkBasicBlock : MinkBlockParts<D, Cin, P, UseEca, T>::Block {
  using Parts = MinkBlockParts<D, Cin, P, UseEca, T>;
  using Base = typename Parts::Block;
  static constexpr bool has_downsample = Parts::has_downsample;
  struct Options {
    double bn_momentum = 0.1;
  };

  explicit MinkBasicBlock(Rng& rng, Options o = {}) : Base(rng, base_options(o)) {}

 private:
  static typename Base::Options base_options(const Options& o) {
    typename Base::Options b;
    const typename SparseConv<D, Cin, P, T>::Options k3{.kernel = 3};
    const sparse::BatchNormOptions bn{.momentum = o.bn_momentum};
    if constexpr (UseEca)
      b.main = {k3, bn, {}, {.kernel = 3}, bn, {}};
    else
      b.main = {k3, bn, {}, {.kernel = 3}, bn};
    if constexpr (has_downsample) b.shortcut = {{.kernel = 1}, bn};
    return b;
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
