#pragma once
// The metric-learning vocabulary in one header: the values that pass between the
// training policies (Triplets, the batch masks, loss results) and the concept of
// each policy. The implementations live in the rooms above (mining/, loss/,
// optim/, train/, fusion/); each includes this header and none includes another
// policy's room for a type (the old loss/ <-> mining/ cycle).
//
//   policy            what the Trainer calls                                   shipped implementation
//   Miner             Triplets m.mine(const Tensor<float>& D [B, B], const BatchMasks&)    BatchHardMiner
//   TripletLoss       LossResult<float> l(const Var<float>& emb [B, D], const Triplets&)  TripletMarginLoss<>
//   Distance          Tensor<float> d.matrix(const Tensor<float>& [B, D])   (no gradient) EuclideanDistance
//                     Var<float> d.pairs(const Var<float>&, std::vector<index_t> i, j)
//   PlaceMasks        BatchMasks m(const std::vector<Position>&)                           RadiusMasks
//   Sampler           SampledEpoch s.epoch(const NeighbourIndex&, const SamplerRequest&)   PairSampler (BatchSampler)
//   BatchSizePolicy   index_t p.initial(); index_t p.next(index_t bs, double non_zero_rate)     DynamicBatchSize
//   Optimizer         o.step(); o.zero_grad(); o.set_lr(double); double o.lr()                  optim::Adam, SGD
//   Schedule          double s.lr(int epoch, double base_lr)   (epoch from 1)              optim::MultiStepLR
//   Fusion<F, X>      typename F::output_type; F::output_type f.forward(Context&, const std::vector<X>&)  fusion::*
//
// Each concept has a check_<name><P>() next to it whose static_asserts say, one
// requirement at a time, what a type lacks and how to add it:
//   static_assert(check_miner<MyMiner>());
#include <concepts>
#include <cstddef>
#include <cstdint>
#include <vector>

#include "mssplace/autograd/context.hpp"
#include "mssplace/contracts/layer.hpp"
#include "mssplace/core/geo.hpp"
#include "mssplace/core/shape.hpp"
#include "mssplace/core/tensor.hpp"

