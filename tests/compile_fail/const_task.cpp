// EXPECT: Trainer::fit: pass the task as a non-const lvalue
// A task that holds its model by value, passed as const, would be copied with the
// model and the copy trained (the optimiser stepping the caller's model): fit()
// refuses it at compile time. TrainingHooks may be const (they share what they capture).
#include <mssplace/layers/mlp.hpp>
#include <mssplace/optim/adam.hpp>
#include <mssplace/train/trainer.hpp>

namespace ms = mssplace;

struct MlpTask {
  ms::MLP<4, 4, 4> model;
  ms::Tensor<float> load(const std::vector<ms::index_t>& rows, ms::Rng&) const {
    return ms::Tensor<float>::empty({static_cast<ms::index_t>(rows.size()), 4});
  }
  ms::Var<float> forward(ms::Context<float>& ctx, const ms::Tensor<float>& b) { return model.forward(ctx, ctx.input(b)); }
};

int main() {
  ms::Rng rng(0);
  MlpTask task{ms::MLP<4, 4, 4>(rng)};
  ms::optim::Adam<float> adam(task.model);
  ms::Trainer trainer(task.model, adam, ms::FixedBatchSize{8});
  const std::vector<ms::Position> positions{{0, 0}, {1, 0}};
  ms::TrainingHooks<ms::Tensor<float>> hooks;
  trainer.fit(positions, std::as_const(hooks));  // const hooks: allowed
#ifdef MSSPLACE_SHOULD_FAIL
  const MlpTask& frozen = task;
  trainer.fit(positions, frozen);
#else
  trainer.fit(positions, task);
#endif
  return trainer.epoch();
}
