#include <doctest/doctest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <mssplace/autograd/gradcheck.hpp>
#include <mssplace/compose/rotation_max.hpp>
#include <mssplace/fusion/concat.hpp>
#include <mssplace/fusion/gem_fusion.hpp>
#include <mssplace/io/state_dict.hpp>
#include <mssplace/models/image_branch.hpp>
#include <nlohmann/json.hpp>
#include <string>

#include "support/hashed_weights.hpp"
#include "support/testing.hpp"

using namespace mssplace;

namespace {
using testing::hashed_weights;
/// What tools/convert_checkpoint.py writes for torchvision weights: the trunk's keys only.
io::SafeTensors trunk_only(const io::SafeTensors& full) {
  io::SafeTensors trunk;
  for (const auto& [k, e] : full.tensors)
    if (k.rfind("backbone.resnet_fe.", 0) == 0) trunk.tensors[k] = e;
  return trunk;
}
std::vector<std::string> case_keys(const io::SafeTensors& g, const std::string& c, const std::string& prefix) {
  std::vector<std::string> keys;
  for (const auto& [k, e] : g.tensors)
    if (k.rfind(c + "." + prefix, 0) == 0) keys.push_back(k);
  return keys;
}
template <class M>
void check_cases(M& model, const io::SafeTensors& g, const std::string& kind, const std::string& prefix) {
  for (const auto& c : nlohmann::json::parse(g.metadata.at("cases"))) {
    const std::string name = c;
    if (name.rfind(kind, 0) != 0) continue;
    Context<float> ctx(Mode::eval);
    std::vector<Var<float>> cams;
    for (const auto& k : case_keys(g, name, prefix)) cams.push_back(ctx.input(g.get<float>(k)));
    const auto want = g.get<double>(name + ".final_descriptor_f64");
    Var<float> y = model.forward(ctx, cams);
    CAPTURE(name);
    CHECK(cams.size() >= 1);
    REQUIRE(y.shape() == want.shape());
    // float32 against a float64 reference. Elements far below the descriptor's scale (channels
    // GeM nearly clamps away) are ill-conditioned in float32 (PyTorch's own float32 forward is
    // off by up to 6e-4 there), so the relative error gets a floor of 1% of the largest element.
    double scale = 0, abs_err = 0;
    for (index_t i = 0; i < want.numel(); ++i) {
      scale = std::max(scale, std::abs(want[i]));
      abs_err = std::max(abs_err, std::abs(double(y.value()[i]) - want[i]));
    }
    const double err = testing::max_rel_diff(y.value(), want, 0.01 * scale);
    MESSAGE(name, ": ", cams.size(), " cameras, max relative error ", err, " (floor 1% of max), max abs error / max ",
            abs_err / scale);
    CHECK(err < 1e-4);
    CHECK(abs_err / scale < 1e-5);
    if (g.contains(name + ".features0")) {
      Context<float> c2(Mode::eval);
      // features0 is the first camera of the generator's list (stereo_centre), not the first key
      auto f = model.backbone.forward(c2, c2.input(g.get<float>(name + "." + prefix + "stereo_centre")));
      const auto fw = g.get<float>(name + ".features0");
      const double fmax = fw.array().abs().maxCoeff();
      const double ferr = testing::max_rel_diff(f.value(), fw, 0.01 * fmax);
      MESSAGE(name, ": lateral-conv features of camera 0, max relative error ", ferr);
      CHECK(ferr < 1e-4);
    }
  }
}
// A user encoder: one strided conv (any Layer on Var<T> works as a backbone).
struct TinyBackbone {
  using scalar_type = double;
  using input_type = Var<double>;
  using output_type = Var<double>;
  explicit TinyBackbone(Rng& rng) : conv(rng, {.kernel = 3, .stride = 2, .padding = 1, .bias = true}) {}
  Var<double> forward(Context<double>& ctx, const Var<double>& x) { return conv.forward(ctx, x); }
  template <class V>
  void visit_parameters(V& v) {
    visit_child(v, "conv", conv);
  }
  Conv2d<2, 4, double> conv;
};
}  // namespace

