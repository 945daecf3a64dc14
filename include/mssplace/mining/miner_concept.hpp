#pragma once
// Miner and TripletLoss concepts: what the Trainer needs from its mining and
// loss policies, so a user can swap either for their own type.
//   Miner:       Triplets mine(const Tensor<float>& distances [B, B], const BatchMasks&)
//   TripletLoss: LossResult<float> operator()(const Var<float>& descriptors [B, D], const Triplets&)
#include <concepts>

#include "mssplace/loss/triplet_margin.hpp"

namespace mssplace {

template <class M>
concept Miner = requires(M& m, const Tensor<float>& d, const BatchMasks& masks) {
  { m.mine(d, masks) } -> std::same_as<Triplets>;
};

template <class L>
concept TripletLoss = requires(const L& l, const Var<float>& x, const Triplets& t) {
  { l(x, t) } -> std::same_as<LossResult<float>>;
};

static_assert(Miner<BatchHardMiner>);
static_assert(TripletLoss<TripletMarginLoss<>>);

}  // namespace mssplace
