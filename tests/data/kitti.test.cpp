#include <doctest/doctest.h>

#include <filesystem>
#include <mssplace/data/kitti.hpp>

#include "support/testing.hpp"

using namespace mssplace;
using namespace mssplace::data;
namespace fs = std::filesystem;

namespace {
void put(const std::string& p, const std::string& bytes) {
  fs::create_directories(fs::path(p).parent_path());
  io::write_file_atomic(p, bytes);
}
const char* calib_text =
    "P0: 1 0 0 0 0 1 0 0 0 0 1 0\n"
    "Tr: 0 -1 0 0 0 0 -1 0 1 0 0 0\n";  // velodyne (x fwd, y left, z up) -> camera (z fwd, x right, y down)
}  // namespace

TEST_SUITE("data") {
  TEST_CASE("kitti: written sequence: scans, poses through calib, times, errors") {
    const std::string dir = (fs::temp_directory_path() / ("mssplace_kitti_" + std::to_string(::getpid())) / "sequences" / "07").string();
    put(dir + "/calib.txt", calib_text);
    // camera 0 moves 2 m forward (camera z) per frame
    put(dir + "/poses.txt", "1 0 0 0 0 1 0 0 0 0 1 0\n1 0 0 0 0 1 0 0 0 0 1 2\n");
    put(dir + "/times.txt", "0.0\n0.1\n");
    put(dir + "/velodyne/000000.bin", encode_cloud_f32({1, 2, 3, 0.5f, 4, 5, 6, 0.25f}));
    KittiSequence seq(dir);
    CHECK(seq.size() == 2);
    CHECK(seq.has_scan(0));
    CHECK(!seq.has_scan(1));
    // 2 m along camera z = 2 m along LiDAR x
    CHECK(seq.lidar_pose(1)(0, 3) == doctest::Approx(2.0));
    CHECK(seq.lidar_pose(1)(1, 3) == doctest::Approx(0.0));
    PlaceSample s = seq.get(0);
    CHECK(s.track == "07");
    CHECK(s.cloud.shape() == Shape{2, 3});
    CHECK(s.cloud.at(1, 2) == 6.0f);
    CHECK_THROWS_WITH_AS(seq.get(1), doctest::Contains("000001.bin: cannot open"), IoError);
    put(dir + "/poses.txt", "1 0 0 0 0 1 0 0 0 0 1\n");
    CHECK_THROWS_WITH_AS(KittiSequence{dir}, doctest::Contains("poses.txt: line 1 has 11 numbers, expected 12"), IoError);
    put(dir + "/poses.txt", "1 0 0 0 0 1 0 0 0 0 1 x\n");
    CHECK_THROWS_WITH_AS(KittiSequence{dir}, doctest::Contains("'x' is not a finite number"), IoError);
    put(dir + "/poses.txt", "1 0 0 0 0 1 0 0 0 0 1 0\n");
    CHECK_THROWS_WITH_AS(KittiSequence{dir}, doctest::Contains("1 poses"), IoError);  // 2 times, 1 pose
    put(dir + "/calib.txt", "P0: 1 0 0 0 0 1 0 0 0 0 1 0\n");
    CHECK_THROWS_WITH_AS(KittiSequence{dir}, doctest::Contains("calib.txt: no 'Tr'"), IoError);
    put(dir + "/velodyne/000002.bin", std::string(18, '\0'));
    CHECK_THROWS_WITH_AS(read_kitti_scan(dir + "/velodyne/000002.bin"), doctest::Contains("not a multiple of 16"), IoError);
    fs::remove_all(fs::path(dir).parent_path().parent_path());
  }
  TEST_CASE("kitti: real sequence 00 scans, poses and calibration (../shared/data)") {
    const std::string scans = testing::shared_data("overlaptransformer_kitti00_scans/demo/scans");
    const std::string scan1 = testing::shared_data("overlapnet_kitti00_scan/data/scans/000001.bin");
    const std::string poses = testing::shared_data("evo_kitti00_gt_poses/test/data/KITTI_00_gt.txt");
    const std::string calib = testing::shared_data("kitti_calib_seq00/calib.txt");
    if (scans.empty() || scan1.empty() || poses.empty() || calib.empty()) {
      MESSAGE("skipped: KITTI 00 samples in ../shared/data are absent");
      return;
    }
    Tensor<float> s0 = read_kitti_scan(scans + "/000000.bin");
    CHECK(s0.shape() == Shape{124668, 4});
    CHECK(read_kitti_scan(scans + "/000005.bin").dim(0) == 123924);
    CHECK(read_kitti_scan(scans + "/000015.bin").dim(0) == 121023);
    CHECK(read_kitti_scan(scan1).dim(0) == 124605);
    float rmin = 1, rmax = 0;
    for (index_t i = 0; i < s0.dim(0); ++i) rmin = std::min(rmin, s0[i * 4 + 3]), rmax = std::max(rmax, s0[i * 4 + 3]);
    CHECK(rmin >= 0.0f);
    CHECK(rmax <= 1.0f);
    CloudReadOptions o;
    o.max_point_distance = 20;
    const index_t near = read_kitti_scan(scans + "/000000.bin", o).dim(0);
    CHECK(near > 0);
    CHECK(near < s0.dim(0));
    const auto cam = read_kitti_poses(poses);
    CHECK(cam.size() == 4541);
    const auto cal = read_kitti_calib(calib);
    CHECK(cal.count("P0"));
    CHECK(cal.at("P0")(0, 0) == doctest::Approx(718.856));
    const auto lp = kitti_lidar_poses(cam, cal.at("Tr"));
    auto dist = [&](int a, int b) { return (lp[static_cast<std::size_t>(a)].block<3, 1>(0, 3) - lp[static_cast<std::size_t>(b)].block<3, 1>(0, 3)).norm(); };
    // SOURCE.md: 0->1 0.86 m, 0->5 4.30 m, 0->15 12.9 m; the LiDAR frame moves forward along +x.
    CHECK(dist(0, 1) == doctest::Approx(0.86).epsilon(0.02));
    CHECK(dist(0, 5) == doctest::Approx(4.30).epsilon(0.02));
    CHECK(dist(0, 15) == doctest::Approx(12.9).epsilon(0.02));
    CHECK(lp[5](0, 3) > 4.0);
    CHECK(std::abs(lp[5](2, 3)) < 0.5);
    CHECK(read_kitti_times(testing::shared_data("evo_kitti00_gt_poses/test/data/KITTI_00_gt_times.txt")).size() == 4541);
    // A KITTI sequence folder assembled from the real files.
    const std::string dir = (fs::temp_directory_path() / ("mssplace_kitti00_" + std::to_string(::getpid())) / "00").string();
    fs::create_directories(dir + "/velodyne");
    fs::copy_file(calib, dir + "/calib.txt");
    fs::copy_file(poses, dir + "/poses.txt");
    fs::create_symlink(scans + "/000005.bin", dir + "/velodyne/000005.bin");
    KittiSequence seq(dir);
    PlaceSample s = seq.get(5);
    CHECK(s.cloud.shape() == Shape{123924, 3});
    CHECK(s.northing == doctest::Approx(lp[5](0, 3)));
    fs::remove_all(fs::path(dir).parent_path());
  }

  TEST_CASE("bad data: duplicated or unordered times, a singular Tr, overflowing poses") {
    CHECK_THROWS_WITH_AS(parse_kitti_times("0.0\n0.1\n0.1\n", "times.txt"),
                         doctest::Contains("times.txt: line 3: time 0.1 is not after the previous one"), IoError);
    CHECK_THROWS_WITH_AS(parse_kitti_times("0.5\n0.2\n", "times.txt"), doctest::Contains("duplicated or unordered"),
                         IoError);
    CHECK(parse_kitti_times("0\n\n1e-3\n", "t").size() == 2);
    const auto singular = parse_kitti_calib("Tr: 0 0 0 0 0 1 0 0 0 0 1 0\n", "calib.txt");
    CHECK_THROWS_WITH_AS(kitti_lidar_poses({Pose::Identity()}, singular.at("Tr"), "calib.txt"),
                         doctest::Contains("calib.txt: 'Tr' (velodyne -> camera) is not invertible"), IoError);
    const auto rot45 = parse_kitti_calib("Tr: 0.70710678 -0.70710678 0 0 0.70710678 0.70710678 0 0 0 0 1 0\n", "c");
    const auto huge = parse_kitti_poses("1.7e308 1.7e308 0 0 1.7e308 1.7e308 0 0 0 0 1 0\n", "poses.txt");
    CHECK_THROWS_WITH_AS(kitti_lidar_poses(huge, rot45.at("Tr"), "calib.txt"), doctest::Contains("overflows"), IoError);
  }
}