TEST_SUITE("models") {
  TEST_CASE("parameter counts and PyTorch state-dict names of the image and semantic branches") {
    Rng rng(1);
    ImageModel<float> image(rng);
    SemanticModel<float> semantic(rng);
    CHECK(parameter_count(image) == 2848577);
    CHECK(parameter_count(semantic) == 2842305);
    auto names = named_parameters<float>(image);
    CHECK(names.front().first == "backbone.resnet_fe.0.weight");
    CHECK(names.back().first == "head.p");
    const auto golden_path = std::string(MSSPLACE_GOLDEN_DIR) + "/image_branch.safetensors";
    if (!std::filesystem::exists(golden_path)) return;
    auto g = testing::golden("image_branch");
    for (std::string kind : {"image", "semantic"}) {
      // exactly PyTorch's keys and shapes, in PyTorch's order
      std::vector<std::pair<std::string, Shape>> want, have;
      for (const auto& kv : nlohmann::json::parse(g.metadata.at(kind + "_keys"))) {
        Shape s;
        for (const auto& d : kv[1]) s.push_back(d.get<index_t>());
        want.emplace_back(kv[0].get<std::string>(), s);
      }
      auto collect = [&](std::string_view n, auto& p) { have.emplace_back(std::string(n), p.value.shape()); };
      if (kind == "image")
        visit_parameters(image, collect);
      else
        visit_parameters(semantic, collect);
      REQUIRE(have.size() == want.size());
      for (std::size_t i = 0; i < want.size(); ++i) {
        CHECK(have[i].first == want[i].first);
        if (have[i].first.find("num_batches_tracked") == std::string::npos) CHECK(have[i].second == want[i].second);
      }
      CHECK(g.metadata.at(kind + "_params") == std::to_string(kind == "image" ? 2848577 : 2842305));
    }
  }

  TEST_CASE("image branch forward matches torchvision (eval, odd sizes, 1-5 cameras)") {
    auto g = testing::golden("image_branch");
    Rng rng(2);
    ImageModel<float> model(rng);
    io::load_state_dict(model, hashed_weights(g, "image"));
    check_cases(model, g, "image", "images_");
  }

  TEST_CASE("semantic branch forward matches torchvision (eval, 1 channel)") {
    auto g = testing::golden("image_branch");
    Rng rng(3);
    SemanticModel<float> model(rng);
    io::load_state_dict(model, hashed_weights(g, "semantic"));
    check_cases(model, g, "semantic", "masks_");
  }

  TEST_CASE("trunk initialisation from a converted torchvision file, strict errors name the keys") {
    auto g = testing::golden("image_branch");
    auto full = hashed_weights(g, "image");
    io::SafeTensors trunk = trunk_only(full);
    trunk.put("backbone.resnet_fe.7.0.conv1.weight", Tensor<float>(Shape{512, 256, 3, 3}));  // a stray layer4 key
    Rng rng(4);
    ImageModel<float> model(rng);
    const float lateral0 = model.backbone.lateral.weight.value[0];
    model.load_trunk(trunk);
    CHECK(model.backbone.resnet_fe.conv1().weight.value[5] == full.get<float>("backbone.resnet_fe.0.weight")[5]);
    CHECK(model.backbone.lateral.weight.value[0] == lateral0);  // untouched
    CHECK(model.head.p.value[0] == 3.0f);
    // the semantic trunk cannot take a 3-channel conv1
    SemanticModel<float> sem(rng);
    try {
      sem.load_trunk(trunk);
      FAIL("expected an error");
    } catch (const IoError& e) {
      CHECK(std::string(e.what()).find("backbone.resnet_fe.0.weight has shape [64, 3, 7, 7], expected [64, 1, 7, 7]") !=
            std::string::npos);
    }
    // the whole model is strict: the missing lateral conv and p are all named at once
    try {
      io::load_state_dict(model, trunk);
      FAIL("expected an error");
    } catch (const IoError& e) {
      const std::string m = e.what();
      CAPTURE(m);
      CHECK(m.find("3 missing keys: backbone.fh_conv1x1.4.weight, backbone.fh_conv1x1.4.bias, head.p") !=
            std::string::npos);
      CHECK(m.find("unexpected keys: backbone.resnet_fe.7.0.conv1.weight") != std::string::npos);
    }
  }

  TEST_CASE("load_trunk looks through a RotationMax backbone (its keys are the plain trunk's)") {
    auto g = testing::golden("image_branch");
    auto full = hashed_weights(g, "semantic");
    const io::SafeTensors trunk = trunk_only(full);
    Rng rng(8);
    ImageBranch<RotationMax<ResNet18FPN<1, 256, float>>, GeM<float>, Add<float>> turned(rng, {.backbone = {.rotations = 4}});
    const float lateral0 = turned.backbone.backbone.lateral.weight.value[0];
    turned.load_trunk(trunk);
    auto& fe = turned.backbone.backbone.resnet_fe;
    CHECK(fe.conv1().weight.value.to_vector() == full.get<float>("backbone.resnet_fe.0.weight").to_vector());
    CHECK(fe.template get<1>().running_var.value.to_vector() == full.get<float>("backbone.resnet_fe.1.running_var").to_vector());
    CHECK(turned.backbone.backbone.lateral.weight.value[0] == lateral0);  // untouched
    // a 3-channel trunk is refused with the key named, as for the plain branch
    CHECK_THROWS_WITH_AS(turned.load_trunk(trunk_only(hashed_weights(g, "image"))), doctest::Contains("backbone.resnet_fe.0.weight has shape [64, 3, 7, 7]"), IoError);
  }

  TEST_CASE("the converter's output for torchvision resnet18 initialises the trunk") {
    if (!std::filesystem::exists("/usr/bin/python3")) {
      MESSAGE("/usr/bin/python3 absent; skipped");
      return;
    }
    const auto dir = std::filesystem::temp_directory_path() / ("mssplace_conv_" + std::to_string(::getpid()));
    std::filesystem::create_directories(dir);
    const std::string pth = (dir / "tv.pth").string(), out = (dir / "tv.safetensors").string();
    const std::string gen = "/usr/bin/python3 -c \"import torch, torchvision; torch.manual_seed(0); "
                            "torch.save(torchvision.models.resnet18(weights=None).state_dict(), '" + pth +
                            "')\" >/dev/null 2>&1";
    if (std::system(gen.c_str()) != 0) {
      MESSAGE("torch/torchvision not importable; skipped");
      std::filesystem::remove_all(dir);
      return;
    }
    const std::string conv = "/usr/bin/python3 " MSSPLACE_SOURCE_DIR "/tools/convert_checkpoint.py " + pth + " " + out +
                             " >/dev/null";
    REQUIRE(std::system(conv.c_str()) == 0);
    auto st = io::SafeTensors::load(out);
    CHECK(st.metadata.at("source") == "torchvision-resnet18");
    CHECK(st.contains("backbone.resnet_fe.6.1.bn2.running_var"));
    CHECK(st.at("backbone.resnet_fe.1.num_batches_tracked").dtype == io::DType::I64);
    Rng rng(5);
    ImageModel<float> model(rng, {.trunk_weights = out});
    CHECK(model.backbone.resnet_fe.conv1().weight.value.to_vector() ==
          st.get<float>("backbone.resnet_fe.0.weight").to_vector());
    std::filesystem::remove_all(dir);
  }

  TEST_CASE("a training step reaches every parameter, B = 1 keeps the batch dim") {
    Rng rng(6);
    ImageModel<float> model(rng);
    Context<float> ctx(Mode::train);
    std::vector<Var<float>> cams{ctx.input(testing::random_tensor_f({2, 3, 35, 37}, 1)),
                                 ctx.input(testing::random_tensor_f({2, 3, 33, 41}, 2))};
    Var<float> y = model.forward(ctx, cams);
    CHECK(y.shape() == Shape{2, 256});
    ctx.backward(ops::mean_all(ops::mul(y, y)));
    CHECK(model.head.p.grad[0] != 0.0f);
    CHECK(model.backbone.resnet_fe.conv1().weight.grad.array().abs().sum() > 0);
    CHECK(model.backbone.lateral.bias.grad.array().abs().sum() > 0);
    // BN running statistics moved (train mode)
    CHECK(model.backbone.resnet_fe.template get<1>().running_var.value[0] != 1.0f);
    Context<float> ev(Mode::eval);
    CHECK(model.forward(ev, ev.input(testing::random_tensor_f({1, 3, 33, 33}, 3))).shape() == Shape{1, 256});
    CHECK_THROWS_AS(model.forward(ev, ev.input(testing::random_tensor_f({1, 1, 33, 33}, 3))), ShapeError);
  }

  TEST_CASE("a user-assembled branch (own backbone, GeMFusion) has correct gradients") {
    // Swapping every part: a one-conv backbone, GeM head, GeM-1D camera fusion; double precision.
    Rng rng(7);
    ImageBranch<TinyBackbone, GeM<double>, GeMFusion<double>> branch(rng);
    std::vector<std::string> names;
    for (auto& [n, p] : named_parameters<double>(branch)) names.push_back(n);
    CHECK(names == std::vector<std::string>{"backbone.conv.weight", "backbone.conv.bias", "head.p", "fusion.gem.p"});
    branch.fusion.p.value[0] = 2.5;
    std::vector<Param<double>*> params;
    for (auto& [n, p] : named_parameters<double>(branch)) params.push_back(p);
    auto r = gradcheck(
        [&](Context<double>& ctx, const std::vector<Var<double>>& v) { return branch.forward(ctx, v); },
        {testing::random_tensor({2, 2, 5, 7}, 8, 0.1, 1.0), testing::random_tensor({2, 2, 6, 5}, 9, 0.1, 1.0)},
        params);
    CHECK_MESSAGE(r.ok, r.report);
    // Concat camera fusion: [B, 2 D]
    ImageBranch<TinyBackbone, GeM<double>, Concat<double>> cat(rng);
    Context<double> ctx;
    auto y = cat.forward(ctx, {ctx.input(testing::random_tensor({3, 2, 5, 5}, 1)),
                               ctx.input(testing::random_tensor({3, 2, 5, 5}, 2))});
    CHECK(y.shape() == Shape{3, 8});
  }
}
