#pragma once
// MinkFPN<Config, Block>: OPR's MinkResNetFPNFeatureExtractor (MinkLoc3D / MinkLoc3Dv2
// backbone; reference §5.2), assembled at compile time from a structural config:
//   conv0 (k = conv0_kernel) + bn0 + relu                                  ts 1
//   for stage i: convs[i] (k2 s2, inplanes -> inplanes) + bn[i] + relu,   ts 2^(i+1)
//                blocks[i] = layers[i] x Block (first inplanes -> planes[i])
//   conv1x1[0] on the last stage; then num_top_down times:
//                x = tconvs[j](x) + conv1x1[j+1](feature map of the matching stride)
// No BN/ReLU after the top-down additions. Output: out_channels at ts 2^(L - num_top_down).
// Names: conv0.kernel, bn0.bn.*, convs.i.kernel, bn.i.bn.*, blocks.i.j.*, conv1x1.j.kernel,
// tconvs.j.kernel (the PyTorch state dict under the model's "backbone." prefix).
//
// A variant is a type: MinkFPN<MinkFPNConfig<3>{...}, SparseBasicBlock> is MinkLoc3D's backbone.
#include <array>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

#include "mssplace/layers/sparse_batch_norm.hpp"
#include "mssplace/layers/sparse_conv.hpp"
#include "mssplace/models/sparse_blocks.hpp"
#include "mssplace/sparse/elementwise.hpp"

namespace mssplace {

/// Structural configuration of a MinkFPN (usable as a template argument).
template <std::size_t L>
struct MinkFPNConfig {
  int in_channels = 1;
  int out_channels = 256;
  int conv0_kernel = 5;
  int num_top_down = 2;
  std::array<int, L> planes{};
  std::array<int, L> layers{};
  static constexpr std::size_t num_stages = L;
};

/// MinkLoc3Dv2 (MSSPlace's cloud branch): planes 64/128/64/32, one block each, two top-down levels.
inline constexpr MinkFPNConfig<4> minkloc3dv2_fpn{1, 256, 5, 2, {64, 128, 64, 32}, {1, 1, 1, 1}};
/// MinkLoc3D (OPR defaults): planes 32/64/64, one block each, one top-down level (with SparseBasicBlock).
inline constexpr MinkFPNConfig<3> minkloc3d_fpn{1, 256, 5, 1, {32, 64, 64}, {1, 1, 1}};

template <auto Cfg, template <int, int, int, class> class Block, class T = float>
struct MinkFPN {
  static constexpr std::size_t L = decltype(Cfg)::num_stages;
  static constexpr int NTD = Cfg.num_top_down;
  static_assert(L >= 1, "MinkFPN: at least one stage");
  static_assert(NTD >= 0 && NTD <= int(L), "MinkFPN: num_top_down must be between 0 and the number of stages");
  using scalar_type = T;
  using input_type = sparse::SparseTensor<3, T>;
  using output_type = sparse::SparseTensor<3, T>;
  static constexpr int in_channels = Cfg.in_channels, out_channels = Cfg.out_channels;
  struct Options {
    double bn_momentum = 0.1;
  };

  static constexpr int stage_in(std::size_t i) { return i == 0 ? Cfg.planes[0] : Cfg.planes[i - 1]; }
  /// Input channels of lateral conv j (j = 0: the last stage; j >= 1: the matching feature map).
  static constexpr int lateral_in(std::size_t j) {
    if (j == 0) return Cfg.planes[L - 1];
    return j - 1 < L - 1 ? Cfg.planes[L - 1 - j] : Cfg.planes[0];
  }

  template <std::size_t I>
  struct Stage {
    static constexpr int Pin = stage_in(I), P = Cfg.planes[I], R = Cfg.layers[I];
    static_assert(R >= 1, "MinkFPN: every stage needs at least one block");
    SparseConv<3, Pin, Pin, T> conv;
    SparseBatchNorm<Pin, T> bn;
    Block<3, Pin, P, T> first;
    std::vector<Block<3, P, P, T>> rest;
    Stage(Rng& rng, const Options& o) : conv(rng, {.kernel = 2, .stride = 2}), bn(rng, {.momentum = o.bn_momentum}), first(rng) {
      for (int r = 1; r < R; ++r) rest.emplace_back(rng);
    }
  };
  template <std::size_t J>
  using Lateral = SparseConv<3, lateral_in(J), Cfg.out_channels, T>;
  using TConv = SparseConvTranspose<3, Cfg.out_channels, Cfg.out_channels, T>;

