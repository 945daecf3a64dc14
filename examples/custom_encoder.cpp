// A custom image encoder and a custom camera fusion, trained with the library's trainer.
//   1. the encoder: a small CNN (Conv-BN-ReLU blocks with max pooling) composed with
//      Sequential instead of ResNet18, and GeM pooling as the head;
//   2. a user-written fusion (gated sum: each camera's descriptor is weighted, per channel,
//      by a sigmoid gate computed from itself) that satisfies the Fusion contract;
//   3. both plugged into ImageBranch<Backbone, Head, Fusion> (no library code touched) and
//      trained on the `tiny` synthetic world with Trainer + BatchHardMiner + FixedBatchSize.
// It prints test AR@1 before and after training.
// Run: example_custom_encoder [--smoke]   (30 epochs, about a minute; --smoke: 2 epochs, used by ctest)
#include <cstring>
#include <filesystem>
#include <iostream>
#include <mssplace/compose/sequential.hpp>
#include <mssplace/data/oxford.hpp>
#include <mssplace/eval/recall.hpp>
#include <mssplace/layers/activation.hpp>
#include <mssplace/layers/batch_norm.hpp>
#include <mssplace/layers/conv2d.hpp>
#include <mssplace/layers/gem.hpp>
#include <mssplace/layers/linear.hpp>
#include <mssplace/layers/pool2d.hpp>
#include <mssplace/models/image_branch.hpp>
#include "mssplace_app/platform/blas_reexec.hpp"  // application layer: OpenBLAS kernel choice, programs only
#include <mssplace/ops/activation.hpp>
#include <mssplace/ops/elementwise.hpp>
#include <mssplace/optim/adam.hpp>
#include <mssplace/train/trainer.hpp>
#include <mssplace_app/progress/terminal.hpp>
#include <mssplace_app/synth/generate.hpp>
#include <string>
#include <unistd.h>

namespace ms = mssplace;

// ---- 1. the encoder: [B, 3, H, W] -> [B, 64, H/8, W/8] ---------------------------------
// Sequential checks at compile time that each block's channels match the next one's.
template <int Cin, int Cout>
using ConvBnRelu = ms::Sequential<ms::Conv2d<Cin, Cout>, ms::BatchNorm2d<Cout>, ms::ReLU<>>;
using SmallCNN = ms::Sequential<ConvBnRelu<3, 16>, ms::MaxPool2d<>,   // /2
                                ConvBnRelu<16, 32>, ms::MaxPool2d<>,  // /4
                                ConvBnRelu<32, 64>, ms::MaxPool2d<>,  // /8
                                ConvBnRelu<64, 64>>;

// ---- 2. the fusion: y = sum_k sigmoid(W x_k + b) * x_k --------------------------------
// A Fusion has output_type and forward(ctx, vector<Var>); its parameters are visited like a
// layer's, so Adam trains the gate and the state dict names it "fusion.gate.weight".
template <int D>
struct GatedSum {
  using scalar_type = float;
  using output_type = ms::Var<float>;
  struct Options {};
  explicit GatedSum(ms::Rng& rng, Options = {}) : gate(rng) {}

  output_type forward(ms::Context<float>& ctx, const std::vector<ms::Var<float>>& xs) {
    MSSPLACE_CHECK(!xs.empty(), ms::ShapeError, "GatedSum: no inputs");
    std::vector<ms::Var<float>> gated;
    for (const auto& x : xs) gated.push_back(ms::ops::mul(ms::ops::sigmoid(gate.forward(ctx, x)), x));
    return gated.size() == 1 ? gated[0] : ms::ops::sum(gated);
  }
  template <class V>
  void visit_parameters(V& v) {
    ms::visit_child(v, "gate", gate);
  }
  ms::Linear<D, D> gate;
};

// ---- 3. the branch: encoder + GeM + gated camera fusion ------------------------------
using MyImageModel = ms::ImageBranch<SmallCNN, ms::GeM<>, GatedSum<64>>;

