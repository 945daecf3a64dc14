#include <doctest/doctest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <mssplace/data/bev_raster.hpp>
#include <mssplace/data/cloud_io.hpp>
#include <mssplace/data/image_io.hpp>
#include <string>

#include "support/testing.hpp"

using namespace mssplace;
using data::BevRasterOptions;

namespace {

struct Agreement {
  double equal = 0, occupancy = 0;  ///< fraction of pixels equal; agreeing on zero vs non-zero
  int max_abs_diff = 0;
};

Agreement compare(const data::Image8& a, const data::Image8& b) {
  REQUIRE(a.width == b.width);
  REQUIRE(a.height == b.height);
  REQUIRE(a.channels == b.channels);
  Agreement r;
  for (std::size_t i = 0; i < a.pixels.size(); ++i) {
    r.equal += a.pixels[i] == b.pixels[i];
    r.occupancy += (a.pixels[i] > 0) == (b.pixels[i] > 0);
    r.max_abs_diff = std::max(r.max_abs_diff, std::abs(int(a.pixels[i]) - int(b.pixels[i])));
  }
  r.equal /= double(a.pixels.size());
  r.occupancy /= double(a.pixels.size());
  return r;
}

/// A cloud from (x, y, z) triples.
Tensor<float> cloud(const std::vector<float>& xyz) {
  return Tensor<float>::from({static_cast<index_t>(xyz.size() / 3), 3}, std::vector<float>(xyz));
}

}  // namespace

