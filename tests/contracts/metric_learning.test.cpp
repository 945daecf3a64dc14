#include <doctest/doctest.h>

#include <mssplace/contracts/metric_learning.hpp>
#include <mssplace/fusion/add.hpp>
#include <mssplace/fusion/concat.hpp>
#include <mssplace/loss/triplet_margin.hpp>
#include <mssplace/mining/batch_hard.hpp>
#include <mssplace/mining/masks.hpp>
#include <mssplace/optim/adam.hpp>
#include <mssplace/optim/schedule.hpp>
#include <mssplace/optim/sgd.hpp>
#include <mssplace/train/batch_sampler.hpp>
#include <mssplace/train/batch_size.hpp>

using namespace mssplace;

namespace {
// Each type lacks exactly one requirement of the concept it is checked against.
struct MineWrongArgs {
  Triplets mine(const Tensor<float>&) { return {}; }
};
struct LossNotConst {
  LossResult<float> operator()(const Var<float>&, const Triplets&) { return {}; }
};
struct MatrixOnly {
  template <class T>
  Tensor<T> matrix(const Tensor<T>& x) const { return x; }
};
struct EpochOnly {
  std::vector<std::vector<index_t>> epoch() { return {}; }
};
struct NoNext {
  index_t initial() const { return 16; }
};
struct NoZeroGrad {
  void step() {}
  void set_lr(double) {}
  double lr() const { return 0; }
};
struct LrMutable {
  double lr(int, double) { return 0; }
};
struct FusionNoOutputType {
  Var<float> forward(Context<float>&, const std::vector<Var<float>>& xs) { return xs[0]; }
};
}  // namespace

TEST_SUITE("contracts") {
  TEST_CASE("metric learning: the shipped policies satisfy their concepts") {
    static_assert(Miner<BatchHardMiner> && TripletLoss<TripletMarginLoss<>> && Distance<EuclideanDistance>);
    static_assert(Sampler<PairSampler> && BatchSizePolicy<DynamicBatchSize> && BatchSizePolicy<FixedBatchSize>);
    static_assert(check_optimizer<optim::Adam<float>>() && check_optimizer<optim::SGD<float>>());
    static_assert(check_schedule<optim::MultiStepLR>());
    static_assert(check_fusion<Add<float>, Var<float>>() && check_fusion<Concat<float>, Var<float>>());
    CHECK(true);
  }

  TEST_CASE("metric learning: a type missing one requirement is rejected") {
    static_assert(!Miner<MineWrongArgs> && !TripletLoss<LossNotConst>);
    static_assert(HasDistanceMatrix<MatrixOnly> && !HasPairDistances<MatrixOnly> && !Distance<MatrixOnly>);
    static_assert(!Sampler<EpochOnly> && !BatchSizePolicy<NoNext> && !Optimizer<NoZeroGrad>);
    static_assert(!Schedule<LrMutable> && !Fusion<FusionNoOutputType, Var<float>>);
    CHECK(true);
  }

  TEST_CASE("metric learning: the masks the miner reads") {
    // three places: 0 and 1 are 5 m apart (positives), 2 is 100 m away (negative of both)
    const BatchMasks m = make_masks({{0, 0}, {3, 4}, {60, 80}});
    CHECK(m.positives(0, 1));
    CHECK(m.positives(1, 0));
    CHECK_FALSE(m.positives(0, 0));
    CHECK(m.negatives(0, 2));
    CHECK_FALSE(m.negatives(0, 1));
    CHECK(m.positives.any_in_row(0));
    CHECK_FALSE(m.positives.any_in_row(2));
    const Tensor<float> d = EuclideanDistance{}.matrix(Tensor<float>::from(Shape{3, 2}, {0, 0, 3, 4, 60, 80}));
    const Triplets t = BatchHardMiner{}.mine(d, m);
    REQUIRE(t.size() == 2);
    CHECK(t.anchors == std::vector<index_t>{0, 1});
    CHECK(t.positives == std::vector<index_t>{1, 0});
    CHECK(t.negatives == std::vector<index_t>{2, 2});
  }
}
