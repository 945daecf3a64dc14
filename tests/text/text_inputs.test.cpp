#include <doctest/doctest.h>

#include <filesystem>
#include <mssplace/io/npy.hpp>
#include <mssplace/text/text_inputs.hpp>

#include "support/testing.hpp"

using namespace mssplace;
using namespace mssplace::text;

TEST_SUITE("text") {
  TEST_CASE("precomputed text embeddings from .npy, .safetensors and .bin") {
    const std::string g = std::string(MSSPLACE_GOLDEN_DIR) + "/npy/";
    auto clip = load_text_embedding(g + "clip_1x512.npy");  // [1, 512] squeezed like torch
    CHECK(clip.shape() == Shape{512});
    CHECK(load_text_embedding(g + "f8_row.npy").to_vector() == std::vector<float>{1.5f, -2.25f, 3.0f});
    CHECK_THROWS_WITH_AS(load_text_embedding(g + "i8_mat.npy"), doctest::Contains("expected a vector"), IoError);
    CHECK_THROWS_WITH_AS(load_text_embedding(g + "x.pt"), doctest::Contains("convert_text_embeddings.py"), IoError);
    CHECK_THROWS_AS(load_text_embedding(g + "x.txt"), IoError);

    const auto dir = std::filesystem::temp_directory_path() / ("mssplace_textin_" + std::to_string(::getpid()));
    std::filesystem::create_directories(dir);
    auto v = testing::random_tensor_f({4}, 2);
    io::SafeTensors one;
    one.put("whatever", v.reshape({1, 4}));
    one.save((dir / "a.safetensors").string());
    CHECK(load_text_embedding((dir / "a.safetensors").string()).to_vector() == v.to_vector());
    io::write_file_atomic((dir / "a.bin").string(), std::string_view(reinterpret_cast<const char*>(v.data()), 16));
    CHECK(load_text_embedding((dir / "a.bin").string()).to_vector() == v.to_vector());
    io::write_file_atomic((dir / "bad.bin").string(), "abc");
    CHECK_THROWS_WITH_AS(load_text_embedding((dir / "bad.bin").string()), doctest::Contains("multiple of 4"), IoError);
    io::save_npy((dir / "b.npy").string(), testing::random_tensor_f({4}, 3));
    auto batch = load_text_embeddings({(dir / "a.bin").string(), (dir / "b.npy").string()}, 4);
    CHECK(batch.shape() == Shape{2, 4});
    CHECK(batch[0] == v[0]);
    CHECK_THROWS_AS(load_text_embeddings({(dir / "a.bin").string(), g + "f8_row.npy"}), ShapeError);
    CHECK_THROWS_AS(load_text_embeddings({(dir / "a.bin").string()}, 512), ShapeError);

    // A camera pack: one tensor per timestamp.
    io::SafeTensors pack;
    pack.put("1400000000000", testing::random_tensor_f({4}, 4));
    pack.put("1400000000123", testing::random_tensor_f({1, 4}, 5));
    pack.save((dir / "stereo_centre.safetensors").string());
    EmbeddingPack p((dir / "stereo_centre.safetensors").string());
    CHECK(p.dim() == 4);
    CHECK(p.size() == 2);
    CHECK(p.batch({"1400000000123", "1400000000000"}).shape() == Shape{2, 4});
    CHECK_THROWS_WITH_AS(p.get("42"), doctest::Contains("missing tensor '42'"), IoError);
    std::filesystem::remove_all(dir);
  }
  TEST_CASE("raw descriptions encoded on the fly with a fitted TF-IDF+PCA") {
    TfidfPca m;
    m.fit({"red car near the road", "white bus on the bridge", "green tree near a wall", "a red bus", "the road"}, 3);
    std::map<std::string, std::vector<std::string>> texts{{"stereo_centre", {"a red car", ""}},
                                                          {"mono_rear", {"unseen words", "the bridge"}}};
    auto enc = encode_texts(m, texts);
    CHECK(enc.at("stereo_centre").shape() == Shape{2, 3});
    CHECK(enc.at("mono_rear").shape() == Shape{2, 3});
    // An empty description and one with only unseen words both map to -mean . components^T.
    for (index_t j = 0; j < 3; ++j) CHECK(enc.at("stereo_centre").at(1, j) == enc.at("mono_rear").at(0, j));
    texts["bad"] = {"invalid \xff"};
    CHECK_THROWS_WITH_AS(encode_texts(m, texts), doctest::Contains("camera bad"), ValueError);
  }
}

TEST_SUITE("text") {
  TEST_CASE("files written by tools/convert_text_embeddings.py from torch .pt") {
    const auto want = testing::golden("text_embeddings");
    const std::string g = std::string(MSSPLACE_GOLDEN_DIR) + "/text/converted/";
    for (const char* cam : {"stereo_centre", "mono_rear"}) {
      EmbeddingPack pack(g + "pack/clip/" + cam + ".safetensors");
      CHECK(pack.dim() == 8);
      std::vector<std::string> ts{"1400505794141322", "1400505794641322"}, paths;
      for (const auto& t : ts) {
        const auto ref = want.get<float>(std::string(cam) + "/" + t);
        CHECK(pack.get(t).to_vector() == ref.to_vector());
        paths.push_back(g + "npy/clip/" + cam + "/" + t + ".npy");
        CHECK(load_text_embedding(paths.back()).to_vector() == ref.to_vector());
      }
      CHECK(load_text_embeddings(paths, 8).shape() == Shape{2, 8});
      CHECK(pack.batch(ts).shape() == Shape{2, 8});
    }
  }
}
