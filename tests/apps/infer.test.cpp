// `mssplace infer` end to end: the built CLI on inputs and weights exported from PyTorch
// (tests/golden, tools/golden/*.py), its output file against PyTorch's descriptors, and
// the contract's error cases (non-zero exit, a message naming the file / key / model).
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <mssplace/io/safetensors.hpp>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <sys/wait.h>
#include <unistd.h>

#include "apps/cli_run.hpp"
#include "support/hashed_weights.hpp"
#include "support/testing.hpp"

using namespace mssplace;
namespace fs = std::filesystem;

using namespace apps_testing;

namespace {

std::string infer_args(const std::string& model, const fs::path& w, const fs::path& in, const fs::path& out) {
  return "infer --model " + model + " --weights \"" + w.string() + "\" --input \"" + in.string() + "\" --output \"" +
         out.string() + "\"";
}

/// Worst |got - want| relative to the descriptor's largest element (the metric of
/// tests/models/image_branch.test.cpp: float32 against a float64 reference).
double scaled_error(const Tensor<float>& got, const Tensor<double>& want) {
  REQUIRE(got.shape() == want.shape());
  double scale = 0, err = 0;
  for (index_t i = 0; i < want.numel(); ++i) {
    scale = std::max(scale, std::abs(want[i]));
    err = std::max(err, std::abs(double(got[i]) - want[i]));
  }
  return err / scale;
}

/// A one-tensor safetensors file in the scratch folder (the bad-input cases).
template <class T>
fs::path write_input(const std::string& file, const std::string& key, const Tensor<T>& t) {
  io::SafeTensors s;
  s.put(key, t);
  const fs::path p = scratch() / file;
  s.save(p.string());
  return p;
}

/// The image-branch golden's inputs for one case, with the case prefix stripped.
io::SafeTensors case_inputs(const io::SafeTensors& g, const std::string& name) {
  io::SafeTensors in;
  for (const auto& [k, e] : g.tensors)
    if (k.rfind(name + ".images_", 0) == 0 || k.rfind(name + ".masks_", 0) == 0)
      in.tensors[k.substr(name.size() + 1)] = e;
  return in;
}

}  // namespace

TEST_SUITE("apps") {
  TEST_CASE("infer --model image | semantic: descriptors match PyTorch's on every golden case") {
    const auto g = testing::golden("image_branch");
    for (const std::string kind : {"image", "semantic"}) {
      const fs::path w = scratch() / (kind + "_weights.safetensors");
      testing::hashed_weights(g, kind).save(w.string());
      int cases = 0;
      for (const auto& c : nlohmann::json::parse(g.metadata.at("cases"))) {
        const std::string name = c;
        if (name.rfind(kind, 0) != 0) continue;
        CAPTURE(name);
        const fs::path in = scratch() / (name + "_input.safetensors"), out = scratch() / (name + "_out.safetensors");
        case_inputs(g, name).save(in.string());
        const Run r = cli(infer_args(kind, w, in, out));
        REQUIRE_MESSAGE(r.rc == 0, r.log);
        const auto o = io::SafeTensors::load(out.string());
        CHECK(o.tensors.size() == 1);
        REQUIRE(o.at("final_descriptor").dtype == io::DType::F32);
        CHECK(scaled_error(o.get<float>("final_descriptor"), g.get<double>(name + ".final_descriptor_f64")) < 1e-5);
        ++cases;
      }
      CHECK(cases >= 2);
    }
  }

  TEST_CASE("infer --model text-tfidf: descriptors match PyTorch's (checked-in state dict)") {
    const auto g = testing::golden("text_model");  // tools/golden/text_model.py: model.* weights, texts_*
    io::SafeTensors w, in;
    for (const auto& [k, e] : g.tensors) {
      if (k.rfind("model.", 0) == 0) w.tensors[k] = e;
      if (k.rfind("texts_", 0) == 0) in.tensors[k] = e;
    }
    const fs::path wp = scratch() / "text_w.safetensors", ip = scratch() / "text_in.safetensors",
                   op = scratch() / "text_out.safetensors";
    w.save(wp.string());
    in.save(ip.string());
    const Run r = cli(infer_args("text-tfidf", wp, ip, op));
    REQUIRE_MESSAGE(r.rc == 0, r.log);
    const auto want = g.get<double>("final_descriptor");
    CHECK(scaled_error(io::SafeTensors::load(op.string()).get<float>("final_descriptor"), want) < 1e-5);
  }

  TEST_CASE("infer: bad inputs exit non-zero with a message naming the problem") {
    const auto g = testing::golden("image_branch");
    const fs::path w = scratch() / "err_weights.safetensors", in = scratch() / "err_in.safetensors",
                   out = scratch() / "err_out.safetensors";
    testing::hashed_weights(g, "image").save(w.string());
    case_inputs(g, "image_b1_cam1").save(in.string());
    auto expect_fail = [&](const std::string& args, const std::string& needle) {
      CAPTURE(args);
      const Run r = cli(args);
      CHECK(r.rc != 0);
      CHECK_MESSAGE(r.log.find(needle) != std::string::npos, "log: ", r.log, "\nexpected to contain: ", needle);
      CHECK_FALSE(fs::exists(out));
    };
    SUBCASE("missing input file") {
      expect_fail(infer_args("image", w, scratch() / "nope.safetensors", out), "nope.safetensors");
    }
    SUBCASE("missing weights file") {
      expect_fail(infer_args("image", scratch() / "no_w.safetensors", in, out), "no_w.safetensors");
    }
    SUBCASE("unknown model name") { expect_fail(infer_args("resnet50", w, in, out), "unknown model 'resnet50'"); }
    SUBCASE("wrong shape: a 1-channel mask fed to the image model") {
      const auto bad = write_input("bad_shape.safetensors", "images_front", Tensor<float>({1, 1, 35, 43}));
      expect_fail(infer_args("image", w, bad, out), "images_front");
    }
    SUBCASE("wrong dtype") {
      const auto bad = write_input("bad_dtype.safetensors", "images_front", Tensor<double>({1, 3, 35, 43}));
      expect_fail(infer_args("image", w, bad, out), "F64");
    }
    SUBCASE("no camera key") {
      const auto bad = write_input("no_cam.safetensors", "masks_front", Tensor<float>({1, 1, 35, 43}));
      expect_fail(infer_args("image", w, bad, out), "images_");
    }
    SUBCASE("weights of the other branch (strict names and shapes)") {
      const fs::path sw = scratch() / "sem_weights.safetensors";
      testing::hashed_weights(g, "semantic").save(sw.string());
      expect_fail(infer_args("image", sw, in, out), "backbone.resnet_fe.0.weight");
    }
    SUBCASE("not a safetensors file") {
      std::ofstream(scratch() / "junk.safetensors") << "this is not a safetensors file";
      expect_fail(infer_args("image", w, scratch() / "junk.safetensors", out), "junk.safetensors");
    }
  }

  TEST_CASE("mssplace --help and infer --help list the models") {
    const Run r = cli("infer --help");
    CHECK(r.rc == 0);
    for (const char* m : {"image", "semantic", "cloud", "text-tfidf", "mssplace-li"})
      CHECK_MESSAGE(r.log.find(m) != std::string::npos, m);
  }
}
