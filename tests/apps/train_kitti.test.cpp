// `mssplace train --dataset kitti`: the bev recipe on raw KITTI odometry scans, rasterised with
// BEVPlace's generator before training. The fixture is a small odometry layout made of the three
// real KITTI 00 scans of ../shared/data (skipped when absent), each twice: at poses 0, 1, 2 m and
// again 200 m away, so that a batch has positives and negatives; sequence 00's calibration.
// Checked: the run trains and records where its inputs came from, describe reads the scans the same
// way (a scan and its copy get one descriptor, bit for bit, equal to describe --clouds), and a
// broken layout is refused before training with nothing written.
#include <doctest/doctest.h>

#include <filesystem>
#include <fstream>
#include <mssplace/io/safetensors.hpp>
#include <string>

#include "apps/cli_run.hpp"
#include "support/testing.hpp"

using namespace mssplace;
namespace fs = std::filesystem;

namespace {

using apps_testing::cli;
using apps_testing::q;
using apps_testing::scratch;

/// <root>/sequences/07 from the shared scans (empty path when they are absent).
fs::path kitti_fixture(const std::string& name) {
  const std::string scans = testing::shared_data("overlaptransformer_kitti00_scans/demo/scans");
  const std::string calib = testing::shared_data("kitti_calib_seq00/calib.txt");
  if (scans.empty() || calib.empty()) return {};
  const fs::path root = scratch() / name, seq = root / "sequences" / "07";
  fs::create_directories(seq / "velodyne");
  fs::copy_file(calib, seq / "calib.txt");
  std::ofstream poses(seq / "poses.txt");
  const char* files[] = {"000000", "000005", "000015"};
  for (int i = 0; i < 6; ++i) {
    char out[16];
    std::snprintf(out, sizeof out, "%06d.bin", i);
    fs::copy_file(scans + "/" + files[i % 3] + ".bin", seq / "velodyne" / out);
    poses << "1 0 0 0 0 1 0 0 0 0 1 " << (i < 3 ? i : 200 + i) << "\n";  // camera z: forward
  }
  return root;
}

}  // namespace

TEST_CASE("train --dataset kitti: raw scans train the bev model, and describe reads them the same way") {
  const fs::path root = kitti_fixture("kitti_ok");
  if (root.empty()) {
    MESSAGE("skipped: ../shared/data/overlaptransformer_kitti00_scans or kitti_calib_seq00 is absent");
    return;
  }
  const fs::path out = scratch() / "kitti_run";
  auto r = cli("train --dataset kitti --data " + q(root) + " --sequences 07 --epochs 1 --batch-size 6 --fixed-batch --frame-stride 1" +
               " --threads 1 --out " + q(out) + " --quiet");
  REQUIRE_MESSAGE(r.rc == 0, r.log);
  CHECK(fs::exists(out / "last.safetensors"));
  CHECK(fs::exists(out / "log.jsonl"));
  r = cli("info " + q(out / "last.safetensors"));
  REQUIRE_MESSAGE(r.rc == 0, r.log);
  CHECK_MESSAGE(r.log.find("kitti-velodyne-rasterised") != std::string::npos, r.log);

  const fs::path d1 = scratch() / "kitti_d1.safetensors", d2 = scratch() / "kitti_d2.safetensors";
  r = cli("describe --dataset kitti --data " + q(root) + " --sequence 07 --weights " + q(out / "last.safetensors") +
          " --output " + q(d1));
  REQUIRE_MESSAGE(r.rc == 0, r.log);
  r = cli("describe --clouds " + q(root / "sequences" / "07" / "velodyne") + " --cloud-format kitti --weights " +
          q(out / "last.safetensors") + " --output " + q(d2));
  REQUIRE_MESSAGE(r.rc == 0, r.log);
  const auto a = io::SafeTensors::load(d1.string()).get<float>("descriptors");
  const auto b = io::SafeTensors::load(d2.string()).get<float>("descriptors");
  REQUIRE(a.dim(0) == 6);
  CHECK(a.to_vector() == b.to_vector());
  const index_t D = a.dim(1);
  for (index_t i = 0; i < 3; ++i)  // frame i and i + 3 are one scan
    for (index_t k = 0; k < D; ++k) REQUIRE(a[i * D + k] == a[(i + 3) * D + k]);
  bool differ = false;  // and different scans are described differently
  for (index_t k = 0; k < D; ++k) differ = differ || a[k] != a[D + k];
  CHECK(differ);
}

TEST_CASE("train --dataset kitti: a missing scan or sequence is refused before training, nothing written") {
  const fs::path root = kitti_fixture("kitti_bad");
  if (root.empty()) {
    MESSAGE("skipped: ../shared/data/overlaptransformer_kitti00_scans or kitti_calib_seq00 is absent");
    return;
  }
  fs::remove(root / "sequences" / "07" / "velodyne" / "000004.bin");
  const fs::path out = scratch() / "kitti_bad_run";
  auto r = cli("train --dataset kitti --data " + q(root) + " --sequences 07 --epochs 1 --out " + q(out) + " --quiet");
  CHECK(r.rc != 0);
  CHECK_MESSAGE(r.log.find("000004.bin: missing scan") != std::string::npos, r.log);
  CHECK(!fs::exists(out / "last.safetensors"));
  CHECK(!fs::exists(out / "log.jsonl"));
  r = cli("train --dataset kitti --data " + q(root) + " --sequences 99 --epochs 1 --out " + q(out) + " --quiet");
  CHECK(r.rc != 0);
  CHECK_MESSAGE(r.log.find("99: no such KITTI sequence directory") != std::string::npos, r.log);
  CHECK(!fs::exists(out / "last.safetensors"));
}
