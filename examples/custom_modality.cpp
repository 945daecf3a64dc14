// Adding a modality of your own: one task type and its registration, nothing else
// edited. The "thumbnail" modality describes a place by its front camera image
// averaged down to 4 x 4 RGB blocks (48 handcrafted numbers, with a random
// brightness change on the train split), fed to a small MLP. Registered by
// passing BuiltinTasks::with<ThumbnailTask> to the unimodal recipe, it trains,
// validates and checkpoints like the built-in branches. Run with --smoke for a
// quick check on the `tiny` synthetic world.
#include <cstring>
#include <filesystem>
#include <iostream>
#include <unistd.h>
#include <mssplace/data/image_io.hpp>
#include <mssplace/layers/mlp.hpp>
#include <mssplace_app/synth/generate.hpp>
#include <mssplace_app/recipes/unimodal.hpp>

namespace ms = mssplace;

struct ThumbnailTask {
  static constexpr std::string_view name = "thumbnail";
  using Model = ms::MLP<48, 64, 32>;
  static constexpr ms::index_t dim = 32;
  static constexpr ms::index_t default_chunk = 0;
  static constexpr ms::FileKind files = ms::FileKind::images;

  Model model;
  std::string camera;
  ThumbnailTask(const ms::TaskSettings& s, ms::Rng& init) : model(init), camera(s.cameras.at(0)) {}

  // what to load: the images of the first camera
  static void select(ms::data::PlaceDatasetOptions& o) { o.images = true; }
  // the handcrafted feature: 4 x 4 block means of each channel, in [0, 1]
  ms::Tensor<float> thumbnail(const ms::data::Image8& img) const {
    ms::Tensor<float> t({3, 4, 4});
    t.array().setZero();
    for (int y = 0; y < img.height; ++y)
      for (int x = 0; x < img.width; ++x)
        for (int c = 0; c < 3; ++c) t.at(c, y * 4 / img.height, x * 4 / img.width) += img.at(y, x, c) / 255.0f;
    const float cell = static_cast<float>(img.width * img.height) / 16.0f;
    t.array() /= cell;
    return t;
  }
  ms::data::PlaceSample load(const ms::data::PlaceDataset& ds, ms::index_t row, ms::Rng& rng, bool augment) const {
    ms::data::PlaceSample s;
    s.index = row;
    ms::Tensor<float> t = thumbnail(ds.load_image(row, camera));
    if (augment) t.array() *= static_cast<float>(rng.uniform(0.8, 1.2));  // brightness
    s.images[camera] = t;
    return s;
  }
  ms::data::PlaceSample read_file(const std::string& path, ms::data::CloudFormat) const {
    ms::data::PlaceSample s;
    s.images[camera] = thumbnail(ms::data::read_image(path, {.channels = 3}));
    return s;
  }
  // a batch [B, 3, 4, 4] -> the model's input [B, 48] -> descriptors [B, 32]
  ms::Var<float> forward(ms::Context<float>& ctx, const ms::data::PlaceBatch& b) {
    const ms::Tensor<float>& x = b.images.at(camera);
    ms::Tensor<float> flat({x.dim(0), 48});
    std::copy_n(x.data(), x.numel(), flat.data());
    return model.forward(ctx, ctx.input(flat));
  }
  void run_config(ms::io::RunConfig& r, const ms::data::PlaceDataset&) const {
    r.cameras = {camera};
    r.extra["feature"] = "4x4 RGB block means";
  }
};

using MyTasks = ms::BuiltinTasks::with<ThumbnailTask>;  // the registration

int main(int argc, char** argv) {
  const bool smoke = argc > 1 && std::strcmp(argv[1], "--smoke") == 0;
  const auto dir = std::filesystem::temp_directory_path() / ("mssplace_custom_modality_" + std::to_string(::getpid()));
  ms::synth::generate_dataset((dir / "world").string(), ms::synth::preset_config("tiny"), 3, true);
  ms::UnimodalConfig c;
  c.modality = "thumbnail";
  c.root = (dir / "world").string();
  c.cameras = {"stereo_centre"};
  c.epochs = smoke ? 4 : 20;
  c.milestones = {c.epochs * 3 / 4};
  c.lr = 3e-3;
  c.out_dir = (dir / "out").string();
  c.progress = !smoke;
  const ms::UnimodalResult r = ms::train_unimodal<MyTasks>(c);
  const auto test = ms::open_dataset<MyTasks>(c, "test");
  const double chance = 1.0 / static_cast<double>(test.size());
  for (const auto& e : r.history)
    std::cout << "epoch " << e.epoch << "  loss " << e.loss << "  batch " << e.batch_size << "  test AR@1 " << e.val_ar_at_1 << "\n";
  std::cout << "thumbnail modality: best test AR@1 " << r.best_val_ar_at_1 << " (chance about " << chance << "), weights "
            << r.best_weights << "\n";
  const bool ok = r.best_val_ar_at_1 > 2 * chance && std::filesystem::exists(r.best_weights);
  std::filesystem::remove_all(dir);
  return ok ? 0 : 1;
}
