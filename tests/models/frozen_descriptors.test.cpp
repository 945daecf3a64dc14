#include <doctest/doctest.h>
// Frozen descriptors: every model's descriptors on fixed inputs, from fixed seeds, as the code
// gave them when this file was written (main 96702d9, before the issue-15 restructuring).
// Refactors must not change a bit: on the build that wrote the file (AVX-512, -march=native,
// same OpenMP thread count) the check is exact; other builds (a portable ISA path, a sanitizer
// build, another thread count) must match to 1e-5 relative, the op tests' float tolerance.
// Regenerate only for an intended numerical change:
//   MSSPLACE_WRITE_FROZEN=tests/golden/frozen_descriptors.safetensors build/tests/test_models -tc='frozen*'
#include <cmath>
#include <cstdlib>
#include <functional>
#include <string>

#include <mssplace/core/isa.hpp>
#include <mssplace/io/safetensors.hpp>
#include <mssplace/models/mssplace.hpp>
#include <mssplace/sparse/sparse_tensor.hpp>
#include <mssplace/task/bev.hpp>

#include "support/sparse_clouds.hpp"
#include "support/testing.hpp"

#ifdef _OPENMP
#include <omp.h>
#endif

using namespace mssplace;

namespace {

// The compiled instruction set, and the run-time path where it differs
// (MSSPLACE_ISA, core/isa.hpp): "avx512" for the native build on its own path.
std::string build_tag() {
  std::string isa = isa_name(compiled_isa());
  if (active_isa() != compiled_isa()) isa += std::string("+path-") + isa_name(active_isa());
#ifdef _OPENMP
  return isa + "/threads=" + std::to_string(omp_get_max_threads());
#else
  return isa + "/threads=1";
#endif
}

std::pair<Tensor<std::int32_t>, Tensor<float>> clouds(int B, int per, std::uint64_t seed) {
  return testing::sparse_clouds(B, per, seed, 20, 12);  // a 40 x 40 x 12 box
}

using Img = std::vector<Var<float>>;
Img images(Context<float>& ctx, int cams, int B, int C, int H, int W, std::uint64_t seed, double lo = -1, double hi = 1) {
  Img v;
  for (int k = 0; k < cams; ++k) v.push_back(ctx.input(testing::random_tensor_f({B, C, H, W}, seed + k, lo, hi)));
  return v;
}

// name -> descriptors of that model on its fixed input
std::vector<std::pair<std::string, Tensor<float>>> compute_all() {
  std::vector<std::pair<std::string, Tensor<float>>> out;
  auto run = [&](const std::string& name, Mode mode, const std::function<Var<float>(Context<float>&)>& f) {
    Context<float> ctx(mode, 7);
    NoGradGuard<float> ng(ctx);
    out.emplace_back(name, f(ctx).value().clone());
  };
  for (Mode mode : {Mode::eval, Mode::train}) {
    const std::string m = mode == Mode::eval ? "eval" : "train";
    run("image/" + m, mode, [](Context<float>& ctx) {
      Rng rng(11);
      ImageModel<float> model(rng);
      return model.forward(ctx, images(ctx, 2, 2, 3, 64, 80, 100));
    });
    run("semantic/" + m, mode, [](Context<float>& ctx) {
      Rng rng(12);
      SemanticModel<float> model(rng);
      return model.forward(ctx, images(ctx, 1, 2, 1, 64, 80, 200, 0, 0.25));
    });
    run("cloud/" + m, mode, [](Context<float>& ctx) {
      Rng rng(13);
      MinkLoc3Dv2<float> model(rng);
      auto [c, f] = clouds(2, 400, 300);
      return model.forward(ctx, sparse::make_sparse<3>(ctx, c, f));
    });
    run("bev_gem/" + m, mode, [](Context<float>& ctx) {
      Rng rng(14);
      BevModel<float> model(rng);
      return model.forward(ctx, images(ctx, 1, 2, 1, 96, 96, 400, 0, 1));
    });
    run("bev_netvlad/" + m, mode, [](Context<float>& ctx) {
      Rng rng(15);
      BevNetVladModel<float> model(rng);
      return model.forward(ctx, images(ctx, 1, 2, 1, 48, 128, 500, 0, 1));
    });
  }
  run("text_clip_base/eval", Mode::eval, [](Context<float>& ctx) {
    Rng rng(16);
    TextClipBase<float> model(rng);
    return model.forward(ctx, Img{ctx.input(testing::random_tensor_f({3, 512}, 600)),
                                  ctx.input(testing::random_tensor_f({3, 512}, 601))});
  });
  run("text_clip_large/eval", Mode::eval, [](Context<float>& ctx) {
    Rng rng(17);
    TextClipLarge<float> model(rng);
    return model.forward(ctx, Img{ctx.input(testing::random_tensor_f({3, 768}, 700))});
  });
  run("text_tfidf/eval", Mode::eval, [](Context<float>& ctx) {
    Rng rng(18);
    TextTfidf<float> model(rng);
    return model.forward(ctx, Img{ctx.input(testing::random_tensor_f({3, 128}, 800))});
  });
  run("mssplace_list/eval", Mode::eval, [](Context<float>& ctx) {
    Rng rng(19);
    MSSPlaceLIST<float> model(rng);
    auto [c, f] = clouds(2, 300, 900);
    auto cloud = sparse::make_sparse<3>(ctx, c, f);
    return model.forward(ctx, {images(ctx, 2, 2, 3, 48, 64, 901), images(ctx, 1, 2, 1, 48, 64, 903, 0, 0.25), cloud,
                               Img{ctx.input(testing::random_tensor_f({2, 512}, 904))}});
  });
  run("mssplace_li/eval", Mode::eval, [](Context<float>& ctx) {
    Rng rng(20);
    MSSPlaceLI<float> model(rng);
    auto [c, f] = clouds(2, 300, 1000);
    return model.forward(ctx, {images(ctx, 1, 2, 3, 48, 64, 1001), sparse::make_sparse<3>(ctx, c, f)});
  });
  return out;
}

}  // namespace

