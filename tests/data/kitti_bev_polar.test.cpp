// Polar resampling of BEV images: cell means, and a quarter turn of the image is a circular
// shift of the sectors (what makes the bev model heading-invariant).
#include <doctest/doctest.h>

#include <mssplace/data/augment_bev.hpp>
#include <mssplace/data/kitti_bev_polar.hpp>
#include <numbers>

using namespace mssplace;

TEST_CASE("kitti_bev_polar: a uniform image gives uniform cells, every cell filled") {
  data::Image8 img(31, 31, 1);
  for (auto& v : img.pixels) v = 51;
  const auto t = data::bev_to_polar(img, 8, 16);
  CHECK(t.shape() == Shape{1, 8, 16});
  for (index_t i = 0; i < t.numel(); ++i) CHECK(t[i] == doctest::Approx(0.2));
  CHECK_THROWS_AS(data::bev_to_polar(data::Image8(31, 31, 3), 8, 16), ShapeError);
}

TEST_CASE("kitti_bev_polar: a quarter turn shifts the sectors by a quarter") {
  Rng rng(3);
  data::Image8 img(41, 41, 1);
  for (auto& v : img.pixels) v = rng.uniform() < 0.2 ? static_cast<std::uint8_t>(rng.below(255) + 1) : 0;
  const int R = 10, S = 32;
  const auto a = data::bev_to_polar(img, R, S);
  const auto b = data::bev_to_polar(data::warp_bev(img, std::numbers::pi / 2, 0, 0), R, S);
  int same = 0;
  for (int r = 0; r < R; ++r)
    for (int s = 0; s < S; ++s) same += std::abs(b.at(0, r, (s + S / 4) % S) - a.at(0, r, s)) < 1e-6f;
  CHECK(same >= 0.95 * R * S);  // pixel centres exactly on a sector border may fall either side
}
