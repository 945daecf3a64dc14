#include <doctest/doctest.h>

#include <mssplace_app/synth/text.hpp>
#include <set>

using namespace mssplace;
using namespace mssplace::synth;

TEST_SUITE("synth") {
  TEST_CASE("text: descriptions name what the camera sees, with varied phrasing") {
    CameraFrame f;
    f.image = data::Image8(80, 64, 3);
    std::vector<Entity> ents{{Kind::building, 0, 3}, {Kind::trunk, 0, 0}, {Kind::trunk, 0, 0}, {Kind::car, 0, 0},
                             {Kind::building, 1, 2}};
    f.visible[0] = {900, 0.2, 10};  // red three-storey building on the left
    f.visible[1] = {80, 0.5, 15};
    f.visible[2] = {70, 0.6, 20};
    f.visible[3] = {200, 0.8, 6};   // white car
    f.visible[4] = {10, 0.9, 40};   // too small to mention
    std::set<std::string> seen;
    for (std::uint64_t s = 0; s < 40; ++s) {
      Rng rng(s);
      const std::string t = describe_view(f, ents, 0, rng);
      CHECK(t.find("red") != std::string::npos);
      CHECK((t.find("three-storey") != std::string::npos || t.find("three floors") != std::string::npos));
      CHECK(t.find("left") != std::string::npos);
      CHECK(t.find("two trees") != std::string::npos);
      CHECK(t.find("a parked white car") != std::string::npos);
      CHECK(t.find("orange") == std::string::npos);
      seen.insert(t);
    }
    CHECK(seen.size() > 5);
    Rng rng(1);
    CHECK(describe_view(f, ents, 2, rng).find("bare trees") != std::string::npos);  // winter
    CameraFrame empty;
    empty.image = data::Image8(80, 64, 3);
    CHECK(!describe_view(empty, ents, 0, rng).empty());
    // articles: "an orange ..." never "a orange"
    f.visible.clear();
    f.visible[4] = {900, 0.5, 10};
    for (std::uint64_t s = 0; s < 20; ++s) {
      Rng r2(s);
      CHECK(describe_view(f, ents, 0, r2).find("a orange") == std::string::npos);
    }
  }

  TEST_CASE("text: vagueness leaves details out, never invents them") {
    CameraFrame f;
    f.image = data::Image8(80, 64, 3);
    std::vector<Entity> ents{{Kind::building, 0, 3}, {Kind::trunk, 0, 0}, {Kind::trunk, 0, 0}, {Kind::car, 0, 0}};
    f.visible[0] = {900, 0.2, 10};  // red three-storey building on the left
    f.visible[1] = {80, 0.5, 15};
    f.visible[2] = {70, 0.6, 20};
    f.visible[3] = {200, 0.8, 6};   // white car
    int with_colour = 0, with_storeys = 0, with_car = 0, n = 200;
    std::set<std::string> seen;
    for (int s = 0; s < n; ++s) {
      Rng rng(static_cast<std::uint64_t>(s));
      const std::string t = describe_view(f, ents, 0, rng, 0.012, 0.7);
      with_colour += t.find("red") != std::string::npos;
      with_storeys += t.find("three") != std::string::npos;
      with_car += t.find("car") != std::string::npos;
      CHECK((t.find("building") != std::string::npos || t.find("house") != std::string::npos ||
             t.find("block") != std::string::npos));  // the building itself is always named
      CHECK(t.find("orange") == std::string::npos);
      CHECK(t.find("four") == std::string::npos);
      seen.insert(t);
    }
    // expected shares 1 - 0.7 w: colour 0.44, storeys 0.30, car 0.65
    CHECK(with_colour > n / 4);
    CHECK(with_colour < 3 * n / 4);
    CHECK(with_storeys < n / 2);
    CHECK(with_car > n / 3);
    CHECK(with_car < 9 * n / 10);
    CHECK(seen.size() > 20);
  }
}
