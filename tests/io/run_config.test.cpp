#include <doctest/doctest.h>

#include <cstdio>
#include <filesystem>
#include <mssplace/io/run_config.hpp>
#include <string>

#include "support/testing.hpp"

using namespace mssplace;
using io::RunConfig;

namespace {
bool has(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }
// The IoError message of parsing `text` as a configuration of file W.safetensors ("" when it parses).
std::string parse_error(const std::string& text) {
  try {
    RunConfig::parse(text, "W.safetensors");
  } catch (const IoError& e) {
    return e.what();
  }
  return "";
}
RunConfig full() {
  RunConfig c;
  c.modality = "late-fusion";
  c.cameras = {"stereo_centre", "mono_left"};
  c.voxel = 0.02;
  c.image = io::ImageConfig{160, 320, {0.485, 0.456, 0.406}, {0.229, 0.224, 0.225}};
  c.bev = {{"voxel", 0.4}, {"cell", 0.4}, {"range", 30.0}};
  c.fusion_scales = {1.25, 0.5};
  c.dataset = "kitti-bev";
  c.protocol = "bevplace";
  c.extra = {{"preset", "tiny"}};
  return c;
}
}  // namespace

TEST_SUITE("io") {
  TEST_CASE("mssplace::version is the CMake project version") {
    CHECK(std::string(mssplace::version) == MSSPLACE_PROJECT_VERSION);
    CHECK(RunConfig{}.version == MSSPLACE_PROJECT_VERSION);
  }

  TEST_CASE("run configuration round trip through a safetensors file keeps every field") {
    const RunConfig c = full();
    io::SafeTensors st;
    st.put("w", Tensor<float>::from({2}, {1, 2}));
    c.write(st);
    const auto path = (std::filesystem::temp_directory_path() / "mssplace_run_config.safetensors").string();
    st.save(path);
    const auto back_st = io::SafeTensors::load(path);
    std::remove(path.c_str());
    const auto back = RunConfig::read(back_st);
    REQUIRE(back.has_value());
    CHECK(back->modality == "late-fusion");
    CHECK(back->cameras == c.cameras);
    CHECK(*back->voxel == 0.02);
    CHECK(*back->image == *c.image);
    CHECK(back->bev == c.bev);
    CHECK(back->fusion_scales == c.fusion_scales);
    CHECK(back->dataset == "kitti-bev");
    CHECK(back->protocol == "bevplace");
    CHECK(back->version == mssplace::version);
    CHECK(back->extra == c.extra);
    CHECK(back->source == path);
    CHECK(back->to_json().dump() == c.to_json().dump());
  }

  TEST_CASE("run configuration: absent keys stay unrecorded and weights without one give nullopt") {
    io::SafeTensors st;
    CHECK_FALSE(RunConfig::read(st).has_value());
    const auto c = RunConfig::parse(R"({"modality": "image"})", "W.safetensors");
    CHECK(c.cameras.empty());
    CHECK_FALSE(c.voxel.has_value());
    CHECK_FALSE(c.image.has_value());
    CHECK(c.bev.is_null());
    CHECK(c.fusion_scales.empty());
    CHECK(c.version == "unknown");
    // the written form leaves unrecorded keys out
    RunConfig m;
    m.modality = "lidar";
    CHECK(m.to_json().dump() == std::string(R"({"modality":"lidar","version":")") + mssplace::version + "\"}");
  }

  TEST_CASE("run configuration: bad keys and values are IoErrors naming the file and the key") {
    auto e = parse_error(R"({"modality": "lidar", "voxle": 0.01})");
    CHECK(has(e, "W.safetensors"));
    CHECK(has(e, "'voxle' is unknown"));
    e = parse_error(R"({"voxel": 0.01})");
    CHECK(has(e, "'modality' is missing"));
    e = parse_error(R"({"modality": "radar"})");
    CHECK(has(e, "'modality' is 'radar'"));
    CHECK(has(e, "bev"));
    e = parse_error(R"({"modality": "lidar", "voxel": "0.01"})");
    CHECK(has(e, "'voxel' must be a number"));
    e = parse_error(R"({"modality": "lidar", "voxel": -1})");
    CHECK(has(e, "'voxel' must be a positive number"));
    e = parse_error(R"({"modality": "image", "cameras": "stereo_centre"})");
    CHECK(has(e, "'cameras' must be an array"));
    e = parse_error(R"({"modality": "image", "cameras": [3]})");
    CHECK(has(e, "'cameras' holds 3"));
    e = parse_error(R"({"modality": "image", "image": {"height": 10, "width": 10.5, "mean": [0], "std": [1]}})");
    CHECK(has(e, "'image.width' must be an integer"));
    e = parse_error(R"({"modality": "image", "image": {"height": 10, "width": 10, "mean": [0, 0], "std": [1, 1]}})");
    CHECK(has(e, "one value per channel"));
    e = parse_error(R"({"modality": "image", "image": {"height": 10, "width": 10, "mean": [0], "std": [0]}})");
    CHECK(has(e, "'image.std' must hold positive numbers"));
    e = parse_error(R"({"modality": "image", "image": {"height": 10, "width": 10, "mean": [0], "std": [1], "dpi": 3}})");
    CHECK(has(e, "'image.dpi' is unknown"));
    e = parse_error(R"({"modality": "late-fusion", "fusion_scales": [1, "x"]})");
    CHECK(has(e, "'fusion_scales' must be a number"));
    e = parse_error(R"({"modality": "late-fusion", "fusion_scales": [1, 0]})");
    CHECK(has(e, "'fusion_scales' must hold positive numbers"));
    e = parse_error(R"({"modality": "bev", "bev": [1]})");
    CHECK(has(e, "'bev' must be an object"));
    e = parse_error(R"({"modality": "bev", "dataset": "kitty"})");
    CHECK(has(e, "'dataset' is 'kitty'"));
    e = parse_error(R"({"modality": "bev", "extra": 3})");
    CHECK(has(e, "'extra' must be an object"));
    e = parse_error(R"({"modality": "bev", "version": 1})");
    CHECK(has(e, "'version' must be a non-empty string"));
    e = parse_error(R"(["modality"])");
    CHECK(has(e, "is not a JSON object"));
    e = parse_error(R"({"modality": )");
    CHECK(has(e, "W.safetensors: mssplace.config is not valid JSON"));
    // the same rules for a configuration built in code
    RunConfig c;
    c.modality = "lidar";
    c.voxel = 0.0;
    CHECK_THROWS_AS(c.write(*std::make_unique<io::SafeTensors>()), IoError);
    // and a file whose metadata holds a malformed configuration names that file
    io::SafeTensors st;
    st.source = "bad.safetensors";
    st.metadata[RunConfig::metadata_key] = R"({"modality": "lidar", "voxel": null})";
    try {
      RunConfig::read(st);
      FAIL("no error");
    } catch (const IoError& err) {
      CHECK(has(err.what(), "bad.safetensors: mssplace.config key 'voxel' must be a number"));
    }
  }

  TEST_CASE("reconcile: a flag agreeing with the checkpoint or filling a gap is used and a contradiction is refused") {
    RunConfig c = full();
    c.source = "W.safetensors";
    CHECK(c.reconcile<double>("--voxel", std::nullopt, c.voxel, "voxel", 0.01) == 0.02);
    CHECK(c.reconcile<double>("--voxel", 0.02, c.voxel, "voxel", 0.01) == 0.02);
    CHECK(c.reconcile<double>("--voxel", 0.02 + 1e-12, c.voxel, "voxel", 0.01) == doctest::Approx(0.02));
    CHECK(c.reconcile<double>("--voxel", 0.05, std::nullopt, "voxel", 0.01) == 0.05);
    CHECK(c.reconcile<double>("--voxel", std::nullopt, std::nullopt, "voxel", 0.01) == 0.01);
    try {
      c.reconcile<double>("--voxel", 0.01, c.voxel, "voxel", 0.01);
      FAIL("no error");
    } catch (const ValueError& e) {
      CHECK(has(e.what(), "--voxel 0.01 contradicts the checkpoint's voxel 0.02 (W.safetensors)"));
    }
    using Cams = std::vector<std::string>;
    const std::optional<Cams> rec = c.cameras;
    CHECK(c.reconcile<Cams>("--cameras", Cams{"stereo_centre", "mono_left"}, rec, "cameras", {}) == c.cameras);
    try {
      c.reconcile<Cams>("--cameras", Cams{"stereo_centre"}, rec, "cameras", {});
      FAIL("no error");
    } catch (const ValueError& e) {
      CHECK(has(e.what(), "--cameras stereo_centre contradicts the checkpoint's cameras stereo_centre,mono_left"));
    }
    try {
      c.reconcile<std::string>("--modality", std::string("lidar"), c.modality, "modality", "");
      FAIL("no error");
    } catch (const ValueError& e) {
      CHECK(has(e.what(), "--modality lidar contradicts the checkpoint's modality late-fusion (W.safetensors)"));
    }
  }
}
