#pragma once
// SelfAttentionFusion<Embed, Post>: OPR's SelfAttention fusion followed by Add or
// Concat (the `*_sa-add` / `*_sa-concat` ablations; configs: nn.Sequential(
// SelfAttention(embed_size=256), Add() | Concat())):
//   stack n x [B, Embed] -> [B, n, Embed]; q, k, v = bias-free Linear Embed->Embed;
//   A = softmax(q k^T / sqrt(Embed)) over the last axis; out = A v (single head,
//   no residual, no norm, no output projection); split back into n x [B, Embed];
//   then Post (Add: [B, Embed]; Concat: [B, n Embed]).
// State-dict names as that nn.Sequential: "0.to_q.weight", "0.to_k.weight", "0.to_v.weight"
// (Post's parameters, if any, under "1").
#include <vector>

#include "mssplace/autograd/context.hpp"
#include "mssplace/contracts/layer.hpp"
#include "mssplace/fusion/add.hpp"
#include "mssplace/fusion/concat.hpp"
#include "mssplace/layers/self_attention.hpp"
#include "mssplace/ops/shape.hpp"

namespace mssplace {

template <int Embed, class Post = Add<float>, class T = scalar_of_t<Post>>
struct SelfAttentionFusion {
  using scalar_type = T;
  using output_type = typename Post::output_type;
  struct Options {
    options_of_t<Post> post{};
  };

  explicit SelfAttentionFusion(Rng& rng, Options o = {}) : attention(rng), post(make_layer<Post>(rng, o.post)) {}

  /// xs: n >= 1 tensors [B, Embed] -> Post of the n attended [B, Embed].
  output_type forward(Context<T>& ctx, const std::vector<Var<T>>& xs) {
    MSSPLACE_CHECK(!xs.empty(), ShapeError, "SelfAttentionFusion: no inputs");
    for (std::size_t k = 0; k < xs.size(); ++k)
      MSSPLACE_CHECK(xs[k].shape().rank() == 2 && xs[k].dim(1) == Embed && xs[k].dim(0) == xs[0].dim(0), ShapeError,
                     "SelfAttentionFusion<", Embed, ">: input ", k, " has shape ", xs[k].shape().str(), ", expected [",
                     xs[0].dim(0), ", ", Embed, "]");
    const index_t B = xs[0].dim(0), n = static_cast<index_t>(xs.size());
    Var<T> att = attention.forward(ctx, ops::stack(xs, 1));  // [B, n, Embed]
    std::vector<Var<T>> parts = ops::split(att, std::vector<index_t>(static_cast<std::size_t>(n), 1), 1);
    for (auto& p : parts) p = ops::reshape(p, Shape{B, index_t(Embed)});
    return post.forward(ctx, parts);
  }

  template <class V>
  void visit_parameters(V& v) {
    visit_child(v, "0", attention);
    visit_child(v, "1", post);
  }

  SelfAttention<Embed, 1, T> attention;
  Post post;
};

}  // namespace mssplace
