// Plugging your own policies into the trainer: a custom miner (semi-hard
// negatives instead of the hardest ones) and a custom batch-size policy (grow
// by a fixed step whenever fewer than half the triplets are active), trained
// on a toy place-recognition task. Run with --smoke for a quick check.
#include <cstring>
#include <iostream>
#include <limits>
#include <mssplace/eval/recall.hpp>
#include <mssplace/layers/mlp.hpp>
#include <mssplace/optim/adam.hpp>
#include <mssplace/train/trainer.hpp>
#include <mssplace_app/progress/terminal.hpp>

namespace ms = mssplace;

// A Miner: per anchor the hardest positive and the closest negative that is
// still farther than that positive (semi-hard); falls back to the hardest.
struct SemiHardMiner {
  ms::Triplets mine(const ms::Tensor<float>& d, const ms::BatchMasks& m) {
    ms::Triplets t;
    const ms::index_t n = d.dim(0);
    for (ms::index_t a = 0; a < n; ++a) {
      ms::index_t p = -1, q = -1, hardest = -1;
      for (ms::index_t j = 0; j < n; ++j)
        if (m.positives(a, j) && (p < 0 || d.at(a, j) > d.at(a, p))) p = j;
      if (p < 0) continue;
      for (ms::index_t j = 0; j < n; ++j) {
        if (!m.negatives(a, j)) continue;
        if (hardest < 0 || d.at(a, j) < d.at(a, hardest)) hardest = j;
        if (d.at(a, j) > d.at(a, p) && (q < 0 || d.at(a, j) < d.at(a, q))) q = j;
      }
      if (hardest < 0) continue;
      t.anchors.push_back(a);
      t.positives.push_back(p);
      t.negatives.push_back(q >= 0 ? q : hardest);
    }
    return t;
  }
};
static_assert(ms::Miner<SemiHardMiner>);

// A BatchSizePolicy: +8 while the active-triplet rate is below one half, up to 64.
struct StepBatchSize {
  ms::index_t initial() const { return 8; }
  ms::index_t next(ms::index_t bs, double rate) const { return rate < 0.5 ? std::min<ms::index_t>(bs + 8, 64) : bs; }
};
static_assert(ms::BatchSizePolicy<StepBatchSize>);

int main(int argc, char** argv) {
  const bool smoke = argc > 1 && std::strcmp(argv[1], "--smoke") == 0;
  constexpr int F = 16;
  // toy world: 80 places on a line, 3 tracks; 8 informative + 8 nuisance features
  ms::Rng code_rng(1);
  std::vector<float> code(80 * F);
  for (auto& c : code) c = static_cast<float>(code_rng.normal());
  auto make = [&](int tracks, std::uint64_t seed, std::vector<ms::Position>& pos, std::vector<ms::eval::Place>& pl) {
    ms::Rng rng(seed);
    ms::Tensor<float> x({80 * tracks, F});
    for (int k = 0, r = 0; k < tracks; ++k)
      for (int p = 0; p < 80; ++p, ++r) {
        pos.push_back({20.0 * p + rng.uniform(-2, 2), rng.uniform(-2, 2)});
        pl.push_back({"t" + std::to_string(k), pos.back().northing, pos.back().easting, true});
        for (int f = 0; f < F; ++f)
          x.at(r, f) = f < F / 2 ? code[static_cast<std::size_t>(p * F + f)] + static_cast<float>(0.3 * rng.normal())
                                 : static_cast<float>(3 * rng.normal());
      }
    return x;
  };
  std::vector<ms::Position> train_pos, test_pos;
  std::vector<ms::eval::Place> train_pl, test_pl;
  const auto train_x = make(3, 2, train_pos, train_pl), test_x = make(2, 3, test_pos, test_pl);

  ms::Rng init(3);
  ms::MLP<F, 32, 8> model(init);
  ms::optim::Adam<float> adam(model, {.lr = 3e-3, .weight_decay = 1e-4});
  ms::TerminalProgress bar;
  ms::Trainer trainer(model, adam, StepBatchSize{}, SemiHardMiner{}, ms::TripletMarginLoss<>{},
                      ms::TrainerOptions{.epochs = smoke ? 3 : 20, .milestones = {15}, .progress = !smoke,
                                         .progress_sink = &bar});
  ms::TrainingHooks<ms::Tensor<float>> hooks;
  hooks.load = [&](const std::vector<ms::index_t>& rows, ms::Rng&) {
    ms::Tensor<float> b({static_cast<ms::index_t>(rows.size()), F});
    for (std::size_t i = 0; i < rows.size(); ++i) std::copy_n(train_x.data() + rows[i] * F, F, b.data() + i * F);
    return b;
  };
  hooks.forward = [&](ms::Context<float>& ctx, const ms::Tensor<float>& b) { return model.forward(ctx, ctx.input(b)); };
  hooks.validate = [&] {
    ms::Context<float> ctx(ms::Mode::eval);
    ms::NoGradGuard<float> ng(ctx);
    return ms::eval::evaluate(test_pl, model.forward(ctx, ctx.input(test_x)).value().clone()).ar_at(1);
  };
  trainer.fit(train_pos, hooks);
  for (const auto& e : trainer.history())
    std::cout << "epoch " << e.epoch << "  loss " << e.loss << "  active " << e.non_zero_rate << "  batch "
              << e.batch_size << "  test AR@1 " << e.val_ar_at_1 << "\n";
  return trainer.history().back().val_ar_at_1 > 0.02 ? 0 : 1;  // chance is 1/80
}
