#include <doctest/doctest.h>

#include <mssplace_app/synth/track.hpp>

using namespace mssplace;
using namespace mssplace::synth;

TEST_SUITE("synth") {
  TEST_CASE("scene: rays hit boxes, cylinders, spheres, the ground and the sky") {
    Scene s;
    s.gx0 = -50;
    s.gy0 = -50;
    s.gw = s.gh = 200;
    s.ground.assign(200 * 200, Ground::road);
    Object box;
    box.x0 = 10, box.x1 = 12, box.y0 = -1, box.y1 = 1, box.z0 = 0, box.z1 = 5;
    Object cyl;
    cyl.prim = Prim::cylinder;
    cyl.cx = 0, cyl.cy = 10, cyl.r = 0.5f, cyl.z0 = 0, cyl.z1 = 4;
    Object sph;
    sph.prim = Prim::sphere;
    sph.cx = -20, sph.cy = 0, sph.cz = 2, sph.r = 1;
    s.objects = {box, cyl, sph};
    s.build_index();
    const Vec3 o{0, 0, 2};
    Hit h = s.trace(o, {1, 0, 0}, 100);
    CHECK(h.object == 0);
    CHECK(h.t == doctest::Approx(10));
    CHECK(h.n.x == -1.0f);
    h = s.trace(o, {0, 1, 0}, 100);
    CHECK(h.object == 1);
    CHECK(h.t == doctest::Approx(9.5));
    h = s.trace(o, {-1, 0, 0}, 100);
    CHECK(h.object == 2);
    CHECK(h.t == doctest::Approx(19));
    h = s.trace(o, normalized({0, -1, -1}), 100);
    CHECK(h.object == -1);
    CHECK(h.t == doctest::Approx(2 * std::sqrt(2.0f)));
    CHECK(s.trace(o, {0, 0, 1}, 100).object == -2);
    CHECK(s.trace(o, {1, 0, 0}, 5).object == -2);  // beyond tmax
    // over the box top: the ray going down at x = 11 hits the roof
    h = s.trace({11, 0, 10}, {0, 0, -1}, 100);
    CHECK(h.object == 0);
    CHECK(h.t == doctest::Approx(5));
    CHECK(h.n.z == 1.0f);
  }
  TEST_CASE("world: the route is a closed loop on the grid, tracks drive in the right lane") {
    const WorldConfig cfg = preset_config("tiny");
    const World w = make_world(cfg, 3);
    CHECK(w.route.size() == static_cast<std::size_t>(cfg.grid_x * cfg.grid_y));
    CHECK(w.route_length == doctest::Approx(cfg.grid_x * cfg.grid_y * cfg.block));
    for (std::size_t k = 0; k < w.route.size(); ++k) {
      const auto& a = w.route[k];
      const auto& b = w.route[(k + 1) % w.route.size()];
      CHECK(std::hypot(b[0] - a[0], b[1] - a[1]) == doctest::Approx(cfg.block));
    }
    CHECK(!w.base.objects.empty());
    CHECK(!w.trees.empty());
    CHECK(!w.cars.empty());
    TrackConditions c = make_conditions(w, 0, 3);
    c.lateral_amp = 0;
    c.heading_amp = 0;
    const VehiclePose p = drive_at(w, c, 20);  // first leg goes along +x: the right lane is at y = -1.75
    CHECK(p.x == doctest::Approx(20));
    CHECK(p.y == doctest::Approx(-1.75));
    CHECK(p.heading == doctest::Approx(0));
    CHECK_THROWS_AS(preset_config("huge"), ValueError);
  }
}