TEST_SUITE("data") {
  TEST_CASE("rasterise_bev against BEVPlace's published KITTI 00 images (frames 0, 5, 15)") {
    const std::string scans = testing::shared_data("overlaptransformer_kitti00_scans/demo/scans");
    const std::string images = testing::shared_data("bevplace_kitti00_bev_samples");
    if (scans.empty() || images.empty()) {
      MESSAGE("SKIPPED: ../shared/data/overlaptransformer_kitti00_scans or bevplace_kitti00_bev_samples absent");
      return;
    }
    // the published script's own choices (zero singletons, floor, no ground cut), for the record
    BevRasterOptions script;
    script.drop_singletons = true;
    script.index = data::CellIndex::floor;
    script.min_z = -std::numeric_limits<double>::infinity();
    for (const std::string f : {"000000", "000005", "000015"}) {
      CAPTURE(f);
      const auto pts = data::read_cloud(scans + "/" + f + ".bin", data::CloudFormat::f32_xyzr);
      const auto want = data::read_image(images + "/" + f + ".png", {1, 151, 151});
      const auto got = data::rasterise_bev(pts);
      REQUIRE(got.width == 151);
      REQUIRE(got.channels == 1);
      const auto a = compare(got, want);
      const auto s = compare(data::rasterise_bev(pts, script), want);
      MESSAGE(f << ": defaults equal " << a.equal << ", occupancy " << a.occupancy << ", max |diff| "
                << a.max_abs_diff << "; script's choices equal " << s.equal << ", occupancy " << s.occupancy);
      CHECK(a.equal >= 0.955);
      CHECK(a.occupancy >= 0.99);
      CHECK(a.equal > s.equal);
    }
  }

  TEST_CASE("rasterise_bev: counts per cell, the cap, the value scale and the orientation") {
    BevRasterOptions o;
    o.voxel = 0;  // no down-sampling: every point counts
    o.min_z = -100;
    std::vector<float> xyz;
    for (int k = 0; k < 12; ++k) xyz.insert(xyz.end(), {10.1f, 0.1f, 0.01f * k});  // 12 points: capped at 10
    for (int k = 0; k < 5; ++k) xyz.insert(xyz.end(), {0.1f, 5.1f, 0.0f});          // 5 points, left (+y)
    xyz.insert(xyz.end(), {-0.3f, -0.3f, 0.0f});                                     // truncation: cell (0, 0)
    const auto img = data::rasterise_bev(cloud(xyz), o);
    REQUIRE(img.width == 151);
    const int h = 75;
    CHECK(img.at(h - 25, h) == 255);      // x = 10.1 m forward: 25 rows up from the centre
    CHECK(img.at(h, h - 12) == 128);      // y = 5.1 m left: 12 columns left; 5 / 10 * 255 = 127.5 -> 128 (ties to even)
    CHECK(img.at(h, h) == 26);            // one point: 25.5 -> 26
    int nonzero = 0;
    for (auto p : img.pixels) nonzero += p > 0;
    CHECK(nonzero == 3);
    o.index = data::CellIndex::floor;
    CHECK(data::rasterise_bev(cloud(xyz), o).at(h + 1, h + 1) == 26);  // floor(-0.75) = -1
    o.drop_singletons = true;
    CHECK(data::rasterise_bev(cloud(xyz), o).at(h + 1, h + 1) == 0);
    // voxel down-sampling: the 12 points lie in one 0.4 m voxel, so the cell counts 1
    BevRasterOptions v;
    v.min_z = -100;
    const auto dv = data::rasterise_bev(cloud(xyz), v);
    CHECK(dv.at(h - 25, h) == 255);  // each of the three cells holds one voxel: all at the maximum
    // min_z drops low points; the crop drops far ones; nothing left gives zeros
    BevRasterOptions g;
    CHECK(data::rasterise_bev(cloud({5, 5, -1.7f, 30, 0, 0}), g).pixels == std::vector<std::uint8_t>(151 * 151, 0));
    // [N, 4] clouds (KITTI x, y, z, reflectance) are accepted; the reflectance is ignored
    const auto four = Tensor<float>::from({1, 4}, {1, 1, 0, 0.5f});
    CHECK(data::rasterise_bev(four, v).at(h - 2, h - 2) == 255);
    // the image side follows range / cell
    BevRasterOptions wide;
    wide.range = 40;
    CHECK(data::rasterise_bev(four, wide).width == 201);
  }

  TEST_CASE("BEV rasteriser options round trip through JSON (a checkpoint's configuration) and bad ones name the key") {
    BevRasterOptions o;
    o.anchor = data::VoxelAnchor::origin;
    o.index = data::CellIndex::floor;
    o.range = 40;
    o.drop_singletons = true;
    const auto back = data::bev_options_from_json(data::bev_options_to_json(o), "W.safetensors");
    CHECK(data::bev_options_to_json(back) == data::bev_options_to_json(o));
    CHECK(back.min_z == -1.2);
    BevRasterOptions all;
    all.min_z = -std::numeric_limits<double>::infinity();
    CHECK(std::isinf(data::bev_options_from_json(data::bev_options_to_json(all), "W").min_z));
    auto err = [](const nlohmann::json& j) {
      try {
        data::bev_options_from_json(j, "W.safetensors");
      } catch (const IoError& e) {
        return std::string(e.what());
      }
      return std::string();
    };
    CHECK(err({{"cel", 0.4}}).find("W.safetensors: BEV rasteriser option 'cel' is unknown") != std::string::npos);
    CHECK(err({{"cell", "0.4"}}).find("'cell' must be a number") != std::string::npos);
    CHECK(err({{"index", "round"}}).find("'index' must be \"truncate\" or \"floor\"") != std::string::npos);
    CHECK(err({{"max_count", 2.5}}).find("'max_count' must be an integer") != std::string::npos);
    CHECK(err({{"cell", -1}}).find("W.safetensors: BevRasterOptions: crop") != std::string::npos);
    CHECK(err(nlohmann::json::array()).find("not a JSON object") != std::string::npos);
  }

  TEST_CASE("rasterise_bev: bad input gives clear errors") {
    auto msg = [](auto&& f) {
      try {
        f();
      } catch (const Error& e) {
        return std::string(e.what());
      }
      return std::string();
    };
    CHECK(msg([] { data::rasterise_bev(Tensor<float>(Shape{0, 4})); }).find("the cloud is empty") != std::string::npos);
    CHECK(msg([] { data::rasterise_bev(Tensor<float>::from({2, 3}, {1, 2, 3, 4, NAN, 6})); })
              .find("point 1 is not finite") != std::string::npos);
    CHECK(msg([] { data::rasterise_bev(Tensor<float>(Shape{5, 2})); }).find("expected [N, 3] or [N, 4]") !=
          std::string::npos);
    BevRasterOptions o;
    o.cell = 0;
    CHECK(msg([&] { data::rasterise_bev(cloud({1, 1, 1}), o); }).find("must be positive") != std::string::npos);
    o = {};
    o.max_count = 30;
    CHECK(msg([&] { data::rasterise_bev(cloud({1, 1, 1}), o); }).find("max_count") != std::string::npos);
    o = {};
    o.voxel = NAN;
    CHECK_THROWS_AS(data::rasterise_bev(cloud({1, 1, 1}), o), ValueError);
  }

  TEST_CASE("rasterise_scans: files in order, each as rasterise_bev of its cloud, and a bad file is named") {
    namespace fs = std::filesystem;
    const fs::path dir = fs::temp_directory_path() / "mssplace_rasterise_scans";
    fs::remove_all(dir);
    fs::create_directories(dir);
    auto write = [&](const std::string& name, const std::vector<float>& v) {
      std::ofstream(dir / name, std::ios::binary).write(reinterpret_cast<const char*>(v.data()),
                                                        static_cast<std::streamsize>(v.size() * sizeof(float)));
      return (dir / name).string();
    };
    // three NCLT-format (x, y, z float32) clouds with different occupancy
    std::vector<std::string> files;
    std::vector<std::vector<float>> clouds;
    for (int k = 0; k < 3; ++k) {
      std::vector<float> v;
      for (int i = 0; i < 40 + 10 * k; ++i) v.insert(v.end(), {0.9f * float(i % 13) - 5, 1.3f * float(i % 7 + k) - 4, 0.5f});
      clouds.push_back(v);
      files.push_back(write("c" + std::to_string(k) + ".bin", v));
    }
    const auto got = data::rasterise_scans(files, data::CloudFormat::f32_xyz);
    REQUIRE(got.size() == 3);
    for (std::size_t k = 0; k < 3; ++k) {
      CAPTURE(k);
      const auto want = data::rasterise_bev(cloud(clouds[k]));
      CHECK(got[k].pixels == want.pixels);
    }
    CHECK(got[0].pixels != got[2].pixels);
    // a truncated file (not a whole number of records) and, after it, a missing one: the first is reported
    std::vector<float> bad = clouds[1];
    bad.pop_back();
    files[1] = write("truncated.bin", bad);
    files[2] = (dir / "missing.bin").string();
    try {
      data::rasterise_scans(files, data::CloudFormat::f32_xyz);
      FAIL("no error");
    } catch (const IoError& e) {
      const std::string m = e.what();
      CHECK_MESSAGE(m.find("truncated.bin") != std::string::npos, m);
      CHECK_MESSAGE(m.find("not a multiple") != std::string::npos, m);
    }
    // what rasterise_bev would refuse (a non-finite point, no points) the reader refuses first, naming the file
    std::vector<float> with_nan = clouds[0];
    with_nan[4] = NAN;
    files = {write("ok.bin", clouds[0]), write("nan.bin", with_nan)};
    CHECK_THROWS_WITH_AS(data::rasterise_scans(files, data::CloudFormat::f32_xyz),
                         doctest::Contains("nan.bin: point 1 has a non-finite value"), IoError);
    files = {write("empty.bin", {})};
    CHECK_THROWS_WITH_AS(data::rasterise_scans(files, data::CloudFormat::f32_xyz),
                         doctest::Contains("empty.bin: empty point-cloud file"), IoError);
    fs::remove_all(dir);
  }
}
