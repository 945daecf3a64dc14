#include <doctest/doctest.h>

#include <map>
#include <mssplace/contracts/layer.hpp>
#include <mssplace/io/state_dict.hpp>
#include <limits>
#include <mssplace/data/cloud_batch.hpp>
#include <mssplace/models/cloud_infer.hpp>
#include <mssplace/models/minkloc3d.hpp>

#include "support/testing.hpp"

using namespace mssplace;

namespace {
// tools/golden/minkloc3d_ref.py det_values / det_param, bit for bit.
std::vector<double> det_values(const std::string& name, index_t n) {
  std::uint32_t h = 2166136261u;
  for (unsigned char ch : name) h = (h ^ ch) * 16777619u;
  std::vector<double> v(static_cast<std::size_t>(n));
  for (index_t i = 0; i < n; ++i) {
    std::uint64_t x = (std::uint64_t(h) ^ ((std::uint64_t(i) * 0x9E3779B1ull) & 0xFFFFFFFFull)) & 0xFFFFFFFFull;
    x ^= x >> 16;
    x = (x * 0x85EBCA6Bull) & 0xFFFFFFFFull;
    x ^= x >> 13;
    x = (x * 0xC2B2AE35ull) & 0xFFFFFFFFull;
    x ^= x >> 16;
    v[static_cast<std::size_t>(i)] = double(x) / 4294967296.0 - 0.5;
  }
  return v;
}
bool ends_with(const std::string& s, const std::string& e) {
  return s.size() >= e.size() && s.compare(s.size() - e.size(), e.size(), e) == 0;
}
template <class M>
void set_det_params(M& model) {
  auto set = [](std::string_view nv, auto& p) {
    const std::string name(nv);
    const auto& sh = p.value.shape();
    const auto u = det_values(name, sh.numel());
    for (index_t i = 0; i < sh.numel(); ++i) {
      const double x = u[static_cast<std::size_t>(i)];
      double v;
      if (ends_with(name, "kernel")) {
        const double fan = sh.rank() == 3 ? double(sh[0] * sh[1]) : double(sh[0]);
        v = x * 2 * 1.7 / std::sqrt(fan);
      } else if (ends_with(name, "bn.weight")) v = 1.0 + 0.4 * x;
      else if (ends_with(name, "bn.bias")) v = 0.2 * x;
      else if (ends_with(name, "running_mean")) v = 0.2 * x;
      else if (ends_with(name, "running_var")) v = 1.0 + x;
      else if (ends_with(name, "eca.conv.weight")) v = x;
      else if (name == "head.p") v = 2.5 + x;
      else FAIL("unexpected parameter " << name);
      p.value[i] = static_cast<float>(v);
    }
  };
  visit_parameters(model, set);
}
}  // namespace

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

  TEST_CASE("infer --model cloud: strict weights, descriptor, and clear errors on bad batches") {
    auto g = testing::golden("minkloc3d");
    Rng rng(4);
    MinkLoc3Dv2<float> model(rng);
    set_det_params(model);
    io::SafeTensors w;
    io::add_state_dict(w, model);
    const auto coords = g.get<std::int32_t>("coords");
    const auto feats = g.get<float>("feats");
    auto out = infer_cloud(w, coords, feats);
    const auto d = out.get_exact<float>("final_descriptor", io::DType::F32);
    REQUIRE(d.shape() == Shape{3, 256});
    const auto want = g.get<double>("descriptor");
    const double scale = want.array().abs().maxCoeff();
    for (index_t i = 0; i < d.numel(); ++i) CHECK(std::abs(d[i] - want[i]) < 2e-4 * scale);

    auto bad = [&](Tensor<std::int32_t> c, Tensor<float> f, const char* msg) {
      CHECK_THROWS_WITH_AS(infer_cloud(w, c, f), doctest::Contains(msg), Error);
    };
    // duplicate voxel row in sample of row 5
    auto dup = Tensor<std::int32_t>::empty(Shape{coords.dim(0) + 1, 4});
    std::copy_n(coords.data(), coords.numel(), dup.data());
    std::copy_n(coords.data() + 5 * 4, 4, dup.data() + coords.numel());
    auto f1 = Tensor<float>::full(Shape{dup.dim(0), 1}, 1.0f);
    bad(dup, f1, ("sample " + std::to_string(coords[5 * 4]) + ": duplicate voxel").c_str());
    // batch index beyond the samples present (a gap: sample 3 missing, 4 present)
    auto gap = coords.clone();
    gap[0] = 4;
    bad(gap, feats, "sample 3 is an empty cloud");
    auto neg = coords.clone();
    neg[7 * 4] = -1;
    bad(neg, feats, "batch index -1");
    auto nanf = feats.clone();
    nanf[9] = std::numeric_limits<float>::quiet_NaN();
    bad(coords, nanf, ("sample " + std::to_string(coords[9 * 4]) + " row 9 has a non-finite feature").c_str());
    bad(Tensor<std::int32_t>(Shape{0, 4}), Tensor<float>(Shape{0, 1}), "empty point cloud");
    auto far = coords.clone();
    far[1] = 1000;
    far[2] = -1000;  // near +-1000 is fine
    CHECK_NOTHROW(infer_cloud(w, far, feats));
    far[3] = 1 << 30;
    bad(far, feats, "out of range");
    // strict weights: a missing key is reported by name
    io::SafeTensors w2 = w;
    w2.tensors.erase("backbone.tconvs.1.kernel");
    CHECK_THROWS_WITH_AS(infer_cloud(w2, coords, feats), doctest::Contains("backbone.tconvs.1.kernel"), IoError);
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
