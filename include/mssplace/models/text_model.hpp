#pragma once
// TextModel<In, Out, T>: MSSPlace's text branch (mssplace-reference.md §4.2;
// MSSPlace src/mssplace/models.py `TextModel` around OPR's `MLP`). Text is never
// tokenised here: each camera brings a precomputed embedding [B, In] (CLIP or
// TF-IDF+PCA, see text/). One MLP, shared by all cameras,
//   Linear(In -> In) -> GELU (exact erf) -> Dropout(0.5) -> Linear(In -> Out) -> Dropout(0.5),
// and the per-camera outputs are summed (Add fusion; one camera passes through).
// No normalisation; in eval mode dropout is the identity.
// State-dict names as the PyTorch TextModel: "model.fc1.weight", "model.fc1.bias",
// "model.fc2.weight", "model.fc2.bias" ("text_module." in front inside a late-fusion model).
//
//   TextClipBase<T>  = TextModel<512, 256>   393,984 parameters (used by mssplace-lit / -list)
//   TextClipLarge<T> = TextModel<768, 256>   787,456 parameters
//   TextTfidf<T>     = TextModel<128, 128>    33,024 parameters
#include <string>
#include <vector>

#include "mssplace/autograd/context.hpp"
#include "mssplace/fusion/add.hpp"
#include "mssplace/layers/mlp.hpp"

namespace mssplace {

template <int In, int Out, class T = float>
struct TextModel {
  using scalar_type = T;
  using input_type = std::vector<Var<T>>;  ///< one [B, In] embedding per camera
  using output_type = Var<T>;
  static constexpr int in_channels = In;
  static constexpr int out_channels = Out;

  struct Options {
    double drop = 0.5;  ///< dropout after GELU and after fc2 (MSSPlace: 0.5 in every text config)
  };

  // Out of the class (not inline), so MSSPLACE_PREBUILT can take the float models from the library.
  explicit TextModel(Rng& rng, Options o = {});

  /// texts: n >= 1 tensors [B, In] -> [B, Out], the sum over cameras of MLP(text).
  output_type forward(Context<T>& ctx, const input_type& texts);
  /// One camera: [B, In] -> [B, Out].
  output_type forward(Context<T>& ctx, const Var<T>& text);

  template <class V>
  void visit_parameters(V& v) {
    visit_child(v, "model", model);
  }

  Options opt;
  MLP<In, In, Out, T> model;
  Add<T> fusion;
};

template <int In, int Out, class T>
TextModel<In, Out, T>::TextModel(Rng& rng, Options o)
    : opt(o), model(rng, {.act = Activation::gelu, .bias = true, .drop = o.drop}) {}

template <int In, int Out, class T>
auto TextModel<In, Out, T>::forward(Context<T>& ctx, const input_type& texts) -> output_type {
  MSSPLACE_CHECK(!texts.empty(), ShapeError, "TextModel: no text inputs (expected one [B, ", In, "] per camera)");
  std::vector<Var<T>> outs;
  outs.reserve(texts.size());
  for (std::size_t i = 0; i < texts.size(); ++i) {
    const Var<T>& x = texts[i];
    MSSPLACE_CHECK(x.shape().rank() == 2 && x.dim(1) == In, ShapeError, "TextModel<", In, ", ", Out, ">: text ", i,
                   " has shape ", x.shape().str(), ", expected [B, ", In, "]");
    MSSPLACE_CHECK(x.dim(0) == texts[0].dim(0), ShapeError, "TextModel: text ", i, " has batch size ", x.dim(0),
                   " but text 0 has ", texts[0].dim(0));
    outs.push_back(model.forward(ctx, x));
  }
  return fusion.forward(ctx, outs);
}

template <int In, int Out, class T>
auto TextModel<In, Out, T>::forward(Context<T>& ctx, const Var<T>& text) -> output_type {
  return forward(ctx, input_type{text});
}

template <class T = float>
using TextClipBase = TextModel<512, 256, T>;
template <class T = float>
using TextClipLarge = TextModel<768, 256, T>;
template <class T = float>
using TextTfidf = TextModel<128, 128, T>;

}  // namespace mssplace
