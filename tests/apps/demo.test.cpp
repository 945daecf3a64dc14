// `mssplace demo` -> `mssplace infer` -> `mssplace eval`: the demo's late-fusion checkpoints
// carry their configuration (cameras, voxel, fusion scales), so `infer` on the demo's test
// split (raw points, quantised by infer with the checkpoint's voxel) and `eval` give the
// demo's table rows L+I(A) and L+I(A)+S(A) exactly. The demo runs at its smallest size
// (tiny world, one epoch of two batches per branch): about 20 s of CPU, not the full demo's 9 minutes.
// Also: `info` on the checkpoints, and flags and batches that contradict them are refused
// (all in one test case, so ctest runs the demo once).
#include <doctest/doctest.h>

#include <filesystem>
#include <mssplace/data/cameras.hpp>
#include <mssplace/data/oxford.hpp>
#include <mssplace/io/run_config.hpp>
#include <nlohmann/json.hpp>
#include <string>

#include "apps/cli_run.hpp"
#include "support/testing.hpp"

using namespace mssplace;
using namespace apps_testing;

namespace {

bool has(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }

nlohmann::json read_json(const fs::path& p) { return nlohmann::json::parse(io::read_file(p.string())); }

/// The demo, run once per test binary (smallest world and budget).
const fs::path& demo_out() {
  static const fs::path out = [] {
    const fs::path o = scratch() / "demo";
    const Run r = cli("demo --out \"" + o.string() +
                      "\" --preset tiny --epoch-scale 0.01 --max-batches 2 --quiet --seed 3");
    REQUIRE_MESSAGE(r.rc == 0, r.log);
    return o;
  }();
  return out;
}

/// The demo world's test split as one infer batch: images_<cam>, masks_<cam> (with_masks) and
/// raw points pointclouds_lidar_points [N, 3] + pointclouds_lidar_lengths [B].
fs::path test_batch(bool with_masks) {
  const std::string world = (demo_out() / "world").string();
  const auto cams = data::camera_set("A", data::DatasetKind::oxford);
  const auto ds = data::open_oxford(
      world, {.subset = "test", .cameras = cams, .clouds = true, .images = true, .masks = with_masks}, 0);
  std::vector<data::PlaceSample> samples;
  for (index_t i = 0; i < ds.size(); ++i) samples.push_back(ds.get(i));
  const auto b = data::collate(samples);
  io::SafeTensors in;
  for (const auto& [cam, t] : b.images) in.put("images_" + cam, t);
  for (const auto& [cam, t] : b.masks) in.put("masks_" + cam, t);
  index_t total = 0;
  std::vector<std::int32_t> lengths;
  for (const auto& c : b.clouds) total += c.dim(0), lengths.push_back(static_cast<std::int32_t>(c.dim(0)));
  Tensor<float> pts = Tensor<float>::empty({total, 3});
  index_t r = 0;
  for (const auto& c : b.clouds) {
    std::copy_n(c.data(), c.numel(), pts.data() + r * 3);
    r += c.dim(0);
  }
  in.put("pointclouds_lidar_points", pts);
  in.put<std::int32_t>("pointclouds_lidar_lengths", Shape{static_cast<index_t>(lengths.size())}, lengths);
  const fs::path p = scratch() / (with_masks ? "demo_batch_lis.safetensors" : "demo_batch_li.safetensors");
  in.save(p.string());
  return p;
}

nlohmann::json demo_row(const std::string& name) {
  for (const auto& row : read_json(demo_out() / "results.json"))
    if (row["name"] == name) return row;
  FAIL("results.json has no row " << name);
  return {};
}

/// infer refuses flags and batches that contradict the checkpoint's configuration.
void check_refusals() {
  const fs::path w = demo_out() / "checkpoints" / "mssplace-li.safetensors", in = test_batch(false),
                 out = scratch() / "refused.safetensors";
  const std::string base = " --weights \"" + w.string() + "\" --input \"" + in.string() + "\" --output \"" +
                           out.string() + "\"";
  Run r = cli("infer --model mssplace-li --voxel 0.05" + base);
  CHECK(r.rc != 0);
  CHECK(has(r.log, "--voxel 0.05 contradicts the checkpoint's voxel 0.02 (" + w.string() + ")"));
  r = cli("infer --model mssplace-li --cameras stereo_centre" + base);
  CHECK(r.rc != 0);
  CHECK(has(r.log, "--cameras stereo_centre contradicts the checkpoint's cameras"));
  r = cli("infer --model mssplace-lis" + base);
  CHECK(r.rc != 0);
  CHECK(has(r.log, "--model mssplace-lis contradicts the checkpoint's modality mssplace-li"));
  // agreeing flags are fine
  r = cli("infer --model mssplace-li --voxel 0.02 --cameras mono_left,mono_rear,mono_right,stereo_centre" + base);
  CHECK_MESSAGE(r.rc == 0, r.log);
  // a batch with other cameras than the checkpoint's
  io::SafeTensors b = io::SafeTensors::load(in.string());
  b.tensors.erase("images_mono_rear");
  const fs::path in3 = scratch() / "three_cams.safetensors";
  b.save(in3.string());
  r = cli("infer --model mssplace-li --weights \"" + w.string() + "\" --input \"" + in3.string() + "\" --output \"" +
          out.string() + "\"");
  CHECK(r.rc != 0);
  CHECK(has(r.log, "the batch has cameras mono_left,mono_right,stereo_centre but the model takes "
                   "mono_left,mono_rear,mono_right,stereo_centre (the checkpoint's cameras, "));
  // images of another size than the checkpoint's
  b = io::SafeTensors::load(in.string());
  for (auto& [k, e] : b.tensors)
    if (k.rfind("images_", 0) == 0) {
      const index_t B = e.shape[0];
      b.put(k, Tensor<float>(Shape{B, 3, 16, 24}));
    }
  b.save(in3.string());
  r = cli("infer --model mssplace-li --weights \"" + w.string() + "\" --input \"" + in3.string() + "\" --output \"" +
          out.string() + "\"");
  CHECK(r.rc != 0);
  CHECK(has(r.log, "holds 16 x 24 images but the checkpoint's image size is 32 x 48 (" + w.string() + ")"));
  // raw points whose lengths do not add up
  b = io::SafeTensors::load(in.string());
  b.put<std::int32_t>("pointclouds_lidar_lengths", Shape{1}, {3});
  b.save(in3.string());
  r = cli("infer --model mssplace-li --weights \"" + w.string() + "\" --input \"" + in3.string() + "\" --output \"" +
          out.string() + "\"");
  CHECK(r.rc != 0);
  CHECK(has(r.log, "pointclouds_lidar_lengths add up to 3 points"));
}

}  // namespace

