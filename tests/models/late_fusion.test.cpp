#include <doctest/doctest.h>

#include <mssplace/models/mssplace.hpp>
#include <mssplace/sparse/sparse_tensor.hpp>
#include <cstdio>
#include <filesystem>
#include <mssplace/io/state_dict.hpp>
#include <set>

#include "support/sparse_clouds.hpp"
#include "support/testing.hpp"

using namespace mssplace;


TEST_SUITE("models") {
  TEST_CASE("MSSPlace variants: parameter counts and state-dict prefixes") {
    Rng rng(1);
    MSSPlaceLI<float> li(rng);
    MSSPlaceLIS<float> lis(rng);
    MSSPlaceLIT<float> lit(rng);
    MSSPlaceLIST<float> list(rng);
    CHECK(parameter_count(li) == 5512144);
    CHECK(parameter_count(lis) == 8354449);
    CHECK(parameter_count(lit) == 5906128);
    CHECK(parameter_count(list) == 8748433);
    std::set<std::string> prefixes;
    for (auto& [n, p] : named_parameters<float>(list)) prefixes.insert(n.substr(0, n.find('.')));
    CHECK(prefixes == std::set<std::string>{"image_module", "semantic_module", "cloud_module", "text_module"});
    auto names = named_parameters<float>(list);
    CHECK(names.front().first == "image_module.backbone.resnet_fe.0.weight");
    bool has_p = false;
    for (auto& [n, p] : names) has_p = has_p || n == "semantic_module.head.p";
    CHECK(has_p);
  }

  TEST_CASE("late fusion concatenates image, semantic, cloud, text in that order") {
    Rng rng(2);
    MSSPlaceLIST<float> model(rng);
    Context<float> ctx(Mode::eval);
    const int B = 2;
    std::vector<Var<float>> images{ctx.input(testing::random_tensor_f({B, 3, 33, 35}, 1)),
                                   ctx.input(testing::random_tensor_f({B, 3, 33, 35}, 2))};
    std::vector<Var<float>> masks{ctx.input(testing::random_tensor_f({B, 1, 33, 35}, 3, 0, 0.25))};
    std::vector<Var<float>> texts{ctx.input(testing::random_tensor_f({B, 512}, 4))};
    auto [coords, feats] = testing::sparse_clouds(B, 150, 5, 12, 8);
    auto cloud = sparse::make_sparse<3>(ctx, coords, feats);
    auto parts = model.descriptors(ctx, {images, masks, cloud, texts});
    REQUIRE(parts.size() == 4);
    auto y = model.fusion_module.forward(ctx, parts);
    CHECK(y.shape() == Shape{B, 1024});
    // each branch on its own gives the matching slice
    auto img = model.get<0>().forward(ctx, images);
    auto sem = model.get<1>().forward(ctx, masks);
    auto txt = model.get<3>().forward(ctx, texts);
    for (int b = 0; b < B; ++b)
      for (int j = 0; j < 256; ++j) {
        CHECK(y.value().at(b, j) == img.value().at(b, j));
        CHECK(y.value().at(b, 256 + j) == sem.value().at(b, j));
        CHECK(y.value().at(b, 512 + j) == parts[2].value().at(b, j));
        CHECK(y.value().at(b, 768 + j) == txt.value().at(b, j));
      }
    // LI: [image | cloud], 512-D
    MSSPlaceLI<float> li(rng);
    CHECK(li.forward(ctx, {images, cloud}).shape() == Shape{B, 512});
  }

  TEST_CASE("late-fusion state dict: save, strict reload into a fresh model, same descriptors") {
    Rng rng(4);
    MSSPlaceLI<float> a(rng), b(rng);
    const auto path = (std::filesystem::temp_directory_path() / "mssplace_li_roundtrip.safetensors").string();
    io::save_state_dict(a, path);
    auto st = io::SafeTensors::load(path);
    std::remove(path.c_str());
    CHECK(st.contains("image_module.head.p"));
    CHECK(st.contains("cloud_module.head.p"));
    io::load_state_dict(b, st);
    Context<float> ctx(Mode::eval);
    std::vector<Var<float>> images{ctx.input(testing::random_tensor_f({1, 3, 35, 33}, 1))};
    auto [coords, feats] = testing::sparse_clouds(1, 120, 6, 12, 8);
    auto cloud = sparse::make_sparse<3>(ctx, coords, feats);
    CHECK(a.forward(ctx, {images, cloud}).value().to_vector() == b.forward(ctx, {images, cloud}).value().to_vector());
    // a unimodal checkpoint is not a late-fusion one: every key is reported
    st.tensors.erase("cloud_module.head.p");
    CHECK_THROWS_WITH_AS(io::load_state_dict(b, st), doctest::Contains("missing keys: cloud_module.head.p"), IoError);
  }

  TEST_CASE("a user late fusion: any named modules, any fusion") {
    using Mine = LateFusion<Add<float>, Named<"image_module", ImageModel<float>>,
                            Named<"semantic_module", SemanticModel<float>>>;
    Rng rng(3);
    Mine m(rng);
    Context<float> ctx(Mode::eval);
    auto y = m.forward(ctx, {{ctx.input(testing::random_tensor_f({1, 3, 33, 33}, 1))},
                             {ctx.input(testing::random_tensor_f({1, 1, 33, 33}, 2))}});
    CHECK(y.shape() == Shape{1, 256});
    CHECK(parameter_count(m) == 2848577 + 2842305);
  }
}
