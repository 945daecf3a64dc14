// EXPECT: Schedule: add `double lr\(int epoch, double base_lr\) const`
// A Trainer policy that lacks its member is reported by the slot's name and the
// member it needs (here: a schedule with the wrong method name).
#include <mssplace/layers/mlp.hpp>
#include <mssplace/optim/adam.hpp>
#include <mssplace/train/trainer.hpp>

namespace ms = mssplace;

struct HalvingSchedule {
#ifdef MSSPLACE_SHOULD_FAIL
  double rate(int epoch, double base_lr) const { return base_lr / (1 << epoch); }
#else
  double lr(int epoch, double base_lr) const { return base_lr / (1 << epoch); }
#endif
};

int main() {
  ms::Rng rng(0);
  ms::MLP<4, 4, 4> model(rng);
  ms::optim::Adam<float> adam(model);
  ms::Trainer trainer(model, adam, ms::FixedBatchSize{8}, ms::BatchHardMiner{}, ms::TripletMarginLoss<>{},
                      ms::TrainerOptions{}, ms::EuclideanDistance{}, ms::RadiusMasks{}, ms::PairSampler{},
                      HalvingSchedule{});
  return trainer.epoch();
}
