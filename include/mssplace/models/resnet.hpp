#pragma once
// ResNet18 as MSSPlace uses it (He et al. 2016; torchvision resnet18; OPR
// src/opr/modules/feature_extractors/resnet.py, mssplace-reference.md §2.1):
//   BasicBlock<Cin, Cout, Stride>   torchvision's block: conv3x3(s)-bn-relu-conv3x3-bn (+ downsample) -relu
//   ResNet18Trunk<Cin>              conv1 7x7/2, bn1, relu, maxpool 3x3/2, layer1, layer2, layer3
//                                   (layer4, avgpool and fc dropped): [N, Cin, H, W] -> [N, 256, H/16, W/16]
//   ResNet18FPN<Cin, Lateral>       the trunk + the lateral 1x1 conv 256 -> Lateral with bias
//                                   (ResNetFPNFeatureExtractor, fh_num_bottom_up 4, fh_num_top_down 0);
//                                   no activation after it, so outputs can be negative.
// State-dict names are OPR's: resnet_fe.0.weight (conv1), resnet_fe.1.* (bn1), resnet_fe.4.0.conv1.weight
// (layer1.0), resnet_fe.5.0.downsample.0.weight, ..., fh_conv1x1.4.weight / .bias. Initialisation is
// torchvision's: convs kaiming-normal (fan_out, relu), BN gamma 1 beta 0; with Cin != 3 conv1 is a fresh
// PyTorch-default Conv2d (OPR replaces it); the lateral conv has PyTorch's default init.
// Output sizes follow PyTorch's floor rule, so odd image sizes work.
#include <cmath>
#include <string_view>
#include <type_traits>

#include "mssplace/autograd/context.hpp"
#include "mssplace/compose/repeat.hpp"
#include "mssplace/compose/sequential.hpp"
#include "mssplace/layers/activation.hpp"
#include "mssplace/layers/batch_norm.hpp"
#include "mssplace/layers/conv2d.hpp"
#include "mssplace/ops/conv2d_fused.hpp"
#include "mssplace/layers/init.hpp"
#include "mssplace/layers/pool2d.hpp"
#include "mssplace/ops/activation.hpp"
#include "mssplace/ops/elementwise.hpp"

namespace mssplace {

namespace detail {
struct NoDownsample {
  template <class V>
  void visit_parameters(V&) {}
};
/// torchvision's conv init: kaiming_normal_(mode='fan_out', nonlinearity='relu').
template <class T>
void kaiming_normal_fan_out(Param<T>& w, Rng& rng) {
  const Shape& s = w.value.shape();
  const double fan_out = double(s[0]) * double(s[2]) * double(s[3]);
  init::normal(w.value, rng, 0.0, std::sqrt(2.0 / fan_out));
}
}  // namespace detail

/// torchvision BasicBlock: y = relu(bn2(conv2(relu(bn1(conv1(x))))) + shortcut(x)), where the
/// shortcut is downsample = conv1x1(stride) + bn when Stride != 1 or Cin != Cout, else x.
template <int Cin, int Cout, int Stride = 1, class T = float>
struct BasicBlock {
  static_assert(Stride == 1 || Stride == 2, "BasicBlock: Stride must be 1 or 2");
  using scalar_type = T;
  using input_type = Var<T>;
  using output_type = Var<T>;
  static constexpr int in_channels = Cin;
  static constexpr int out_channels = Cout;
  static constexpr bool has_downsample = Stride != 1 || Cin != Cout;
  using Downsample = std::conditional_t<has_downsample, Sequential<Conv2d<Cin, Cout, T>, BatchNorm2d<Cout, T>>,
                                        detail::NoDownsample>;

  explicit BasicBlock(Rng& rng)
      : conv1(rng, {.kernel = 3, .stride = Stride, .padding = 1}),
        bn1(rng),
        conv2(rng, {.kernel = 3, .stride = 1, .padding = 1}),
        bn2(rng),
        downsample(make_downsample(rng)) {
    detail::kaiming_normal_fan_out(conv1.weight, rng);
    detail::kaiming_normal_fan_out(conv2.weight, rng);
    if constexpr (has_downsample) detail::kaiming_normal_fan_out(downsample.template get<0>().weight, rng);
  }

  /// [N, Cin, H, W] -> [N, Cout, floor((H - 1) / Stride) + 1, floor((W - 1) / Stride) + 1].
  output_type forward(Context<T>& ctx, const input_type& x) {
    if (!ctx.keeps_tape()) return forward_folded(ctx, x);
    // With a tape: BatchNorm + (shortcut) + ReLU as one op each (ops::batch_norm_relu).
    const Var<T> y = bn1.forward_relu(ctx, conv1.forward(ctx, x));
    if constexpr (has_downsample) {
      const Var<T> s = downsample.forward(ctx, x);
      return bn2.forward_relu(ctx, conv2.forward(ctx, y), &s);
    } else {
      return bn2.forward_relu(ctx, conv2.forward(ctx, y), &x);
    }
  }