// The batch of one set of dataset rows: one [B, 3, H, W] tensor per camera.
std::vector<ms::Tensor<float>> load(const ms::data::PlaceDataset& ds, const std::vector<ms::index_t>& rows) {
  std::vector<ms::data::PlaceSample> s;
  for (ms::index_t i : rows) s.push_back(ds.get(i));
  auto b = ms::data::collate(s);
  std::vector<ms::Tensor<float>> cams;
  for (auto& [name, t] : b.images) cams.push_back(t);
  return cams;
}
ms::Var<float> forward(MyImageModel& m, ms::Context<float>& ctx, const std::vector<ms::Tensor<float>>& cams) {
  std::vector<ms::Var<float>> xs;
  for (const auto& c : cams) xs.push_back(ctx.input(c));
  return m.forward(ctx, xs);
}
// Test AR@1 (OpenPlaceRecognition protocol): descriptors in eval mode, without a tape.
double test_ar1(MyImageModel& m, const ms::data::PlaceDataset& test) {
  const auto d = ms::eval::compute_descriptors(test.size(), [&](ms::index_t b, ms::index_t e) {
    std::vector<ms::index_t> rows;
    for (ms::index_t i = b; i < e; ++i) rows.push_back(i);
    ms::Context<float> ctx(ms::Mode::eval);
    ms::NoGradGuard<float> ng(ctx);
    return forward(m, ctx, load(test, rows)).value().clone();
  });
  std::vector<ms::eval::Place> places;
  for (ms::index_t i = 0; i < test.size(); ++i) {
    const auto& r = test.row(i);
    places.push_back({r.track, r.northing, r.easting, r.in_query});
  }
  return ms::eval::evaluate(places, d).ar_at(1);
}

int main(int argc, char** argv) try {
  ms::apps::prefer_avx512_blas(argv);  // OpenBLAS's AVX-512 kernels where its CPU table falls short
  const bool smoke = argc > 1 && std::strcmp(argv[1], "--smoke") == 0;
  const auto root = std::filesystem::temp_directory_path() /
                    ("mssplace_example_custom_encoder_" + std::to_string(::getpid()));  // one per run
  std::cout << "generating the tiny synthetic world in " << root << "\n";
  ms::synth::generate_dataset(root.string(), ms::synth::preset_config("tiny"), 7, true);

  ms::data::PlaceDatasetOptions o;
  o.clouds = false;
  o.cameras = {"stereo_centre", "mono_rear"};  // two cameras, so the fusion has something to gate
  const auto train = ms::data::open_oxford(root.string(), o, 0);
  o.subset = "test";
  const auto test = ms::data::open_oxford(root.string(), o, 0);

  ms::Rng init(11);
  MyImageModel model(init);
  std::cout << "model: " << ms::parameter_count(model) << " parameters, " << train.size()
            << " training and " << test.size() << " test frames\n";
  const double before = test_ar1(model, test);

  ms::optim::Adam<float> adam(model, {.lr = 1e-3, .weight_decay = 1e-4});
  // The tiny world has few frames: a fixed batch of 16 gives several steps per epoch.
  ms::TerminalProgress bar;  // the application layer's terminal bar (the library prints nothing)
  ms::Trainer trainer(model, adam, ms::FixedBatchSize{16}, ms::BatchHardMiner{}, ms::TripletMarginLoss<>{},
                      ms::TrainerOptions{.epochs = smoke ? 2 : 30, .milestones = {20}, .progress = !smoke,
                                         .progress_sink = &bar, .label = "custom encoder"});
  ms::TrainingHooks<std::vector<ms::Tensor<float>>> hooks;
  hooks.load = [&](const std::vector<ms::index_t>& rows, ms::Rng&) { return load(train, rows); };
  hooks.forward = [&](ms::Context<float>& ctx, const std::vector<ms::Tensor<float>>& b) {
    return forward(model, ctx, b);
  };
  hooks.validate = [&] { return test_ar1(model, test); };
  std::vector<ms::Position> pos;
  for (ms::index_t i = 0; i < train.size(); ++i) pos.push_back({train.row(i).northing, train.row(i).easting});
  trainer.fit(pos, hooks);

  const double after = trainer.history().back().val_ar_at_1;
  std::cout << "test AR@1 before training " << before << ", after " << trainer.history().size() << " epochs "
            << after << " (best " << trainer.best_val() << ", chance about " << 1.0 / static_cast<double>(test.size())
            << ")\n";
  std::filesystem::remove_all(root);
  return after >= 0 ? 0 : 1;
} catch (const std::exception& e) {
  std::cerr << "custom_encoder: " << e.what() << "\n";
  return 1;
}
