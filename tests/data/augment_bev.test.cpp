// BEV augmentations: the warp's geometry (identity, quarter turn, shift), point dropout, seeding.
#include <doctest/doctest.h>

#include <mssplace/data/augment_bev.hpp>
#include <numbers>

using namespace mssplace;

namespace {
data::Image8 dot(int w, int h, int x, int y, std::uint8_t v = 200) {
  data::Image8 img(w, h, 1);
  img.at(y, x) = v;
  return img;
}
}  // namespace

TEST_CASE("augment_bev: warp identity, quarter turn about the centre and shift") {
  const auto img = dot(7, 7, 5, 3);
  CHECK(data::warp_bev(img, 0, 0, 0).pixels == img.pixels);
  // +90 degrees (counter-clockwise on screen, y down): (dx, dy) = (2, 0) from the centre goes to (0, -2)
  const auto r = data::warp_bev(img, std::numbers::pi / 2, 0, 0);
  CHECK(r.at(1, 3) == 200);
  int nonzero = 0;
  for (auto v : r.pixels) nonzero += v != 0;
  CHECK(nonzero == 1);
  // four quarter turns give the image back
  auto q = img;
  for (int k = 0; k < 4; ++k) q = data::warp_bev(q, std::numbers::pi / 2, 0, 0);
  CHECK(q.pixels == img.pixels);
  const auto s = data::warp_bev(img, 0, -2, 1);
  CHECK(s.at(4, 3) == 200);
  // half a pixel: the value splits bilinearly between two pixels
  const auto h = data::warp_bev(img, 0, 0.5, 0);
  CHECK(h.at(3, 5) == 100);
  CHECK(h.at(3, 6) == 100);
}

TEST_CASE("augment_bev: point dropout and seeding") {
  data::Image8 img(20, 20, 1);
  for (std::size_t i = 0; i < img.pixels.size(); i += 3) img.pixels[i] = 50;
  Rng a(1);
  auto all = img;
  data::drop_points(all, 1.0, a);
  for (auto v : all.pixels) CHECK(v == 0);
  auto none = img;
  data::drop_points(none, 0.0, a);
  CHECK(none.pixels == img.pixels);
  auto half = img;
  data::drop_points(half, 0.5, a);
  int kept = 0, total = 0;
  for (std::size_t i = 0; i < img.pixels.size(); ++i) total += img.pixels[i] != 0, kept += half.pixels[i] != 0;
  CHECK(kept > total / 4);
  CHECK(kept < 3 * total / 4);
  auto x = img, y = img;
  Rng r1(7), r2(7);
  data::augment_bev(x, r1);
  data::augment_bev(y, r2);
  CHECK(x.pixels == y.pixels);
  CHECK(x.pixels != img.pixels);
}
