// The bev modality on the real sequence 06 (skipped when ../shared/data is absent): the
// held-out split (the protocol's query range never trains), one tiny training step whose
// checkpoint carries the run configuration, and that configuration read back.
#include <doctest/doctest.h>

#include <cmath>
#include <filesystem>
#include <mssplace/core/parallel.hpp>
#include <mssplace/io/state_dict.hpp>
#include <mssplace_app/recipes/bev.hpp>
#include <unistd.h>

#include "support/testing.hpp"

using namespace mssplace;
namespace fs = std::filesystem;

namespace {
struct ThreadsGuard {
  int before = num_threads();
  explicit ThreadsGuard(int n) { set_num_threads(n); }
  ~ThreadsGuard() { set_num_threads(before); }
};

// A tiny run on sequence 06: 12 x 32 polar input, every 4th frame, batches of 8.
BevTrainConfig tiny_run(const std::string& root, const fs::path& out, int epochs, index_t batches) {
  BevTrainConfig c;
  c.root = root;
  c.sequences = {"06"};
  c.input = {.pool = 1, .polar_rings = 12, .polar_sectors = 32};
  c.frame_stride = 4;
  c.val_stride = 12;
  c.epochs = epochs;
  c.max_batches_per_epoch = batches;
  c.batch_size = 8;
  c.progress = false;
  c.out_dir = out.string();
  return c;
}
// The split tests' configuration: sequence 06, every frame trains; false (skipped) without the data.
// The real sequences' root, or "" (and the skip message) when ../shared/data is absent.
std::string kitti_bev_root() {
  std::string root = testing::shared_data("bevplace_kitti_bev/KITTI");
  if (root.empty()) MESSAGE("skipped: ../shared/data/bevplace_kitti_bev/KITTI is absent");
  return root;
}
bool split_06(BevTrainConfig& c, index_t val_stride) {
  c.root = kitti_bev_root();
  if (c.root.empty()) return false;
  c.sequences = {"06"};
  c.val_stride = val_stride;
  c.frame_stride = 1;
  return true;
}
}  // namespace

TEST_CASE("bev: held-out split of the training sequences") {
  BevTrainConfig c;
  if (!split_06(c, 3)) return;
  const auto sp = bev_split(c);
  REQUIRE(sp.val.size() == 1);
  CHECK(sp.train.size() == 1101 - 301);
  for (index_t f : sp.train.frame) CHECK((f < 800 || f > 1100));
  const auto& p = sp.val_protocol[0];
  const auto& v = sp.val[0];
  CHECK(p.db_first == 0);
  CHECK(v.frame[static_cast<std::size_t>(p.db_last)] == 597);
  CHECK(v.frame[static_cast<std::size_t>(p.query_first)] == 801);
  CHECK(p.query_last == v.size() - 1);
  CHECK(v.frame.back() == 1098);
  // sequences are kept apart: another sequence's positions are shifted by 1e6 per slot
  CHECK(sp.train.positions[0].northing == doctest::Approx(1e6));
  c.sequences = {"06", "99"};
  CHECK_THROWS_WITH_AS(bev_split(c), doctest::Contains("99: no such sequence directory"), IoError);
}

TEST_CASE("bev: --holdout-block holds out every other block of the query range, the rest trains") {
  BevTrainConfig c;
  if (!split_06(c, 1)) return;
  c.holdout_block = 100;  // 06's queries 800..1100: 800-899 and 1000-1099 held out, 900-999 and 1100 train
  const auto sp = bev_split(c);
  REQUIRE(sp.val.size() == 1);
  auto held = [](index_t f) { return f >= 800 && f <= 1100 && (f - 800) / 100 % 2 == 0; };
  CHECK(sp.train.size() == 1101 - 200);
  for (index_t f : sp.train.frame) CHECK_FALSE(held(f));
  CHECK(sp.train.holdout_block == 100);
  const auto& p = sp.val_protocol[0];
  const auto& v = sp.val[0];
  CHECK(p.query_last - p.query_first + 1 == 200);
  for (index_t i = p.query_first; i <= p.query_last; ++i) CHECK(held(v.frame[static_cast<std::size_t>(i)]));
  CHECK(v.frame[static_cast<std::size_t>(p.db_last)] == 599);
  // the run configuration says how model selection was done
  CHECK(bev_run_config(c).protocol.find("every other block of 100") != std::string::npos);
  c.holdout_block = -1;
  CHECK_THROWS_WITH_AS(bev_split(c), doctest::Contains("--holdout-block -1"), ValueError);
}

