#include <doctest/doctest.h>

#include <limits>
#include <mssplace/io/state_dict.hpp>
#include <mssplace_app/infer/cloud.hpp>

#include "models/minkloc3d_params.hpp"
#include "support/testing.hpp"

using namespace mssplace;
using testing::set_det_params;

TEST_SUITE("app/infer") {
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
}