  template <std::size_t... I>
  static auto stages_of(std::index_sequence<I...>) -> std::tuple<Stage<I>...>;
  template <std::size_t... J>
  static auto laterals_of(std::index_sequence<J...>) -> std::tuple<Lateral<J>...>;
  using Stages = decltype(stages_of(std::make_index_sequence<L>{}));
  using Laterals = decltype(laterals_of(std::make_index_sequence<NTD + 1>{}));

  explicit MinkFPN(Rng& rng, Options o = {})
      : conv0(rng, {.kernel = Cfg.conv0_kernel}),
        bn0(rng, {.momentum = o.bn_momentum}),
        stages(make_stages(rng, o, std::make_index_sequence<L>{})),
        conv1x1(make_laterals(rng, std::make_index_sequence<NTD + 1>{})) {
    for (int j = 0; j < NTD; ++j) tconvs.emplace_back(rng);
  }

  output_type forward(Context<T>& ctx, const input_type& in) {
    std::vector<input_type> fmaps;
    auto x = sparse::relu(bn0.forward(ctx, conv0.forward(ctx, in)));
    if (NTD == int(L)) fmaps.push_back(x);
    [&]<std::size_t... I>(std::index_sequence<I...>) {
      ((x = stage_forward<I>(ctx, x, fmaps)), ...);
    }(std::make_index_sequence<L>{});
    x = std::get<0>(conv1x1).forward(ctx, x);
    [&]<std::size_t... J>(std::index_sequence<J...>) {
      ((x = sparse::add(tconvs[J].forward(ctx, x),
                        std::get<J + 1>(conv1x1).forward(ctx, fmaps[fmaps.size() - 1 - J]))),
       ...);
    }(std::make_index_sequence<NTD>{});
    return x;
  }

  template <class V>
  void visit_parameters(V& v) {
    visit_child(v, "conv0", conv0);
    visit_child(v, "bn0", bn0);
    [&]<std::size_t... I>(std::index_sequence<I...>) { (visit_stage<I>(v), ...); }(std::make_index_sequence<L>{});
    [&]<std::size_t... J>(std::index_sequence<J...>) {
      (visit_child(v, "conv1x1." + std::to_string(J), std::get<J>(conv1x1)), ...);
    }(std::make_index_sequence<NTD + 1>{});
    for (int j = 0; j < NTD; ++j) visit_child(v, "tconvs." + std::to_string(j), tconvs[static_cast<std::size_t>(j)]);
  }

  SparseConv<3, Cfg.in_channels, Cfg.planes[0], T> conv0;
  SparseBatchNorm<Cfg.planes[0], T> bn0;
  Stages stages;
  Laterals conv1x1;
  std::vector<TConv> tconvs;

 private:
  template <std::size_t... I>
  static Stages make_stages(Rng& rng, const Options& o, std::index_sequence<I...>) {
    return Stages{Stage<I>(rng, o)...};
  }
  template <std::size_t... J>
  static Laterals make_laterals(Rng& rng, std::index_sequence<J...>) {
    return Laterals{Lateral<J>(rng, {.kernel = 1})...};
  }
  template <std::size_t I>
  input_type stage_forward(Context<T>& ctx, const input_type& in, std::vector<input_type>& fmaps) {
    auto& s = std::get<I>(stages);
    auto x = sparse::relu(s.bn.forward(ctx, s.conv.forward(ctx, in)));
    x = s.first.forward(ctx, x);
    for (auto& b : s.rest) x = b.forward(ctx, x);
    if (int(L) - 1 - NTD <= int(I) && I < L - 1) fmaps.push_back(x);
    return x;
  }
  template <std::size_t I, class V>
  void visit_stage(V& v) {
    auto& s = std::get<I>(stages);
    const std::string i = std::to_string(I);
    visit_child(v, "convs." + i, s.conv);
    visit_child(v, "bn." + i, s.bn);
    visit_child(v, "blocks." + i + ".0", s.first);
    for (std::size_t r = 0; r < s.rest.size(); ++r) visit_child(v, "blocks." + i + "." + std::to_string(r + 1), s.rest[r]);
  }
};

}  // namespace mssplace
