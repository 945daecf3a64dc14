#pragma once
// SelfAttention<Embed, Heads, T>: multi-head scaled dot-product self-attention
// over a set of n vectors, [B, n, Embed] -> [B, n, Embed]:
//   q, k, v = x Wq^T, x Wk^T, x Wv^T   (per head h, columns h*d .. (h+1)*d, d = Embed/Heads)
//   out_h   = softmax(q_h k_h^T / sqrt(d), last axis) v_h,   out = concat_h out_h
// No output projection, no residual, no norm. With Heads = 1 and the default
// bias = false this is OPR's fusion module (src/opr/modules/self_attention.py),
// names "to_q.weight", "to_k.weight", "to_v.weight".
#include <cmath>
#include <string_view>

#include "mssplace/autograd/context.hpp"
#include "mssplace/layers/linear.hpp"
#include "mssplace/ops/bmm.hpp"
#include "mssplace/ops/elementwise.hpp"
#include "mssplace/ops/shape.hpp"
#include "mssplace/ops/softmax.hpp"

namespace mssplace {

template <int Embed, int Heads = 1, class T = float>
struct SelfAttention {
  static_assert(Embed > 0 && Heads > 0 && Embed % Heads == 0,
                "SelfAttention<Embed, Heads>: Embed must be a positive multiple of Heads");
  using scalar_type = T;
  using input_type = Var<T>;
  using output_type = Var<T>;
  static constexpr int head_dim = Embed / Heads;

  struct Options {
    bool bias = false;  ///< biases on the q, k, v projections (OPR: none)
  };

  explicit SelfAttention(Rng& rng, Options o = {})
      : opt(o), to_v(rng, {.bias = o.bias}), to_k(rng, {.bias = o.bias}), to_q(rng, {.bias = o.bias}) {}

  /// x [B, n, Embed] -> [B, n, Embed].
  output_type forward(Context<T>& ctx, const input_type& x) {
    const Shape& s = x.shape();
    MSSPLACE_CHECK(s.rank() == 3 && s[2] == Embed, ShapeError, "SelfAttention<", Embed, ">: input has shape ",
                   s.str(), ", expected [B, n, ", Embed, "]");
    const index_t B = s[0], n = s[1];
    Var<T> flat = ops::reshape(x, Shape{B * n, index_t(Embed)});
    Var<T> v = heads(to_v.forward(ctx, flat), B, n);
    Var<T> k = heads(to_k.forward(ctx, flat), B, n);
    Var<T> q = heads(to_q.forward(ctx, flat), B, n);
    Var<T> energy = ops::scale(ops::bmm(q, ops::transpose(k, 1, 2)), T(1.0 / std::sqrt(double(head_dim))));
    Var<T> out = ops::bmm(ops::softmax(energy, 2), v);  // [B*H, n, d]
    if constexpr (Heads == 1) {
      return out;
    } else {
      out = ops::transpose(ops::reshape(out, Shape{B, Heads, n, head_dim}), 1, 2);  // [B, n, H, d]
      return ops::reshape(out, Shape{B, n, index_t(Embed)});
    }
  }

  template <class V>
  void visit_parameters(V& vis) {
    visit_child(vis, "to_v", to_v);
    visit_child(vis, "to_k", to_k);
    visit_child(vis, "to_q", to_q);
  }

  Options opt;
  Linear<Embed, Embed, T> to_v, to_k, to_q;  // OPR's declaration order

 private:
  // [B*n, Embed] -> [B*Heads, n, d]
  static Var<T> heads(const Var<T>& y, index_t B, index_t n) {
    if constexpr (Heads == 1) {
      return ops::reshape(y, Shape{B, n, index_t(Embed)});
    } else {
      Var<T> t = ops::transpose(ops::reshape(y, Shape{B, n, Heads, head_dim}), 1, 2);  // [B, H, n, d]
      return ops::reshape(t, Shape{B * Heads, n, index_t(head_dim)});
    }
  }
};

}  // namespace mssplace
