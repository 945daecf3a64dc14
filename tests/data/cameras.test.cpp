#include <doctest/doctest.h>

#include <mssplace/data/cameras.hpp>

using namespace mssplace;
using namespace mssplace::data;
using V = std::vector<std::string>;

TEST_SUITE("data") {
  TEST_CASE("cameras: setups of the paper's table") {
    CHECK(camera_set("F", DatasetKind::oxford) == V{"stereo_centre"});
    CHECK(camera_set("F+B", DatasetKind::oxford) == V{"stereo_centre", "mono_rear"});
    CHECK(camera_set("L+R", DatasetKind::oxford) == V{"mono_left", "mono_right"});
    CHECK(camera_set("a", DatasetKind::oxford).size() == 4);
    CHECK(camera_set("F", DatasetKind::nclt) == V{"Cam5"});
    CHECK(camera_set("F+B", DatasetKind::nclt) == V{"Cam5", "Cam2"});
    CHECK(camera_set("L+R", DatasetKind::nclt) == V{"Cam1", "Cam4"});
    CHECK(camera_set("A", DatasetKind::nclt) == V{"Cam1", "Cam2", "Cam3", "Cam4", "Cam5"});
    CHECK(camera_set("mono_left, mono_rear", DatasetKind::oxford) == V{"mono_left", "mono_rear"});
  }
  TEST_CASE("cameras: unknown names list the valid ones") {
    try {
      camera_set("Cam0", DatasetKind::nclt);
      FAIL("no error");
    } catch (const ValueError& e) {
      CHECK(std::string(e.what()) == "unknown NCLT camera 'Cam0' (valid: Cam1, Cam2, Cam3, Cam4, Cam5)");
    }
    CHECK_THROWS_AS(camera_set("stereo_centre,Cam1", DatasetKind::oxford), ValueError);
  }
}
