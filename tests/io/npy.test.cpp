#include <doctest/doctest.h>

#include <filesystem>
#include <mssplace/io/npy.hpp>

#include "support/testing.hpp"

using namespace mssplace;

namespace {
std::string npy(const char* name) { return std::string(MSSPLACE_GOLDEN_DIR) + "/npy/" + name; }
}  // namespace

TEST_SUITE("io") {
  TEST_CASE("npy: files written by numpy (v1 and v2 headers, dtypes, shapes)") {
    auto a = io::load_npy(npy("f4_vec.npy"));
    CHECK(a.dtype == io::DType::F32);
    CHECK(a.shape == Shape{5});
    CHECK(a.values<float>() == std::vector<float>{0, 0.25f, 0.5f, 0.75f, 1.0f});
    auto b = io::load_npy(npy("f8_row.npy"));
    CHECK(b.dtype == io::DType::F64);
    CHECK(b.shape == Shape{1, 3});
    CHECK(b.values<double>() == std::vector<double>{1.5, -2.25, 3.0});
    auto c = io::load_npy(npy("i8_mat.npy"));
    CHECK(c.shape == Shape{2, 3});
    CHECK(c.values<std::int64_t>() == std::vector<std::int64_t>{0, 1, 2, 3, 4, 5});
    auto s = io::load_npy(npy("u1_scalar.npy"));
    CHECK(s.shape.rank() == 0);
    CHECK(s.values<int>() == std::vector<int>{7});
    auto e = io::load_npy(npy("f4_empty.npy"));
    CHECK(e.shape == Shape{0, 4});
    auto v2 = io::load_npy(npy("v2_f4.npy"));
    CHECK(v2.shape == Shape{1, 4, 1});
    CHECK(v2.values<float>() == std::vector<float>{0, 1, 2, 3});
  }
  TEST_CASE("npy: clear errors") {
    CHECK_THROWS_WITH_AS(io::load_npy(npy("big_endian.npy")), doctest::Contains("big-endian"), IoError);
    CHECK_THROWS_WITH_AS(io::load_npy(npy("fortran.npy")), doctest::Contains("Fortran order"), IoError);
    CHECK_THROWS_WITH_AS(io::load_npy(npy("c8.npy")), doctest::Contains("unsupported .npy dtype"), IoError);
    CHECK_THROWS_AS(io::load_npy(npy("missing.npy")), IoError);
    const std::string good = io::read_file(npy("f4_vec.npy"));
    CHECK_THROWS_WITH_AS(io::parse_npy(good.substr(0, good.size() - 3), "t.npy"), doctest::Contains("t.npy"), IoError);
    CHECK_THROWS_WITH_AS(io::parse_npy("not numpy at all", "x.npy"), doctest::Contains("magic"), IoError);
    CHECK_THROWS_AS(io::parse_npy(good.substr(0, 12), "t.npy"), IoError);
    std::string bad_ver = good;
    bad_ver[6] = 9;
    CHECK_THROWS_WITH_AS(io::parse_npy(bad_ver, "t.npy"), doctest::Contains("version"), IoError);
  }
  TEST_CASE("npy: write / read round trip (numpy-compatible header)") {
    const auto dir = std::filesystem::temp_directory_path() / ("mssplace_npy_" + std::to_string(::getpid()));
    std::filesystem::create_directories(dir);
    auto t = testing::random_tensor_f({3, 4}, 5);
    const std::string p = (dir / "x.npy").string();
    io::save_npy(p, t);
    const std::string bytes = io::read_file(p);
    CHECK((bytes.find('\n') + 1) % 64 == 0);  // data aligned like numpy's writer
    auto r = io::load_npy(p);
    CHECK(r.shape == Shape{3, 4});
    CHECK(r.values<float>() == t.to_vector());
    auto v = Tensor<double>::from({2}, {1.0, 2.0});
    io::save_npy(p, v);
    CHECK(io::load_npy(p).shape == Shape{2});
    std::filesystem::remove_all(dir);
  }
}