TEST_CASE("bev: a tiny training run writes weights with the run configuration") {
  const std::string root = kitti_bev_root();
  if (root.empty()) return;
  const fs::path out = fs::temp_directory_path() / ("mssplace_bev_" + std::to_string(::getpid()));
  const BevTrainConfig c = tiny_run(root, out, 1, 1);
  const auto r = train_bev(c);
  CHECK(r.epochs == 1);
  CHECK(r.best_val_recall_at_1 >= 0);
  CHECK(r.best_val_recall_at_1 <= 1);
  const auto st = io::SafeTensors::load(r.best_weights);
  const auto rc = io::RunConfig::read(st);
  REQUIRE(rc.has_value());
  CHECK(rc->modality == "bev");
  CHECK(rc->dataset == "kitti-bev");
  CHECK(rc->image->height == 12);
  CHECK(rc->image->width == 32);
  CHECK(bev_input_options(*rc).polar_rings == 12);
  CHECK(bev_input_options(*rc).polar_sectors == 32);
  Rng rng(0);
  BevModel<float> m(rng);
  io::load_state_dict(m, st);
  io::RunConfig other = *rc;
  other.modality = "semantic";
  CHECK_THROWS_WITH_AS(bev_input_options(other), doctest::Contains("not a bev model"), IoError);
  fs::remove_all(out);
}

TEST_CASE("bev: a run resumed from last continues bit for bit like the uninterrupted one") {
  const std::string root = kitti_bev_root();
  if (root.empty()) return;
  const fs::path dir = fs::temp_directory_path() / ("mssplace_bev_resume_" + std::to_string(::getpid()));
  ThreadsGuard one_thread(1);  // OpenMP reductions add in thread order: bitwise comparisons need one thread
  auto run = [&](const fs::path& out, int epochs, const std::string& resume) {
    BevTrainConfig c = tiny_run(root, out, epochs, 2);
    c.milestones = {1};  // the resumed epoch has another learning rate
    c.resume = resume;
    return train_bev(c);
  };
  auto weights = [](const fs::path& p) {
    const auto st = io::SafeTensors::load(p.string());
    std::vector<float> v;
    for (const auto& [k, e] : st.tensors) {
      (void)e;
      const auto t = st.get<float>(k).to_vector();
      v.insert(v.end(), t.begin(), t.end());
    }
    return v;
  };
  const auto full = run(dir / "full", 2, "");
  run(dir / "cut", 1, "");
  const auto resumed = run(dir / "cut", 2, (dir / "cut" / "last").string());
  CHECK(resumed.epochs == 2);
  CHECK(resumed.history.size() == 1);  // only the second epoch ran in this process
  CHECK(resumed.history[0].loss == full.history[1].loss);
  CHECK(resumed.best_val_recall_at_1 == full.best_val_recall_at_1);
  CHECK(weights(dir / "cut" / "last.safetensors") == weights(dir / "full" / "last.safetensors"));  // bitwise
  const auto again = run(dir / "again", 2, "");  // the uninterrupted run is itself reproducible (one thread)
  CHECK(weights(dir / "again" / "last.safetensors") == weights(dir / "full" / "last.safetensors"));
  CHECK(again.history[1].loss == full.history[1].loss);
  fs::remove_all(dir);
}

TEST_CASE("bev: --rotations trains the Cartesian trunk over turns, the weights carry it, polar turns are refused") {
  const std::string root = kitti_bev_root();
  if (root.empty()) return;
  const fs::path out = fs::temp_directory_path() / ("mssplace_bev_rot_" + std::to_string(::getpid()));
  BevTrainConfig c = tiny_run(root, out, 1, 1);
  c.input = {.pool = 8, .polar_rings = 0, .polar_sectors = 0, .rotations = 4};  // 18 x 18, four quarter turns
  const auto r = train_bev(c);
  const auto st = io::SafeTensors::load(r.best_weights);
  const auto rc = io::RunConfig::read(st);
  REQUIRE(rc.has_value());
  const BevInputOptions in = bev_input_options(*rc);
  CHECK(in.rotations == 4);
  CHECK(in.pool == 8);
  CHECK(rc->image->height == 18);
  Rng rng(0);
  BevTask<BevModel<float>> task(in, rng);
  CHECK(task.model.backbone.backbone.rotations == 4);
  io::load_state_dict(task.model, st);  // the same keys as a plain trunk
  // Exactly invariant to quarter turns of the network's input (up to float rounding).
  Context<float> ctx(Mode::eval);
  data::Image8 bev(151, 151, 1);  // random pixels through the task's own input path (8 x 8 pooling)
  Rng px(5);
  for (auto& p : bev.pixels) p = static_cast<std::uint8_t>(px.uniform() * 255);
  const auto x = ctx.input(bev_batch(std::vector<data::Image8>{bev}, {0}, in));
  CHECK(x.shape() == Shape{1, 1, 18, 18});
  const auto d = task.model.forward(ctx, x).value();
  const auto d1 = task.model.forward(ctx, ops::rot90(x, 1)).value();
  float worst = 0;
  for (index_t i = 0; i < d.numel(); ++i) worst = std::max(worst, std::abs(d1.data()[i] - d.data()[i]));
  CHECK(worst < 1e-5f);  // unit-norm descriptors of 256 values
  // weights written before --rotations have no such key: one turn
  io::RunConfig old = *rc;
  old.bev.erase("rotations");
  CHECK(bev_input_options(old).rotations == 1);
  BevInputOptions polar{.pool = 1, .polar_rings = 48, .polar_sectors = 128, .rotations = 2};
  CHECK_THROWS_WITH_AS(bev_model_options<BevModel<float>>(polar), doctest::Contains("--polar-rings 0"), ValueError);
  polar.polar_rings = 0;
  polar.rotations = 3;
  CHECK_THROWS_WITH_AS(bev_model_options<BevModel<float>>(polar), doctest::Contains("1, 2 or 4"), ValueError);
  fs::remove_all(out);
}

