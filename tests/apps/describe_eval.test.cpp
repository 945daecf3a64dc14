// `mssplace describe` and `mssplace eval` on KITTI in BEVPlace's layout (the real sequence 06,
// skipped when ../shared/data is absent): raw-pixel and file-descriptor evaluation with the
// JSON contract, describe on raw image files against the library, the run configuration
// read from the weights, and the refusals (a contradicting flag, an unknown sequence, weights
// without a configuration, raw scans for a BEV model (rasterised), a bad layout for train) with nothing
// half-written.
#include <doctest/doctest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <mssplace/data/bev_raster.hpp>
#include <mssplace/data/cloud_io.hpp>
#include <mssplace/io/safetensors.hpp>
#include <mssplace/io/state_dict.hpp>
#include <mssplace/models/raw_pixels.hpp>
#include <mssplace/data/bev_raster.hpp>
#include <mssplace_app/recipes/bev.hpp>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <sys/wait.h>
#include <unistd.h>

#include "apps/cli_run.hpp"
#include "support/testing.hpp"

using namespace mssplace;
namespace fs = std::filesystem;

namespace {

using apps_testing::cli;
using apps_testing::q;
using apps_testing::scratch;

nlohmann::json read_json(const fs::path& p) {
  std::ifstream f(p);
  return nlohmann::json::parse(f);
}

// Untrained BEV weights (seeded) with a run configuration (pool 8: a cheap 18 x 18 input).
fs::path bev_weights(bool with_config) {
  const fs::path w = scratch() / (with_config ? "bev.safetensors" : "bare.safetensors");
  if (fs::exists(w)) return w;
  Rng rng(5);
  BevModel<float> m(rng);
  io::SafeTensors st = io::state_dict(m);
  BevTrainConfig c;
  c.input = {.pool = 8};  // Cartesian, 18 x 18
  if (with_config) bev_run_config(c).write(st);
  st.save(w.string());
  return w;
}

}  // namespace

TEST_CASE("describe/eval: kitti-bev raw pixels and descriptor files (the JSON contract)") {
  const std::string root = testing::shared_data("bevplace_kitti_bev/KITTI");
  if (root.empty()) {
    MESSAGE("skipped: ../shared/data/bevplace_kitti_bev/KITTI is absent");
    return;
  }
  const fs::path j1 = scratch() / "raw.json";
  auto r = cli("eval --dataset kitti-bev --data " + q(root) + " --sequence 06 --raw-pixels --json " + q(j1));
  REQUIRE_MESSAGE(r.rc == 0, r.log);
  const auto j = read_json(j1);
  CHECK(j["recall_at_n"]["1"].get<double>() == doctest::Approx(0.9519).epsilon(1e-3));
  for (const char* n : {"1", "5", "10", "20"}) CHECK(j["recall_at_n"].contains(n));
  CHECK(j["num_queries"] == 270);
  CHECK(j["num_database"] == 600);

  // the same descriptors through a file give the same numbers
  const auto seq = data::open_kitti_bev(root, "06");
  io::SafeTensors st;
  st.put("descriptors", raw_pixel_descriptors(seq.load_all(), 4));
  const fs::path d = scratch() / "raw.safetensors";
  st.save(d.string());
  const fs::path j2 = scratch() / "file.json";
  r = cli("eval --dataset kitti-bev --data " + q(root) + " --sequence 06 --descriptors " + q(d) + " --json " + q(j2));
  REQUIRE_MESSAGE(r.rc == 0, r.log);
  CHECK(read_json(j2)["recall_at_n"] == j["recall_at_n"]);

  // wrong row count, unknown sequence: refused, no JSON written
  io::SafeTensors few;
  few.put("descriptors", Tensor<float>({10, 4}));
  const fs::path df = scratch() / "few.safetensors";
  few.save(df.string());
  const fs::path j3 = scratch() / "never.json";
  r = cli("eval --dataset kitti-bev --data " + q(root) + " --sequence 06 --descriptors " + q(df) + " --json " + q(j3));
  CHECK(r.rc != 0);
  CHECK(r.log.find("10 descriptors but sequence 06 has 1101 frames") != std::string::npos);
  r = cli("eval --dataset kitti-bev --data " + q(root) + " --sequence 08 --raw-pixels --json " + q(j3));
  CHECK(r.rc != 0);
  CHECK(r.log.find("unknown KITTI sequence '08'") != std::string::npos);
  CHECK(!fs::exists(j3));
}

