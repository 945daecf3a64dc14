#include <doctest/doctest.h>

#include <map>
#include <mssplace/contracts/layer.hpp>
#include <mssplace/io/state_dict.hpp>
#include <limits>
#include <mssplace/data/cloud_batch.hpp>
#include <mssplace/models/minkloc3d.hpp>

#include "models/minkloc3d_params.hpp"
#include "support/testing.hpp"

using namespace mssplace;

using testing::set_det_params;

TEST_SUITE("models") {
  TEST_CASE("MinkLoc3Dv2 state dict: names and shapes equal OpenPlaceRecognition's") {
    const std::vector<std::pair<std::string, Shape>> expected{
      {"backbone.conv0.kernel", {125, 1, 64}},
      {"backbone.bn0.bn.weight", {64}},
      {"backbone.bn0.bn.bias", {64}},
      {"backbone.bn0.bn.running_mean", {64}},
      {"backbone.bn0.bn.running_var", {64}},
      {"backbone.convs.0.kernel", {8, 64, 64}},
      {"backbone.bn.0.bn.weight", {64}},
      {"backbone.bn.0.bn.bias", {64}},
      {"backbone.bn.0.bn.running_mean", {64}},
      {"backbone.bn.0.bn.running_var", {64}},
      {"backbone.blocks.0.0.conv1.kernel", {27, 64, 64}},
      {"backbone.blocks.0.0.norm1.bn.weight", {64}},
      {"backbone.blocks.0.0.norm1.bn.bias", {64}},
      {"backbone.blocks.0.0.norm1.bn.running_mean", {64}},
      {"backbone.blocks.0.0.norm1.bn.running_var", {64}},
      {"backbone.blocks.0.0.conv2.kernel", {27, 64, 64}},
      {"backbone.blocks.0.0.norm2.bn.weight", {64}},
      {"backbone.blocks.0.0.norm2.bn.bias", {64}},
      {"backbone.blocks.0.0.norm2.bn.running_mean", {64}},
      {"backbone.blocks.0.0.norm2.bn.running_var", {64}},
      {"backbone.blocks.0.0.eca.conv.weight", {1, 1, 3}},
      {"backbone.convs.1.kernel", {8, 64, 64}},
      {"backbone.bn.1.bn.weight", {64}},
      {"backbone.bn.1.bn.bias", {64}},
      {"backbone.bn.1.bn.running_mean", {64}},
      {"backbone.bn.1.bn.running_var", {64}},
      {"backbone.blocks.1.0.conv1.kernel", {27, 64, 128}},
      {"backbone.blocks.1.0.norm1.bn.weight", {128}},
      {"backbone.blocks.1.0.norm1.bn.bias", {128}},
      {"backbone.blocks.1.0.norm1.bn.running_mean", {128}},
      {"backbone.blocks.1.0.norm1.bn.running_var", {128}},
      {"backbone.blocks.1.0.conv2.kernel", {27, 128, 128}},
      {"backbone.blocks.1.0.norm2.bn.weight", {128}},
      {"backbone.blocks.1.0.norm2.bn.bias", {128}},
      {"backbone.blocks.1.0.norm2.bn.running_mean", {128}},
      {"backbone.blocks.1.0.norm2.bn.running_var", {128}},
      {"backbone.blocks.1.0.eca.conv.weight", {1, 1, 5}},
      {"backbone.blocks.1.0.downsample.0.kernel", {64, 128}},
      {"backbone.blocks.1.0.downsample.1.bn.weight", {128}},
      {"backbone.blocks.1.0.downsample.1.bn.bias", {128}},
      {"backbone.blocks.1.0.downsample.1.bn.running_mean", {128}},
      {"backbone.blocks.1.0.downsample.1.bn.running_var", {128}},
      {"backbone.convs.2.kernel", {8, 128, 128}},
      {"backbone.bn.2.bn.weight", {128}},
      {"backbone.bn.2.bn.bias", {128}},
      {"backbone.bn.2.bn.running_mean", {128}},
      {"backbone.bn.2.bn.running_var", {128}},
      {"backbone.blocks.2.0.conv1.kernel", {27, 128, 64}},
      {"backbone.blocks.2.0.norm1.bn.weight", {64}},
      {"backbone.blocks.2.0.norm1.bn.bias", {64}},
      {"backbone.blocks.2.0.norm1.bn.running_mean", {64}},
      {"backbone.blocks.2.0.norm1.bn.running_var", {64}},
      {"backbone.blocks.2.0.conv2.kernel", {27, 64, 64}},
      {"backbone.blocks.2.0.norm2.bn.weight", {64}},
      {"backbone.blocks.2.0.norm2.bn.bias", {64}},
      {"backbone.blocks.2.0.norm2.bn.running_mean", {64}},
      {"backbone.blocks.2.0.norm2.bn.running_var", {64}},
      {"backbone.blocks.2.0.eca.conv.weight", {1, 1, 3}},
      {"backbone.blocks.2.0.downsample.0.kernel", {128, 64}},
      {"backbone.blocks.2.0.downsample.1.bn.weight", {64}},
      {"backbone.blocks.2.0.downsample.1.bn.bias", {64}},
      {"backbone.blocks.2.0.downsample.1.bn.running_mean", {64}},
      {"backbone.blocks.2.0.downsample.1.bn.running_var", {64}},
      {"backbone.convs.3.kernel", {8, 64, 64}},
      {"backbone.bn.3.bn.weight", {64}},
      {"backbone.bn.3.bn.bias", {64}},
      {"backbone.bn.3.bn.running_mean", {64}},
      {"backbone.bn.3.bn.running_var", {64}},
      {"backbone.blocks.3.0.conv1.kernel", {27, 64, 32}},
      {"backbone.blocks.3.0.norm1.bn.weight", {32}},
      {"backbone.blocks.3.0.norm1.bn.bias", {32}},
      {"backbone.blocks.3.0.norm1.bn.running_mean", {32}},
      {"backbone.blocks.3.0.norm1.bn.running_var", {32}},
      {"backbone.blocks.3.0.conv2.kernel", {27, 32, 32}},
      {"backbone.blocks.3.0.norm2.bn.weight", {32}},
      {"backbone.blocks.3.0.norm2.bn.bias", {32}},
      {"backbone.blocks.3.0.norm2.bn.running_mean", {32}},
      {"backbone.blocks.3.0.norm2.bn.running_var", {32}},
      {"backbone.blocks.3.0.eca.conv.weight", {1, 1, 3}},
      {"backbone.blocks.3.0.downsample.0.kernel", {64, 32}},
      {"backbone.blocks.3.0.downsample.1.bn.weight", {32}},
      {"backbone.blocks.3.0.downsample.1.bn.bias", {32}},
      {"backbone.blocks.3.0.downsample.1.bn.running_mean", {32}},
      {"backbone.blocks.3.0.downsample.1.bn.running_var", {32}},
      {"backbone.conv1x1.0.kernel", {32, 256}},
      {"backbone.tconvs.0.kernel", {8, 256, 256}},
      {"backbone.conv1x1.1.kernel", {64, 256}},
      {"backbone.tconvs.1.kernel", {8, 256, 256}},
      {"backbone.conv1x1.2.kernel", {128, 256}},
      {"head.p", {1}},
    };
    Rng rng(1);
    MinkLoc3Dv2<float> model(rng);
    auto named = named_parameters<float>(model);
    REQUIRE(named.size() == expected.size());
    std::map<std::string, Shape> got;
    for (auto& [name, p] : named) got[name] = p->value.shape();
    for (const auto& [name, shape] : expected) {
      REQUIRE_MESSAGE(got.count(name) == 1, "missing " << name);
      CHECK_MESSAGE(got[name] == shape, name);
    }
    CHECK(parameter_count(model) == 2663567);
    static_assert(Layer<MinkLoc3Dv2<float>>);
    static_assert(Layer<SparseConv<3, 4, 8>> && ChannelLayer<SparseConv<3, 4, 8>>);
    static_assert(Layer<ECABasicBlock<3, 64, 128>>);
    CHECK(ECA<32>::kernel_size() == 3);
    CHECK(ECA<64>::kernel_size() == 3);
    CHECK(ECA<128>::kernel_size() == 5);
    CHECK(ECA<256>::kernel_size() == 5);
  }

  TEST_CASE("MinkLoc3Dv2 matches the PyTorch gather/scatter reference (eval)") {
    auto g = testing::golden("minkloc3d");
    Rng rng(1);
    MinkLoc3Dv2<float> model(rng);
    set_det_params(model);
    Context<float> ctx(Mode::eval);
    auto x = sparse::make_sparse<3>(ctx, g.get<std::int32_t>("coords"), g.get<float>("feats"));
    auto d = model.forward(ctx, x);
    REQUIRE(d.shape() == Shape{3, 256});
    const auto want = g.get<double>("descriptor");
    const double scale = want.array().abs().maxCoeff();
    double worst = 0;
    for (index_t i = 0; i < want.numel(); ++i) worst = std::max(worst, std::abs(double(d.value()[i]) - want[i]) / scale);
    MESSAGE("max |diff| / max |ref| = " << worst);
    CHECK(worst < 2e-4);
    CHECK(testing::max_rel_diff(d.value(), want, 1e-3 * scale) < 1e-2);
    // state dict round trip through safetensors with strict checks
    io::SafeTensors st;
    io::add_state_dict(st, model);
    MinkLoc3Dv2<float> copy(rng);
    io::load_state_dict(copy, st);
    Context<float> ctx2(Mode::eval);
    auto d2 = copy.forward(ctx2, sparse::make_sparse<3>(ctx2, g.get<std::int32_t>("coords"), g.get<float>("feats")));
    CHECK(testing::max_rel_diff(d2.value(), d.value()) == 0.0);
  }

  TEST_CASE("a MinkLoc3D variant is a type away and matches its reference") {
    auto g = testing::golden("minkloc3d");
    Rng rng(2);
    MinkLoc3D<float> model(rng);
    set_det_params(model);
    Context<float> ctx(Mode::eval);
    auto d = model.forward(ctx, sparse::make_sparse<3>(ctx, g.get<std::int32_t>("coords"), g.get<float>("feats")));
    const auto want = g.get<double>("descriptor_minkloc3d");
    const double scale = want.array().abs().maxCoeff();
    double worst = 0;
    for (index_t i = 0; i < want.numel(); ++i) worst = std::max(worst, std::abs(double(d.value()[i]) - want[i]) / scale);
    CHECK(worst < 2e-4);
  }

  TEST_CASE("MinkLoc3Dv2 trains: backward reaches every trainable parameter") {
    auto g = testing::golden("minkloc3d");
    Rng rng(3);
    MinkLoc3Dv2<float> model(rng);
    Context<float> ctx(Mode::train);
    auto x = sparse::make_sparse<3>(ctx, g.get<std::int32_t>("coords"), g.get<float>("feats"));
    auto d = model.forward(ctx, x);
    ctx.backward(d);
    int zero = 0, total = 0;
    auto check = [&](std::string_view name, auto& p) {
      if (!p.trainable) return;
      ++total;
      if (p.grad.array().abs().maxCoeff() == 0) {
        ++zero;
        MESSAGE("zero gradient: " << name);
      }
    };
    visit_parameters(model, check);
    CHECK(zero == 0);
    CHECK(total > 40);
  }

  TEST_CASE("bad data: clouds that quantise to a single voxel give finite descriptors (eval and train)") {
    // 50 points inside one 0.01 voxel: after quantisation each sample is one voxel.
    std::vector<Tensor<float>> clouds;
    for (int b = 0; b < 2; ++b) {
      auto c = Tensor<float>::empty({50, 3});
      for (index_t i = 0; i < c.numel(); ++i) c[i] = 0.301f + 0.00001f * static_cast<float>(i % 7) + 0.1f * b;
      clouds.push_back(c);
    }
    auto [coords, feats] = data::quantize_clouds(clouds, 0.01);
    REQUIRE(coords.dim(0) == 2);
    Rng rng(9);
    MinkLoc3Dv2<float> model(rng);
    for (Mode mode : {Mode::eval, Mode::train}) {
      Context<float> ctx(mode);
      auto d = model.forward(ctx, sparse::make_sparse<3>(ctx, coords, feats));
      REQUIRE(d.dim(0) == 2);
      for (index_t i = 0; i < d.value().numel(); ++i) REQUIRE(std::isfinite(d.value()[i]));
      if (mode == Mode::train) {
        ctx.backward(d);
        bool finite = true;
        visit_parameters(model, [&](std::string_view, auto& p) {
          if (p.trainable) finite = finite && p.grad.array().isFinite().all();
        });
        CHECK(finite);
      }
    }
  }
}
