#include <doctest/doctest.h>

#include <filesystem>
#include <fstream>
#include <mssplace/eval/pointnetvlad.hpp>
#include <mssplace/eval/report.hpp>
#include <mssplace/io/csv.hpp>

#include "support/testing.hpp"

using namespace mssplace;
using namespace mssplace::eval;
using io::format_csv;
using io::parse_csv;
using io::read_csv;
namespace fs = std::filesystem;

namespace {
fs::path scratch(const std::string& name) {
  auto p = fs::temp_directory_path() / ("mssplace_eval_test_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(p);
  fs::create_directories(p);
  return p;
}
void write(const fs::path& p, const std::string& text) {
  fs::create_directories(p.parent_path());
  std::ofstream(p) << text;
}
}  // namespace

TEST_SUITE("eval") {
  TEST_CASE("CSV reader: pandas index column, quotes, CRLF, errors with file and line") {
    auto t = parse_csv(",track,note,x\r\n0,a,\"x, \"\"y\"\"\",1.5\r\n\r\n1,b,,2\n", "t.csv");
    CHECK(t.header() == std::vector<std::string>{"", "track", "note", "x"});
    REQUIRE(t.size() == 2u);
    CHECK(t.at(0, 2) == "x, \"y\"");
    CHECK(t.at(1, 2) == "");
    CHECK(t.number(0, 3) == 1.5);
    CHECK(t.find("missing") == -1);
    CHECK_THROWS_WITH_AS(t.column("northing"), doctest::Contains("t.csv: missing column 'northing'"), IoError);
    CHECK_THROWS_WITH_AS(parse_csv("a,b\n1\n", "f.csv"), doctest::Contains("f.csv: line 2 has 1 fields"), IoError);
    CHECK_THROWS_AS(parse_csv("a\n\"open\n", "f.csv"), IoError);
    CHECK_THROWS_AS(parse_csv("", "f.csv"), IoError);
    auto bad = parse_csv("x,b\nabc,maybe\nnan,1\n");
    CHECK_THROWS_WITH_AS(bad.number(0, 0), doctest::Contains("line 2"), IoError);
    CHECK_THROWS_AS(bad.number(1, 0), IoError);
    CHECK_THROWS_AS(bad.boolean(0, 1), IoError);
    CHECK(bad.boolean(1, 1));
    CHECK(format_csv({"", "a"}, {{"0", "x,y"}}) == ",a\n0,\"x,y\"\n");
  }

  TEST_CASE("load_places: in_query spellings, absent in_query means all queries, missing columns") {
    auto t = parse_csv(",track,northing,easting,in_query\n0,a,1,2,True\n1,a,3,4,false\n2,b,5,6,1\n3,b,7,8,0\n");
    auto p = load_places(t);
    REQUIRE(p.size() == 4);
    CHECK(p[0].in_query);
    CHECK(!p[1].in_query);
    CHECK(p[2].in_query);
    CHECK(!p[3].in_query);
    CHECK(p[3].easting == 8);
    auto all = load_places(parse_csv("track,northing,easting\na,1,2\n"));
    CHECK(all[0].in_query);
    CHECK_THROWS_AS(load_places(parse_csv("track,northing\na,1\n")), IoError);
    CHECK_THROWS_AS(load_places(parse_csv("track,northing,easting,in_query\na,1,2,yes\n")), IoError);
  }

  TEST_CASE("region boxes: strict, 150 m half width") {
    const auto& p1 = pointnetvlad_boxes[0];
    CHECK(pointnetvlad_in_test_region(p1.northing, p1.easting));
    CHECK(pointnetvlad_in_test_region(p1.northing + 149.9, p1.easting - 149.9));
    CHECK(!pointnetvlad_in_test_region(p1.northing + 150.0, p1.easting));
    CHECK(!pointnetvlad_in_test_region(p1.northing, p1.easting - 150.0));
    CHECK(!pointnetvlad_in_test_region(0, 0));
  }

  TEST_CASE("prepare pointnetvlad on a synthetic partial benchmark (train and test)") {
    auto root = scratch("pnv");
    const auto& p1 = pointnetvlad_boxes[0];
    char in_box[96], out_box[96];
    std::snprintf(in_box, sizeof in_box, "%.6f,%.6f", p1.northing + 10, p1.easting);
    std::snprintf(out_box, sizeof out_box, "%.6f,%.6f", p1.northing + 1000, p1.easting);
    const std::string hdr = "timestamp,northing,easting\n";
    // One evaluation run (with its 20 m CSV and one of its two clouds), two extra training-only runs.
    write(root / "oxford/2014-11-14-16-34-33/pointcloud_locations_20m.csv",
          hdr + "100," + in_box + "\n101," + out_box + "\n");
    write(root / "oxford/2014-11-14-16-34-33/pointcloud_20m/100.bin", "");
    write(root / "oxford/2014-11-14-16-34-33/pointcloud_locations_20m_10overlap.csv",
          hdr + "200," + in_box + "\n201," + out_box + "\n");
    write(root / "oxford/2014-05-19-13-20-57/pointcloud_locations_20m_10overlap.csv", hdr + "300," + out_box + "\n");
    write(root / "oxford/2099-01-01-00-00-00/pointcloud_locations_20m_10overlap.csv", hdr + "400," + out_box + "\n");
    auto s = make_pointnetvlad_split(root);
    CHECK(s.eval_runs_found == std::vector<std::string>{"2014-11-14-16-34-33"});
    CHECK(s.eval_runs_missing.size() == 22);
    REQUIRE(s.test_rows.size() == 2);
    CHECK(s.test_rows[0][0] == "0");
    CHECK(s.test_rows[0][1] == "2014-11-14-16-34-33");
    CHECK(s.test_rows[0][2] == "100");
    CHECK(s.test_rows[0][3] + "," + s.test_rows[0][4] == std::string(in_box));  // copied verbatim
    CHECK(s.test_rows[0][5] == "True");
    CHECK(s.test_rows[1][5] == "False");
    CHECK(s.num_queries == 1);
    CHECK(s.missing_test_clouds == 1);
    // Training: sorted folders minus the last (2099-...), in-box rows dropped.
    CHECK(s.train_runs == std::vector<std::string>{"2014-05-19-13-20-57", "2014-11-14-16-34-33"});
    REQUIRE(s.train_rows.size() == 2);
    CHECK(s.train_rows[0][2] == "300");
    CHECK(s.train_rows[1][2] == "201");
    auto written = write_pointnetvlad_split(s, root / "out");
    CHECK(written.size() == 2);
    auto test = read_csv((root / "out/test.csv").string());
    CHECK(test.header() == s.test_header);
    auto places = load_places(test);
    CHECK(places[0].in_query);
    CHECK(places[0].northing == doctest::Approx(p1.northing + 10));
    CHECK_THROWS_AS(make_pointnetvlad_split(root / "nothing"), IoError);
    fs::remove_all(root);
  }

  TEST_CASE("prepare pointnetvlad on the real evaluation locations (../shared/data)") {
    const std::string base = testing::shared_data("pointnetvlad_oxford_eval_csv");
    if (base.empty()) {
      MESSAGE("skipped: ../shared/data/pointnetvlad_oxford_eval_csv is absent");
      return;
    }
    auto s = make_pointnetvlad_split(base + "/benchmark_datasets");
    CHECK(s.eval_runs_found.size() == 23);
    CHECK(s.eval_runs_missing.empty());
    CHECK(s.test_rows.size() == 9492);
    CHECK(s.num_queries == 3030);
    CHECK(s.train_rows.empty());  // the 10-overlap CSVs are not in the shared copy
    // Same rows, same order as evaluation_database.csv (the original pickles' order).
    auto ref = read_csv(base + "/evaluation_database.csv");
    REQUIRE(ref.size() == 9492u);
    const int cr = ref.column("run"), cn = ref.column("northing"), ce = ref.column("easting"), cf = ref.column("file");
    index_t same = 0;
    for (std::size_t i = 0; i < ref.size(); ++i) {
      const auto& row = s.test_rows[i];
      same += row[1] == ref.at(i, cr) && row[3] == ref.at(i, cn) && row[4] == ref.at(i, ce) &&
              ref.at(i, cf).find(row[2] + ".bin") != std::string::npos;
    }
    CHECK(same == 9492);
  }
}
