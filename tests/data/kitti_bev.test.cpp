// KITTI in BEVPlace's layout: the real 06 sequence (skipped when ../shared/data is absent),
// bad layouts in a scratch folder (each a clear IoError naming the file), and the pooling
// input conversion.
#include <doctest/doctest.h>

#include <filesystem>
#include <fstream>
#include <mssplace/data/kitti_bev.hpp>
#include <string>
#include <unistd.h>

#include "support/testing.hpp"

using namespace mssplace;
namespace fs = std::filesystem;

namespace {

struct Scratch {
  fs::path p = fs::temp_directory_path() / ("mssplace_kitti_bev_" + std::to_string(::getpid()));
  Scratch() { fs::create_directories(p); }
  ~Scratch() {
    std::error_code ec;
    fs::remove_all(p, ec);
  }
};

const char* pose_line = "1 0 0 2.5 0 1 0 -1.5 0 0 1 0.25\n";

// <root>/<seq>/imgs/NNNNNN.png x n (w x h x channels) and a pose file with `poses` lines.
void make_sequence(const fs::path& root, const std::string& seq, int n, int poses, int w = 8, int h = 8, int ch = 1) {
  fs::create_directories(root / seq / "imgs");
  for (int i = 0; i < n; ++i) {
    data::Image8 img(w, h, ch);
    img.at(i % h, i % w, 0) = static_cast<std::uint8_t>(10 * (i + 1));
    char name[32];
    std::snprintf(name, sizeof name, "%06d.png", i);
    data::write_png((root / seq / "imgs" / name).string(), img);
  }
  std::ofstream f(root / seq / "pose.txt");
  for (int i = 0; i < poses; ++i) f << pose_line;
}

std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const IoError& e) {
    return e.what();
  }
  return "(no IoError)";
}

}  // namespace

TEST_CASE("kitti_bev: the real sequence 06 (1,101 frames, positions from pose columns 3 and 7)") {
  const std::string root = testing::shared_data("bevplace_kitti_bev/KITTI");
  if (root.empty()) {
    MESSAGE("skipped: ../shared/data/bevplace_kitti_bev/KITTI is absent");
    return;
  }
  const auto seq = data::open_kitti_bev(root, "06");
  CHECK(seq.size() == 1101);
  CHECK(seq.positions()[1].northing == doctest::Approx(1.199166143065510726));
  CHECK(seq.positions()[1].easting == doctest::Approx(1.144884263425056947e-02));
  const auto img = seq.load(1100);
  CHECK(img.width == 151);
  CHECK(img.height == 151);
  CHECK(img.channels == 1);
  index_t nonzero = 0;
  for (auto v : img.pixels) nonzero += v != 0;
  CHECK(nonzero > 0.02 * 151 * 151);  // SOURCE.md: about 7% of the pixels are non-zero
  CHECK(nonzero < 0.2 * 151 * 151);
}

TEST_CASE("kitti_bev: a small valid layout and bad layouts") {
  Scratch s;
  make_sequence(s.p, "ok", 3, 3);
  const auto seq = data::open_kitti_bev(s.p.string(), "ok", {.width = 8, .height = 8});
  CHECK(seq.size() == 3);
  CHECK(seq.positions()[2].northing == 2.5);
  CHECK(seq.positions()[2].easting == -1.5);
  CHECK(seq.load_all().size() == 3);

  CHECK(error_of([&] { data::open_kitti_bev(s.p.string(), "nope"); }).find("no such sequence") != std::string::npos);
  make_sequence(s.p, "short_pose", 3, 2);
  CHECK(error_of([&] { data::open_kitti_bev(s.p.string(), "short_pose"); }).find("3 images but") != std::string::npos);
  make_sequence(s.p, "missing_img", 2, 3);
  CHECK(error_of([&] { data::open_kitti_bev(s.p.string(), "missing_img"); }).find("000002.png: missing image") != std::string::npos);
  make_sequence(s.p, "bad_line", 3, 2);
  { std::ofstream f(s.p / "bad_line" / "pose.txt", std::ios::app); f << "1 2 3\n"; }
  CHECK(error_of([&] { data::open_kitti_bev(s.p.string(), "bad_line"); }).find("line 3 has 3 numbers, expected 12") != std::string::npos);
  fs::create_directories(s.p / "no_pose" / "imgs");
  CHECK(error_of([&] { data::open_kitti_bev(s.p.string(), "no_pose"); }).find("pose.txt: missing pose file") != std::string::npos);
  make_sequence(s.p, "big", 2, 2, 9, 8);
  const auto big = data::open_kitti_bev(s.p.string(), "big", {.width = 8, .height = 8});
  CHECK(error_of([&] { big.load_all(); }).find("image is 9x8 (WxH), expected 8x8") != std::string::npos);
  make_sequence(s.p, "rgb", 2, 2, 8, 8, 3);
  const auto rgb = data::open_kitti_bev(s.p.string(), "rgb", {.width = 8, .height = 8});
  CHECK(error_of([&] { rgb.load(0); }).find("3 channels, expected 1") != std::string::npos);
}

TEST_CASE("kitti_bev: bev_to_tensor averages pool x pool blocks and divides by 255") {
  data::Image8 img(5, 3, 1);
  for (int y = 0; y < 3; ++y)
    for (int x = 0; x < 5; ++x) img.at(y, x) = static_cast<std::uint8_t>(10 * y + x);
  const auto t1 = data::bev_to_tensor(img, 1);
  CHECK(t1.shape() == Shape{1, 3, 5});
  CHECK(t1.at(0, 2, 4) == doctest::Approx(24 / 255.0));
  const auto t2 = data::bev_to_tensor(img, 2);  // partial last row / column dropped
  CHECK(t2.shape() == Shape{1, 1, 2});
  CHECK(t2.at(0, 0, 0) == doctest::Approx((0 + 1 + 10 + 11) / 4.0 / 255.0));
  CHECK(t2.at(0, 0, 1) == doctest::Approx((2 + 3 + 12 + 13) / 4.0 / 255.0));
  CHECK_THROWS_AS(data::bev_to_tensor(img, 4), ValueError);
}
