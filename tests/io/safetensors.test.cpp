#include <doctest/doctest.h>

#include <cstdio>
#include <filesystem>
#include <mssplace/io/npy.hpp>
#include <mssplace/io/safetensors.hpp>
#include <string>

#include "support/testing.hpp"

using namespace mssplace;
using io::SafeTensors;

namespace {
// A file from a raw JSON header and a data section (header length written as given or computed).
constexpr std::uint64_t computed = ~std::uint64_t{0};
std::string make_file(const std::string& header, const std::string& data, std::uint64_t len = computed) {
  const std::uint64_t n = len == computed ? header.size() : len;
  std::string out(8, '\0');
  for (int i = 0; i < 8; ++i) out[static_cast<std::size_t>(i)] = static_cast<char>((n >> (8 * i)) & 0xff);
  return out + header + data;
}
std::string parse_error(const std::string& file) {
  try {
    SafeTensors::parse(file, "bad.safetensors");
  } catch (const IoError& e) {
    return e.what();
  }
  return "";
}
bool has(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }
}  // namespace

TEST_SUITE("io") {
  TEST_CASE("safetensors round trip keeps dtype, shape, values and metadata") {
    SafeTensors st;
    st.put("a.weight", Tensor<float>::from({2, 3}, {1, -2, 3.5f, 4, 5, 6}));
    st.put("b", Tensor<double>::from({1}, {3.25}));
    st.put<std::int64_t>("nbt", Shape{}, {7});
    st.put<std::int32_t>("coords", Shape{2, 2}, {1, -2, 3, 4});
    st.put("empty", Tensor<float>(Shape{0, 4}));
    st.metadata["format"] = "pt";
    const auto path = (std::filesystem::temp_directory_path() / "mssplace_st_roundtrip.safetensors").string();
    st.save(path);
    auto back = SafeTensors::load(path);
    std::remove(path.c_str());
    CHECK(back.tensors.size() == 5);
    CHECK(back.metadata.at("format") == "pt");
    CHECK(back.at("a.weight").dtype == io::DType::F32);
    CHECK(back.at("a.weight").shape == Shape{2, 3});
    CHECK(back.get<float>("a.weight").to_vector() == std::vector<float>{1, -2, 3.5f, 4, 5, 6});
    CHECK(back.at("b").dtype == io::DType::F64);
    CHECK(back.get<double>("b")[0] == 3.25);
    CHECK(back.at("nbt").dtype == io::DType::I64);
    CHECK(back.at("nbt").shape.rank() == 0);
    CHECK(back.get<std::int64_t>("nbt")[0] == 7);
    CHECK(back.get_exact<std::int32_t>("coords", io::DType::I32).to_vector() == std::vector<std::int32_t>{1, -2, 3, 4});
    CHECK_THROWS_AS(back.get_exact<float>("coords", io::DType::F32), IoError);
    CHECK(back.at("empty").shape == Shape{0, 4});
    CHECK_THROWS_AS(back.at("nope"), IoError);
    // the serialisation is stable (sorted keys, aligned data)
    CHECK(back.serialize() == st.serialize());
  }

  TEST_CASE("the python writer (tools/golden/st.py) and the C++ reader agree") {
    // Any golden file written by st.py must parse; the image-branch golden is one.
    const auto path = std::string(MSSPLACE_GOLDEN_DIR) + "/image_branch.safetensors";
    if (!std::filesystem::exists(path)) {
      MESSAGE("tests/golden/image_branch.safetensors absent; skipped");
      return;
    }
    auto st = SafeTensors::load(path);
    CHECK(st.at("image_b2_cam2.final_descriptor").dtype == io::DType::F32);
    CHECK(st.at("image_b2_cam2.final_descriptor").shape == Shape{2, 256});
    CHECK(st.at("image_b2_cam2.final_descriptor_f64").dtype == io::DType::F64);
    CHECK(st.metadata.at("image_params") == "2848577");
  }

  TEST_CASE("malformed safetensors are rejected with a clear error") {
    const std::string good_h = R"({"x":{"dtype":"F32","shape":[2],"data_offsets":[0,8]}})";
    const std::string data8(8, '\0');
    CHECK(parse_error(make_file(good_h, data8)).empty());

    // shorter than the 8-byte length
    CHECK(has(parse_error("abc"), "shorter than the 8-byte header length"));
    // header length beyond the end of the file
    {
      auto msg = parse_error(make_file(good_h, data8, 1 << 20));
      CHECK(has(msg, "bad.safetensors"));
      CHECK(has(msg, "runs beyond the end of the file"));
      CHECK(has(parse_error(make_file(good_h, data8, computed - 1)), "beyond the end"));
    }
    // non-JSON header
    CHECK(has(parse_error(make_file("{not json", data8)), "not valid JSON"));
    CHECK(has(parse_error(make_file("[1,2]", "")), "not a JSON object"));
    // unknown dtype (names the key)
    {
      auto msg = parse_error(make_file(R"({"x":{"dtype":"F16","shape":[4],"data_offsets":[0,8]}})", data8));
      CHECK(has(msg, "unknown dtype"));
      CHECK(has(msg, "'x'"));
    }
    // offsets outside the data section
    CHECK(has(parse_error(make_file(R"({"x":{"dtype":"F32","shape":[4],"data_offsets":[0,16]}})", data8)),
              "outside the data section"));
    CHECK(has(parse_error(make_file(R"({"x":{"dtype":"F32","shape":[2],"data_offsets":[8,0]}})", data8)),
              "outside the data section"));
    CHECK(has(parse_error(make_file(R"({"x":{"dtype":"F32","shape":[2],"data_offsets":[-1,8]}})", data8)),
              "invalid data_offsets"));
    // byte count disagrees with the shape
    CHECK(has(parse_error(make_file(R"({"x":{"dtype":"F32","shape":[3],"data_offsets":[0,8]}})", data8)),
              "needs 12"));
    // overlapping tensors
    CHECK(has(parse_error(make_file(R"({"x":{"dtype":"F32","shape":[2],"data_offsets":[0,8]},)"
                                    R"("y":{"dtype":"F32","shape":[1],"data_offsets":[4,8]}})",
                                    data8)),
              "overlap"));
    // a hole and trailing bytes
    CHECK(has(parse_error(make_file(R"({"x":{"dtype":"F32","shape":[1],"data_offsets":[4,8]}})", data8)), "hole"));
    CHECK(has(parse_error(make_file(R"({"x":{"dtype":"F32","shape":[1],"data_offsets":[0,4]}})", data8)),
              "trailing bytes"));
    // missing fields, bad shapes, bad metadata
    CHECK(has(parse_error(make_file(R"({"x":{"dtype":"F32","shape":[2]}})", data8)), "needs dtype, shape"));
    CHECK(has(parse_error(make_file(R"({"x":{"dtype":"F32","shape":[-2],"data_offsets":[0,8]}})", data8)),
              "invalid shape"));
    CHECK(has(parse_error(make_file(R"({"x":{"dtype":"F32","shape":"2","data_offsets":[0,8]}})", data8)),
              "invalid shape"));
    CHECK(has(parse_error(make_file(R"({"__metadata__":{"a":1}})", "")), "not a string"));
    // missing file
    CHECK_THROWS_AS(SafeTensors::load("/nonexistent/dir/file.safetensors"), IoError);
  }

  TEST_CASE("limits: a 100-byte file cannot ask for gigabytes (header length, shape, npy shape)") {
    auto file = [](std::uint64_t n, const std::string& header, std::size_t data) {
      std::string f(8, '\0');
      for (int i = 0; i < 8; ++i) f[static_cast<std::size_t>(i)] = static_cast<char>((n >> (8 * i)) & 0xff);
      return f + header + std::string(data, '\0');
    };
    const std::string big_len = file(std::uint64_t{1} << 40, "{}", 90);
    CHECK_THROWS_WITH_AS(io::SafeTensors::parse(big_len, "a.st"),
                         doctest::Contains("a.st: header length 1099511627776 runs beyond the end of the file (100 bytes)"),
                         IoError);
    const std::string h = R"({"w":{"dtype":"F32","shape":[1048576,1048576],"data_offsets":[0,4]}})";
    CHECK_THROWS_WITH_AS(io::SafeTensors::parse(file(h.size(), h, 4), "b.st"),
                         doctest::Contains("b.st: tensor 'w' holds 4 bytes but shape [1048576, 1048576] of F32 needs"),
                         IoError);
    const std::string h2 = R"({"w":{"dtype":"F64","shape":[1099511627776,1099511627776],"data_offsets":[0,0]}})";
    CHECK_THROWS_WITH_AS(io::SafeTensors::parse(file(h2.size(), h2, 0), "c.st"), doctest::Contains("shape is too large"),
                         IoError);
    CHECK(io::max_safetensors_header == 100000000u);
    std::string npy("\x93NUMPY\x01\x00", 8);
    std::string dict = "{'descr': '<f4', 'fortran_order': False, 'shape': (100000, 100000), }";
    npy += static_cast<char>(dict.size() & 0xff);
    npy += static_cast<char>(dict.size() >> 8);
    npy += dict + std::string(16, '\0');
    CHECK_THROWS_WITH_AS(io::parse_npy(npy, "d.npy"), doctest::Contains("d.npy: .npy data holds 16 bytes but shape"),
                         IoError);
  }
}
