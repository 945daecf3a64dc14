#include <doctest/doctest.h>

#include <mssplace/data/augment_cloud.hpp>
#include <mssplace/data/augment_image.hpp>

#include "support/testing.hpp"

using namespace mssplace;

TEST_SUITE("data") {
  TEST_CASE("cloud augmentation keeps the row count, is seeded, and removes points to the origin") {
    auto base = testing::random_tensor_f({4096, 3}, 3);
    auto a = base.clone(), b = base.clone();
    Rng r1(5), r2(5);
    data::augment_cloud(a, r1);
    data::augment_cloud(b, r2);
    CHECK(a.numel() == base.numel());
    CHECK(a.to_vector() == b.to_vector());  // same seed, same result
    // jitter is clipped at 0.002 and the translation is small: most points move by < 0.05
    index_t moved_far = 0;
    for (index_t i = 0; i < 4096; ++i) {
      const double d = std::abs(a.at(i, 0) - base.at(i, 0)) + std::abs(a.at(i, 1) - base.at(i, 1));
      if (d > 0.1) ++moved_far;
    }
    CHECK(moved_far < 4096 * 0.45);  // at most the removed (<=10%) and block points (<=33% area)
    // no block, no removal, no noise: only the translation remains
    auto c = base.clone();
    Rng r3(1);
    data::augment_cloud(c, r3, {.jitter_sigma = 0, .remove_points_max = 0, .block_probability = 0});
    const float t0 = c.at(0, 0) - base.at(0, 0);
    for (index_t i = 0; i < 4096; ++i) CHECK(c.at(i, 0) - base.at(i, 0) == doctest::Approx(t0).epsilon(1e-3));
    // remove all points: everything at the translation offset
    auto d = base.clone();
    Rng r4(2);
    data::augment_cloud(d, r4, {.jitter_sigma = 0, .remove_points_max = 1.0, .translation = 0, .block_probability = 0});
    index_t zeros = 0;
    for (index_t i = 0; i < 4096; ++i) zeros += d.at(i, 0) == 0 && d.at(i, 1) == 0 && d.at(i, 2) == 0;
    CHECK(zeros > 0);
  }
  TEST_CASE("batch rotation is a rotation about z shared by the batch") {
    std::vector<Tensor<float>> clouds{testing::random_tensor_f({100, 3}, 1), testing::random_tensor_f({50, 3}, 2)};
    auto orig = clouds[0].clone();
    Rng rng(9);
    data::augment_cloud_batch(clouds, rng, {.flip_x = 0, .flip_y = 0});
    for (index_t i = 0; i < 100; ++i) {
      const double r0 = std::hypot(orig.at(i, 0), orig.at(i, 1)), r1 = std::hypot(clouds[0].at(i, 0), clouds[0].at(i, 1));
      CHECK(r1 == doctest::Approx(r0).epsilon(1e-5));
      CHECK(clouds[0].at(i, 2) == orig.at(i, 2));
    }
    const double a = std::atan2(clouds[0].at(0, 1), clouds[0].at(0, 0)) - std::atan2(orig.at(0, 1), orig.at(0, 0));
    CHECK(std::abs(std::remainder(a, 2 * M_PI)) <= 5.0 * M_PI / 180 + 1e-5);
    std::vector<Tensor<float>> bad{Tensor<float>({4, 2})};
    CHECK_THROWS_AS(data::augment_cloud_batch(bad, rng), ShapeError);
  }
  TEST_CASE("image and mask augmentation: seeded, shape preserved, dropout fills zeros") {
    data::Image8 img(80, 64, 3);
    Rng g(1);
    for (auto& p : img.pixels) p = static_cast<std::uint8_t>(50 + g.below(150));
    auto a = img, b = img;
    Rng r1(7), r2(7);
    data::augment_image(a, r1);
    data::augment_image(b, r2);
    CHECK(a.pixels == b.pixels);
    CHECK(a.width == 80);
    CHECK(a.height == 64);
    auto c = img;
    Rng r3(3);
    data::augment_image(c, r3, {.noise_p = 0, .blur_p = 0, .brightness = 0, .contrast = 0, .saturation = 0, .hue = 0, .dropout_p = 1});
    index_t zeros = 0;
    for (auto p : c.pixels) zeros += p == 0;
    CHECK(zeros >= 3 * 8 * 6);  // at least a scaled 22x32 hole: 22*64/224 x 32*80/320
    data::Image8 mask(80, 64, 1);
    std::fill(mask.pixels.begin(), mask.pixels.end(), 7);
    int changed = 0;
    for (int s = 0; s < 50; ++s) {
      auto m = mask;
      Rng r(static_cast<std::uint64_t>(s));
      data::augment_mask(m, r);
      changed += m.pixels != mask.pixels;
    }
    CHECK(changed > 0);
    CHECK(changed < 25);  // p = 0.2 x 0.5
  }
}