namespace mssplace {

// ---- the values ------------------------------------------------------------

/// Index triplets (anchor, positive, negative), one per kept anchor.
struct Triplets {
  std::vector<index_t> anchors, positives, negatives;
  std::size_t size() const { return anchors.size(); }
};

/// Square boolean matrix stored row-major.
struct PairMask {
  index_t n = 0;
  std::vector<unsigned char> bits;
  bool operator()(index_t i, index_t j) const { return bits[static_cast<std::size_t>(i * n + j)] != 0; }
  bool any_in_row(index_t i) const {
    for (index_t j = 0; j < n; ++j)
      if ((*this)(i, j)) return true;
    return false;
  }
};

/// Which pairs of a batch are positives and which are negatives (neither: ignored).
struct BatchMasks {
  PairMask positives, negatives;
};

/// What a triplet loss reports besides its value (for logs and the batch-size policy).
struct LossStats {
  double loss = 0;
  index_t num_triplets = 0;
  index_t num_non_zero = 0;
  double non_zero_rate = 1.0;  ///< num_non_zero / num_triplets; 1.0 without triplets (OPR's convention)
  double mean_pos_dist = 0;    ///< mean d(a, p) over the triplets
  double mean_neg_dist = 0;    ///< mean of the (swapped) negative distance over the triplets
};

template <class T>
struct LossResult {
  Var<T> loss;  ///< scalar, shape []
  LossStats stats;
};

// ---- the policies ------------------------------------------------------------

/// M picks triplets from a detached distance matrix and the batch masks.
template <class M>
concept Miner = requires(M& m, const Tensor<float>& d, const BatchMasks& masks) {
  { m.mine(d, masks) } -> std::same_as<Triplets>;
};
template <class M>
constexpr bool check_miner() {
  static_assert(Miner<M>, "Miner: add `Triplets mine(const Tensor<float>& distances, const BatchMasks& masks)` "
                          "(distances [B, B], detached) returning (anchor, positive, negative) row indices");
  return Miner<M>;
}

/// L turns descriptors and triplets into a scalar loss on the tape plus its stats.
template <class L>
concept TripletLoss = requires(const L& l, const Var<float>& x, const Triplets& t) {
  { l(x, t) } -> std::same_as<LossResult<float>>;
};
template <class L>
constexpr bool check_triplet_loss() {
  static_assert(TripletLoss<L>, "TripletLoss: add a const `LossResult<float> operator()(const Var<float>& "
                                "descriptors, const Triplets& t)` (descriptors [B, D] on the tape)");
  return TripletLoss<L>;
}

/// D measures descriptor distances: all pairs without gradient (for the miner) and
/// chosen pairs on the tape (for the loss).
template <class D>
concept HasDistanceMatrix = requires(const D& d, const Tensor<float>& x) {
  { d.matrix(x) } -> std::same_as<Tensor<float>>;
};
template <class D>
concept HasPairDistances = requires(const D& d, const Var<float>& x, std::vector<index_t> i) {
  { d.pairs(x, i, i) } -> std::same_as<Var<float>>;
};
template <class D>
concept Distance = HasDistanceMatrix<D> && HasPairDistances<D>;
/// What the Trainer needs of a distance (the miner reads the detached matrix; the loss has its own pairs).
template <class D>
constexpr bool check_distance_matrix() {
  static_assert(HasDistanceMatrix<D>, "Distance: add a const template member `Tensor<T> matrix(const Tensor<T>& x)` "
                                      "([B, D] -> [B, B], no gradient: the detached matrix the miner reads)");
  return HasDistanceMatrix<D>;
}
template <class D>
constexpr bool check_distance() {
  check_distance_matrix<D>();
  static_assert(HasPairDistances<D>, "Distance: add a const template member `Var<T> pairs(const Var<T>& x, "
                                     "std::vector<index_t> i, std::vector<index_t> j)` (d(x_i[t], x_j[t]) on the tape)");
  return Distance<D>;
}

/// M says which pairs of a batch are positives and negatives, from their positions.
template <class M>
concept PlaceMasks = requires(const M& m, const std::vector<Position>& p) {
  { m(p) } -> std::same_as<BatchMasks>;
};
template <class M>
constexpr bool check_place_masks() {
  static_assert(PlaceMasks<M>, "PlaceMasks: add a const `BatchMasks operator()(const std::vector<Position>& positions)`");
  return PlaceMasks<M>;
}

class NeighbourIndex;  // train/neighbours.hpp: the positives / non-negatives of every place

/// What the Trainer asks the sampler for at the start of an epoch.
struct SamplerRequest {
  index_t batch_size = 16;   ///< the batch-size policy's current size
  index_t max_batches = 0;   ///< at most this many batches (0 = no limit)
  std::uint64_t seed = 0;    ///< from (run seed, epoch): the epoch's batches depend only on these
};
/// One epoch of batches (dataset rows) and how many the sampler dropped.
struct SampledEpoch {
  std::vector<std::vector<index_t>> batches;
  index_t skipped_batches = 0;
};

/// S gives the batches of one epoch (rows of the dataset).
template <class S>
concept Sampler = requires(const S& s, const NeighbourIndex& index, const SamplerRequest& r) {
  { s.epoch(index, r) } -> std::same_as<SampledEpoch>;
};
template <class S>
constexpr bool check_sampler() {
  static_assert(Sampler<S>, "Sampler: add a const `SampledEpoch epoch(const NeighbourIndex& index, const "
                            "SamplerRequest& r)` (the batches of an epoch; draw only from r.seed)");
  return Sampler<S>;
}

/// P chooses the batch size of the first epoch and of each next one.
template <class P>
concept BatchSizePolicy = requires(const P& p, index_t bs, double rate) {
  { p.initial() } -> std::convertible_to<index_t>;
  { p.next(bs, rate) } -> std::convertible_to<index_t>;
};
template <class P>
constexpr bool check_batch_size_policy() {
  static_assert(requires(const P& p) { { p.initial() } -> std::convertible_to<index_t>; },
                "BatchSizePolicy: add `index_t initial() const` (the first epoch's batch size)");
  static_assert(requires(const P& p, index_t bs, double r) { { p.next(bs, r) } -> std::convertible_to<index_t>; },
                "BatchSizePolicy: add `index_t next(index_t current, double mean_non_zero_rate) const`");
  return BatchSizePolicy<P>;
}

/// O is bound to a model's parameters: it steps, zeroes the gradients and has a learning rate.
template <class O>
concept Optimizer = requires(O& o, const O& co, double lr) {
  o.step();
  o.zero_grad();
  o.set_lr(lr);
  { co.lr() } -> std::convertible_to<double>;
};
template <class O>
constexpr bool check_optimizer() {
  static_assert(requires(O& o) { o.step(); }, "Optimizer: add `void step()` (update the parameters from their grads)");
  static_assert(requires(O& o) { o.zero_grad(); }, "Optimizer: add `void zero_grad()`");
  static_assert(requires(O& o, double lr) { o.set_lr(lr); }, "Optimizer: add `void set_lr(double)`");
  static_assert(requires(const O& o) { { o.lr() } -> std::convertible_to<double>; },
                "Optimizer: add `double lr() const`");
  return Optimizer<O>;
}

/// S gives the learning rate of an epoch (from 1) from the optimiser's initial rate.
template <class S>
concept Schedule = requires(const S& s, int epoch, double base_lr) {
  { s.lr(epoch, base_lr) } -> std::convertible_to<double>;
};
template <class S>
constexpr bool check_schedule() {
  static_assert(Schedule<S>, "Schedule: add `double lr(int epoch, double base_lr) const` (the learning rate of "
                             "epoch 1, 2, ... from the optimiser's initial one)");
  return Schedule<S>;
}

/// F combines a list of X (one per branch) into F::output_type.
template <class F, class X>
concept Fusion = requires(F& f, Context<scalar_of_t<X>>& ctx, const std::vector<X>& xs) {
  typename F::output_type;
  { f.forward(ctx, xs) } -> std::same_as<typename F::output_type>;
};
template <class F, class X>
constexpr bool check_fusion() {
  static_assert(requires { typename F::output_type; }, "Fusion: add `using output_type = ...;`");
  static_assert(Fusion<F, X>, "Fusion: add `output_type forward(Context<T>& ctx, const std::vector<X>& xs)` "
                              "(X: the branches' output_type)");
  return Fusion<F, X>;
}

}  // namespace mssplace