TEST_SUITE("apps") {
  TEST_CASE("demo checkpoints: infer + eval reproduce the demo's fused rows and contradicting flags are refused") {
    const fs::path ckpt = demo_out() / "checkpoints";
    const std::string csv = (demo_out() / "world" / "test.csv").string();
    for (const auto& [model, row, masks] : {std::tuple{"mssplace-li", "L+I(A)", false},
                                            std::tuple{"mssplace-lis", "L+I(A)+S(A)", true}}) {
      CAPTURE(model);
      const fs::path w = ckpt / (std::string(model) + ".safetensors"), in = test_batch(masks),
                     out = scratch() / (std::string(model) + "_desc.safetensors"),
                     res = scratch() / (std::string(model) + "_eval.json");
      Run r = cli("infer --model " + std::string(model) + " --weights \"" + w.string() + "\" --input \"" +
                  in.string() + "\" --output \"" + out.string() + "\"");
      REQUIRE_MESSAGE(r.rc == 0, r.log);
      r = cli("eval --csv \"" + csv + "\" --descriptors \"" + out.string() + "\" --key final_descriptor --json \"" +
              res.string() + "\"");
      REQUIRE_MESSAGE(r.rc == 0, r.log);
      const auto got = read_json(res), want = demo_row(row);
      CHECK(got["ar_at_1"].get<double>() == want["ar_at_1"].get<double>());
      CHECK(got["ar_at_1_percent"].get<double>() == want["ar_at_1_percent"].get<double>());
      CHECK(got["ar_at_n"] == want["ar_at_n"]);
      CHECK(got["num_pairs"] == want["num_pairs"]);
      // the stored configuration, as info prints it
      const auto cfg = io::RunConfig::read(io::SafeTensors::load(w.string()));
      REQUIRE(cfg.has_value());
      CHECK(cfg->modality == model);
      CHECK(*cfg->voxel == 0.02);
      CHECK(cfg->cameras == data::camera_set("A", data::DatasetKind::oxford));
      CHECK(cfg->fusion_scales.size() == (masks ? 3u : 2u));
      CHECK(cfg->fusion_scales[0] == want["scales"]["I(A)"].get<double>());
      r = cli("info \"" + w.string() + "\"");
      REQUIRE_MESSAGE(r.rc == 0, r.log);
      CHECK(has(r.log, "modality      " + std::string(model)));
      CHECK(has(r.log, "fusion_scales"));
      CHECK(has(r.log, "voxel         0.02"));
      CHECK(has(r.log, "format      mssplace-weights"));
      r = cli("info --json \"" + w.string() + "\"");
      REQUIRE_MESSAGE(r.rc == 0, r.log);
      const auto j = nlohmann::json::parse(r.log);
      CHECK(j["config"]["modality"] == model);
      CHECK(j["parameters"].get<long long>() > 1000000);
    }
    // the branch weights written by the trainer carry their own configuration
    const auto lcfg = io::RunConfig::read(io::SafeTensors::load((demo_out() / "L" / "best.safetensors").string()));
    REQUIRE(lcfg.has_value());
    CHECK(lcfg->modality == "lidar");
    CHECK(*lcfg->voxel == 0.02);
    CHECK(lcfg->version == mssplace::version);
    const auto icfg = io::RunConfig::read(io::SafeTensors::load((demo_out() / "I(A)" / "best.safetensors").string()));
    REQUIRE(icfg.has_value());
    CHECK(icfg->modality == "image");
    REQUIRE(icfg->image.has_value());
    CHECK(icfg->image->height == 32);
    CHECK(icfg->image->width == 48);
    check_refusals();  // one test case: the demo runs once per ctest process
  }

}
