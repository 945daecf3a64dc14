#pragma once
// ImageBranch<Backbone, Head, CameraFusion>: OPR's ImageModel (also its SemanticModel):
// one backbone and one head shared by all cameras, the per-camera descriptors
// combined by the camera fusion (mssplace-reference.md §1.2, §2, §3):
//   cams: n x [B, C, H_k, W_k]  ->  fusion({head(backbone(cam_k))}_k)  ->  [B, D]
// Every part is a template parameter, so a user swaps GeM for average pooling, Add
// for Concat / GeMFusion / SelfAttentionFusion, or ResNet18FPN for their own encoder
// without touching library code. Requirements: Backbone and Head are Layers on Var<T>
// (Backbone [B, C, H, W] -> any Var, Head -> [B, D]); CameraFusion has
// `output_type forward(Context<T>&, const std::vector<Var<T>>&)`.
// State-dict names: "backbone.*", "head.*", "fusion.*" (OPR: backbone.resnet_fe.0.weight, head.p).
//
// MSSPlace's branches (named structs, not aliases, so diagnostics stay short):
//   ImageModel<T>    = ImageBranch<ResNet18FPN<3, 256>, GeM, Add>   2,848,577 parameters
//   SemanticModel<T> = ImageBranch<ResNet18FPN<1, 256>, GeM, Add>   2,842,305 parameters
#include <string>
#include <vector>

#include "mssplace/autograd/context.hpp"
#include "mssplace/contracts/layer.hpp"
#include "mssplace/fusion/add.hpp"
#include "mssplace/io/state_dict.hpp"
#include "mssplace/layers/gem.hpp"
#include "mssplace/models/resnet.hpp"

namespace mssplace {

template <class Backbone, class Head, class CameraFusion = Add<scalar_of_t<Backbone>>>
struct ImageBranch {
  static_assert(Layer<Backbone>, "ImageBranch: Backbone must be a Layer (input_type, output_type, forward)");
  static_assert(Layer<Head>, "ImageBranch: Head must be a Layer (input_type, output_type, forward)");
  using scalar_type = scalar_of_t<Backbone>;
  using T = scalar_type;
  using input_type = std::vector<Var<T>>;  ///< one [B, C, H, W] per camera (sizes may differ)
  using output_type = typename CameraFusion::output_type;

  struct Options {
    options_of_t<Backbone> backbone{};
    options_of_t<Head> head{};
    options_of_t<CameraFusion> fusion{};
    /// If set: a safetensors file with the trunk in OPR names ("backbone.resnet_fe.*"), e.g.
    /// torchvision's ImageNet resnet18 converted by tools/convert_checkpoint.py; see load_trunk.
    std::string trunk_weights{};
  };

  // The constructor, forward and load_trunk are defined out of the class (not inline), so that
  // with MSSPLACE_PREBUILT (models/prebuilt.hpp) a user's translation unit does not instantiate
  // the whole branch again: the float branches come compiled from mssplace::prebuilt.
  explicit ImageBranch(Rng& rng, Options o = {});

  /// cams: n >= 1 images [B, C, H, W] -> fused descriptor (Add: [B, D]; B = 1 stays [1, D]).
  output_type forward(Context<T>& ctx, const input_type& cams);
  /// One camera (the fusion still runs: Add of one is the identity).
  output_type forward(Context<T>& ctx, const Var<T>& x);

  /// Initialises the trunk (backbone.resnet_fe when the backbone has one, else the whole backbone)
  /// from st; the other parameters (lateral conv, GeM p, fusion) keep their initial values. Every
  /// trunk parameter must be in st with its shape (a 3-channel ImageNet conv1 does not fit Cin = 1);
  /// keys outside "backbone." are ignored.
  void load_trunk(const io::SafeTensors& st);

  template <class V>
  void visit_parameters(V& v) {
    visit_child(v, "backbone", backbone);
    visit_child(v, "head", head);
    visit_child(v, "fusion", fusion);
  }

  Backbone backbone;
  Head head;
  CameraFusion fusion;
};

template <class Backbone, class Head, class CameraFusion>
ImageBranch<Backbone, Head, CameraFusion>::ImageBranch(Rng& rng, Options o)
    : backbone(make_layer<Backbone>(rng, o.backbone)),
      head(make_layer<Head>(rng, o.head)),
      fusion(make_layer<CameraFusion>(rng, o.fusion)) {
  if (!o.trunk_weights.empty()) load_trunk(io::SafeTensors::load(o.trunk_weights));
}

template <class Backbone, class Head, class CameraFusion>
auto ImageBranch<Backbone, Head, CameraFusion>::forward(Context<T>& ctx, const input_type& cams) -> output_type {
  MSSPLACE_CHECK(!cams.empty(), ShapeError, "ImageBranch: no camera images");
  std::vector<Var<T>> d;
  d.reserve(cams.size());
  for (const auto& x : cams) d.push_back(head.forward(ctx, backbone.forward(ctx, x)));
  return fusion.forward(ctx, d);
}

template <class Backbone, class Head, class CameraFusion>
auto ImageBranch<Backbone, Head, CameraFusion>::forward(Context<T>& ctx, const Var<T>& x) -> output_type {
  return forward(ctx, input_type{x});
}

namespace detail {
/// The layer that holds a backbone's keys: transparent wrappers (inner(), e.g. RotationMax)
/// add no key level, so their inner layer's named parts have the wrapper's names.
template <class L>
auto& keyed_layer(L& l) {
  if constexpr (requires { l.inner(); })
    return keyed_layer(l.inner());
  else
    return l;
}
}  // namespace detail

template <class Backbone, class Head, class CameraFusion>
void ImageBranch<Backbone, Head, CameraFusion>::load_trunk(const io::SafeTensors& st) {
  auto& keyed = detail::keyed_layer(backbone);
  if constexpr (requires { keyed.resnet_fe; })
    io::load_state_dict(keyed.resnet_fe, st, {.prefix = "backbone.resnet_fe.", .allow_unexpected = true});
  else
    io::load_state_dict(backbone, st, {.prefix = "backbone.", .allow_unexpected = true});
}

/// MSSPlace image branch: ResNet18 (conv1..layer3) + lateral 1x1 conv 256 + GeM, cameras summed.
template <class T = float>
struct ImageModel : ImageBranch<ResNet18FPN<3, 256, T>, GeM<T>, Add<T>> {
  using ImageBranch<ResNet18FPN<3, 256, T>, GeM<T>, Add<T>>::ImageBranch;
};
/// MSSPlace semantic-mask branch: the same on one channel (class id / 255), trained from scratch.
template <class T = float>
struct SemanticModel : ImageBranch<ResNet18FPN<1, 256, T>, GeM<T>, Add<T>> {
  using ImageBranch<ResNet18FPN<1, 256, T>, GeM<T>, Add<T>>::ImageBranch;
};

}  // namespace mssplace