  /// Eval without gradients: each conv + BatchNorm (+ shortcut) + ReLU as one fused op
  /// (BatchNorm folded into the weights, ops/conv2d_fused.hpp); same values up to rounding.
  output_type forward_folded(Context<T>& ctx, const input_type& x) {
    auto fused = [&](const auto& conv, const auto& bn, const Var<T>& in, const Var<T>* res, bool relu) {
      return ops::conv2d_bn_eval(ctx, in, conv.weight.value, bn.weight.value, bn.bias.value, bn.running_mean.value,
                                 bn.running_var.value, res, relu, {conv.opt.stride, conv.opt.padding}, {bn.opt.eps});
    };
    const Var<T> y = fused(conv1, bn1, x, nullptr, true);
    if constexpr (has_downsample) {
      const Var<T> s = fused(downsample.template get<0>(), downsample.template get<1>(), x, nullptr, false);
      return fused(conv2, bn2, y, &s, true);
    } else {
      return fused(conv2, bn2, y, &x, true);
    }
  }

  template <class V>
  void visit_parameters(V& v) {
    visit_child(v, "conv1", conv1);
    visit_child(v, "bn1", bn1);
    visit_child(v, "conv2", conv2);
    visit_child(v, "bn2", bn2);
    if constexpr (has_downsample) visit_child(v, "downsample", downsample);
  }

  Conv2d<Cin, Cout, T> conv1;
  BatchNorm2d<Cout, T> bn1;
  Conv2d<Cout, Cout, T> conv2;
  BatchNorm2d<Cout, T> bn2;
  Downsample downsample;

 private:
  static Downsample make_downsample(Rng& rng) {
    if constexpr (has_downsample)
      return Downsample(rng, {.kernel = 1, .stride = Stride, .padding = 0}, {});
    else
      return {};
  }
};

namespace detail {
template <int Cin, class T>
using ResNet18TrunkBase =
    Sequential<Conv2d<Cin, 64, T>, BatchNorm2d<64, T>, ReLU<T>, MaxPool2d<T>,  // resnet_fe.0 .. 3
               Repeat<2, BasicBlock<64, 64, 1, T>>,                              // .4 = layer1
               Sequential<BasicBlock<64, 128, 2, T>, BasicBlock<128, 128, 1, T>>,  // .5 = layer2
               Sequential<BasicBlock<128, 256, 2, T>, BasicBlock<256, 256, 1, T>>>;  // .6 = layer3
}  // namespace detail

/// torchvision resnet18 children 0..6 (conv1 .. layer3): [N, Cin, H, W] -> [N, 256, H/16, W/16].
template <int Cin = 3, class T = float>
struct ResNet18Trunk : detail::ResNet18TrunkBase<Cin, T> {
  using Base = detail::ResNet18TrunkBase<Cin, T>;
  explicit ResNet18Trunk(Rng& rng) : Base(rng, {.kernel = 7, .stride = 2, .padding = 3}, {}, {}, {}, {}, {}, {}) {
    // torchvision initialises conv1 kaiming-normal; OPR's replacement conv1 for Cin != 3 keeps
    // PyTorch's default (kaiming-uniform a = sqrt(5)), which Conv2d already drew.
    if constexpr (Cin == 3) detail::kaiming_normal_fan_out(this->template get<0>().weight, rng);
  }
  Conv2d<Cin, 64, T>& conv1() { return this->template get<0>(); }
  // forward is the Sequential's: with a tape, bn1 + relu run as one op (its fusion rule).
};

/// The MSSPlace image feature extractor: ResNet18Trunk + lateral 1x1 conv 256 -> Lateral (bias).
template <int Cin = 3, int Lateral = 256, class T = float>
struct ResNet18FPN {
  using scalar_type = T;
  using input_type = Var<T>;
  using output_type = Var<T>;
  static constexpr int in_channels = Cin;
  static constexpr int out_channels = Lateral;

  explicit ResNet18FPN(Rng& rng) : resnet_fe(rng), lateral(rng, {.kernel = 1, .stride = 1, .padding = 0, .bias = true}) {}

  /// [N, Cin, H, W] -> [N, Lateral, h, w] with h, w the layer3 sizes (PyTorch floor rule).
  output_type forward(Context<T>& ctx, const input_type& x) {
    MSSPLACE_CHECK(x.shape().rank() == 4 && x.dim(1) == Cin, ShapeError, "ResNet18FPN<", Cin, ">: input has shape ",
                   x.shape().str(), ", expected [N, ", Cin, ", H, W]");
    return lateral.forward(ctx, resnet_fe.forward(ctx, x));
  }

  template <class V>
  void visit_parameters(V& v) {
    visit_child(v, "resnet_fe", resnet_fe);
    visit_child(v, "fh_conv1x1.4", lateral);  // OPR's ModuleDict key str(fh_num_bottom_up)
  }

  ResNet18Trunk<Cin, T> resnet_fe;
  Conv2d<256, Lateral, T> lateral;
};

}  // namespace mssplace