TEST_CASE("bev: --polar-wrap trains the polar trunk over wrapped sectors, the weights carry it, bad wraps are refused") {
  const std::string root = kitti_bev_root();
  if (root.empty()) return;
  const fs::path out = fs::temp_directory_path() / ("mssplace_bev_wrap_" + std::to_string(::getpid()));
  BevTrainConfig c = tiny_run(root, out, 1, 1);
  c.input.polar_wrap = 16;  // 12 x 32 polar input, 16 sectors wrapped on each side: 12 x 64 through the trunk
  const auto r = train_bev(c);
  const auto st = io::SafeTensors::load(r.best_weights);
  const auto rc = io::RunConfig::read(st);
  REQUIRE(rc.has_value());
  const BevInputOptions in = bev_input_options(*rc);
  CHECK(in.polar_wrap == 16);
  CHECK(rc->image->width == 32);  // the input itself is not widened
  Rng rng(0);
  BevTask<BevModel<float>> task(in, rng);
  CHECK(task.model.backbone.wrap == 16);
  io::load_state_dict(task.model, st);  // the same keys as a plain trunk
  data::Image8 bev(151, 151, 1);
  Rng px(5);
  for (auto& p : bev.pixels) p = static_cast<std::uint8_t>(px.uniform() * 255);
  const auto d = task.describe({bev});
  CHECK(d.shape() == Shape{1, 256});
  double norm = 0;
  for (index_t i = 0; i < d.numel(); ++i) norm += double(d.data()[i]) * d.data()[i];
  CHECK(std::isfinite(norm));
  CHECK(norm > 0);
  // weights written before --polar-wrap have no such key: no wrap
  io::RunConfig old = *rc;
  old.bev.erase("polar_wrap");
  CHECK(bev_input_options(old).polar_wrap == 0);
  BevInputOptions bad = in;
  bad.polar_wrap = 8;
  CHECK_THROWS_WITH_AS(bev_model_options<BevModel<float>>(bad), doctest::Contains("multiple of the trunk's stride 16"), ValueError);
  bad.polar_wrap = 32;  // more than half of 32 sectors
  CHECK_THROWS_WITH_AS(bev_model_options<BevModel<float>>(bad), doctest::Contains("more than half"), ValueError);
  BevInputOptions cart{.pool = 8, .polar_rings = 0, .polar_sectors = 0, .rotations = 1, .polar_wrap = 16};
  CHECK_THROWS_WITH_AS(bev_model_options<BevModel<float>>(cart), doctest::Contains("--polar-rings > 0"), ValueError);
  // -1 (the recipe's default): a quarter of the sectors in whole feature columns, none for Cartesian input
  CHECK(resolve_polar_wrap({.pool = 1, .polar_rings = 48, .polar_sectors = 128, .polar_wrap = -1}).polar_wrap == 32);
  CHECK(resolve_polar_wrap({.pool = 1, .polar_rings = 12, .polar_sectors = 32, .polar_wrap = -1}).polar_wrap == 0);
  CHECK(resolve_polar_wrap({.pool = 2, .polar_wrap = -1}).polar_wrap == 0);
  CHECK(resolve_polar_wrap({.pool = 1, .polar_rings = 48, .polar_sectors = 128, .polar_wrap = 16}).polar_wrap == 16);
  cart.polar_wrap = -1;
  CHECK_NOTHROW(bev_model_options<BevModel<float>>(cart));
  const io::RunConfig dflt = bev_run_config(BevTrainConfig{});
  CHECK(dflt.bev["polar_wrap"] == 32);  // the default recipe records the wrap it trained with
  fs::remove_all(out);
}
