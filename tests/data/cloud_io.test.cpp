#include <doctest/doctest.h>

#include <cmath>
#include <mssplace/data/cloud_io.hpp>

#include "support/testing.hpp"

using namespace mssplace;
using namespace mssplace::data;

TEST_SUITE("data") {
  TEST_CASE("cloud_io: float64 x,y,z round trip (Oxford) and float32 (NCLT, KITTI)") {
    std::vector<double> xyz{0.5, -0.25, 1.0, -1.0, 0.125, 0.0};
    Tensor<float> t = decode_cloud(encode_cloud_f64(xyz), "m.bin", CloudFormat::f64_xyz);
    CHECK(t.shape() == Shape{2, 3});
    for (int i = 0; i < 6; ++i) CHECK(t[i] == static_cast<float>(xyz[static_cast<std::size_t>(i)]));
    std::vector<float> v4{1, 2, 3, 0.5f, 4, 5, 6, 0.25f};
    Tensor<float> k = decode_cloud(encode_cloud_f32(v4), "k.bin", CloudFormat::f32_xyzr);
    CHECK(k.shape() == Shape{2, 4});
    CHECK(k.at(1, 3) == 0.25f);
    Tensor<float> n = decode_cloud(encode_cloud_f32({1, 2, 3, 4, 5, 6}), "n.bin", CloudFormat::f32_xyz);
    CHECK(n.shape() == Shape{2, 3});
  }
  TEST_CASE("cloud_io: range filter keeps norm < max distance") {
    std::vector<float> v{1, 0, 0, 60, 80, 0, 99.9f, 0, 0, 0, 100, 0};
    CloudReadOptions o;
    o.max_point_distance = 100;
    Tensor<float> t = decode_cloud(encode_cloud_f32(v), "n.bin", CloudFormat::f32_xyz, o);
    CHECK(t.dim(0) == 2);  // (60, 80, 0) has norm 100 exactly: dropped
    CHECK(t.at(1, 0) == 99.9f);
  }
  TEST_CASE("cloud_io: bad files name the path and the problem") {
    auto err = [](const std::string& bytes, CloudFormat f, CloudReadOptions o = {}) {
      try {
        decode_cloud(bytes, "/data/x.bin", f, o);
      } catch (const IoError& e) {
        return std::string(e.what());
      }
      return std::string("no error");
    };
    CHECK(err(std::string(25, '\0'), CloudFormat::f64_xyz).find("/data/x.bin: size 25 bytes is not a multiple of 24") != std::string::npos);
    CHECK(err(std::string(20, '\0'), CloudFormat::f32_xyzr).find("not a multiple of 16") != std::string::npos);
    CHECK(err("", CloudFormat::f32_xyz).find("/data/x.bin: empty") != std::string::npos);
    CHECK(err(encode_cloud_f64({0, std::nan(""), 0}), CloudFormat::f64_xyz).find("point 0 has a non-finite value") != std::string::npos);
    CHECK(err(encode_cloud_f32({0, 0, INFINITY}), CloudFormat::f32_xyz).find("non-finite") != std::string::npos);
    CloudReadOptions o;
    o.expected_points = 4096;
    CHECK(err(encode_cloud_f64({0, 0, 0}), CloudFormat::f64_xyz, o).find("1 points, expected 4096") != std::string::npos);
  }

  TEST_CASE("bad data: a cloud the range filter leaves empty, an empty file, NaN/Inf: errors naming the file") {
    CloudReadOptions o;
    o.max_point_distance = 10;
    const std::string far = encode_cloud_f32({100, 0, 0, 0, 200, 0});
    CHECK_THROWS_WITH_AS(decode_cloud(far, "far.bin", CloudFormat::f32_xyz, o),
                         doctest::Contains("far.bin: none of its 2 points lies within max_point_distance 10"), IoError);
    CHECK_THROWS_WITH_AS(decode_cloud("", "e.bin", CloudFormat::f32_xyz), doctest::Contains("e.bin: empty point-cloud file"),
                         IoError);
    const std::string inf = encode_cloud_f32({0, 0, 0, 1, 0, 0, 0, INFINITY});
    CHECK_THROWS_WITH_AS(decode_cloud(inf, "i.bin", CloudFormat::f32_xyzr),
                         doctest::Contains("i.bin: point 1 has a non-finite value (NaN/Inf) in field 3"), IoError);
  }
}