TEST_CASE("describe: raw BEV image files with the weights' configuration, and refusals") {
  const std::string root = testing::shared_data("bevplace_kitti_bev/KITTI");
  if (root.empty()) {
    MESSAGE("skipped: ../shared/data/bevplace_kitti_bev/KITTI is absent");
    return;
  }
  const fs::path imgs = scratch() / "imgs";
  fs::create_directories(imgs);
  const auto seq = data::open_kitti_bev(root, "06");
  std::vector<data::Image8> ref;
  for (index_t i : {0, 300, 850}) {
    fs::copy_file(seq.image_path(i), imgs / fs::path(seq.image_path(i)).filename(), fs::copy_options::overwrite_existing);
    ref.push_back(seq.load(i));
  }
  const fs::path w = bev_weights(true), out = scratch() / "d.safetensors";
  auto r = cli("describe --images " + q(imgs) + " --weights " + q(w) + " --output " + q(out));
  REQUIRE_MESSAGE(r.rc == 0, r.log);
  const auto d = io::SafeTensors::load(out.string()).get<float>("descriptors");
  CHECK(d.shape() == Shape{3, 256});
  Rng rng(5);
  BevModel<float> m(rng);
  const auto expect = describe_bev(m, ref, {.pool = 8});
  CHECK(testing::max_rel_diff(d, expect, 1e-5) < 1e-4);

  const fs::path never = scratch() / "never.safetensors";
  r = cli("describe --images " + q(imgs) + " --weights " + q(w) + " --modality semantic --output " + q(never));
  CHECK(r.rc != 0);
  CHECK(r.log.find("--modality semantic contradicts the checkpoint's modality bev") != std::string::npos);
  r = cli("describe --images " + q(imgs) + " --weights " + q(bev_weights(false)) + " --output " + q(never));
  CHECK(r.rc != 0);
  CHECK(r.log.find("no run configuration") != std::string::npos);
  r = cli("describe --clouds " + q(imgs) + " --weights " + q(w) + " --output " + q(never));
  CHECK(r.rc != 0);  // a folder without .bin files
  CHECK(!fs::exists(never));
}

TEST_CASE("describe: a bev model given raw Velodyne scans rasterises them first") {
  const std::string scans = testing::shared_data("overlaptransformer_kitti00_scans/demo/scans");
  if (scans.empty()) {
    MESSAGE("skipped: ../shared/data/overlaptransformer_kitti00_scans is absent");
    return;
  }
  const fs::path w = bev_weights(true), out = scratch() / "clouds.safetensors";
  auto r = cli("describe --clouds " + q(scans) + " --cloud-format kitti --weights " + q(w) + " --output " + q(out));
  REQUIRE_MESSAGE(r.rc == 0, r.log);
  const auto d = io::SafeTensors::load(out.string()).get<float>("descriptors");
  CHECK(d.shape() == Shape{3, 256});
  std::vector<data::Image8> bev;  // file order: 000000, 000005, 000015
  for (const char* f : {"000000", "000005", "000015"})
    bev.push_back(data::rasterise_bev(data::read_cloud(scans + "/" + f + ".bin", data::CloudFormat::f32_xyzr)));
  Rng rng(5);
  BevModel<float> m(rng);
  CHECK(testing::max_rel_diff(d, describe_bev(m, bev, {.pool = 8}), 1e-5) < 1e-4);
  // a cloud file whose size is not a whole number of records: refused naming it, nothing written
  const fs::path bad = scratch() / "bad_clouds", never = scratch() / "never_c.safetensors";
  fs::create_directories(bad);
  std::ofstream(bad / "000000.bin", std::ios::binary) << "0123456789";
  r = cli("describe --clouds " + q(bad) + " --cloud-format kitti --weights " + q(w) + " --output " + q(never));
  CHECK(r.rc != 0);
  CHECK(r.log.find("000000.bin") != std::string::npos);
  CHECK(!fs::exists(never));
}

TEST_CASE("train --dataset kitti-bev: a bad layout fails before training and writes nothing") {
  const fs::path root = scratch() / "bad_root";
  fs::create_directories(root / "06" / "imgs");
  { std::ofstream f(root / "06" / "pose.txt"); f << "1 0 0 0 0 1 0 0 0 0 1 0\n"; }
  const fs::path out = scratch() / "train_out";
  auto r = cli("train --dataset kitti-bev --data " + q(root) + " --sequences 06 --out " + q(out) + " --quiet");
  CHECK(r.rc != 0);
  CHECK(r.log.find("000000.png: missing image") != std::string::npos);
  CHECK(!fs::exists(out / "best.safetensors"));
  CHECK(!fs::exists(out / "log.jsonl"));
  r = cli("train --dataset kitti-bev --data " + q(root) + " --sequences 99 --out " + q(out) + " --quiet");
  CHECK(r.rc != 0);
  CHECK(r.log.find("99: no such sequence directory") != std::string::npos);
}