TEST_SUITE("models") {
  TEST_CASE("frozen descriptors: every model gives the same descriptors as before the restructuring") {
    const auto all = compute_all();
    if (const char* w = std::getenv("MSSPLACE_WRITE_FROZEN")) {
      io::SafeTensors st;
      for (const auto& [name, d] : all) st.put(name, d);
      st.metadata["build"] = build_tag();
      st.metadata["source"] = "tests/models/frozen_descriptors.test.cpp at main 96702d9";
      st.save(w);
      MESSAGE("wrote ", w, " (", build_tag(), ")");
      return;
    }
    const auto ref = testing::golden("frozen_descriptors");
    const bool exact = ref.metadata.count("build") && ref.metadata.at("build") == build_tag();
    if (!exact)
      MESSAGE("frozen descriptors written by build ", ref.metadata.count("build") ? ref.metadata.at("build") : "?",
              ", this is ", build_tag(), ": comparing to 1e-5 relative instead of bitwise");
    CHECK(ref.tensors.size() == all.size());
    for (const auto& [name, d] : all) {
      CAPTURE(name);
      REQUIRE(ref.contains(name));
      const Tensor<float> r = ref.get<float>(name);
      REQUIRE(r.shape() == d.shape());
      double max_abs = 0, max_ref = 0;
      index_t differ = 0;
      for (index_t i = 0; i < d.numel(); ++i) {
        differ += r[i] != d[i];
        max_abs = std::max(max_abs, std::abs(double(r[i]) - d[i]));
        max_ref = std::max(max_ref, std::abs(double(r[i])));
      }
      CAPTURE(max_abs);
      if (exact)
        CHECK(differ == 0);
      else
        CHECK(max_abs <= 1e-5 * std::max(1.0, max_ref));
    }
  }
}
