#include <doctest/doctest.h>

#include <map>
#include <mssplace/io/csv.hpp>

#include "support/testing.hpp"

using namespace mssplace;
using namespace mssplace::io;

TEST_SUITE("io") {
  TEST_CASE("csv: pandas-style file with an index column and quoted fields") {
    const std::string text =
        ",track,pointcloud,northing,in_query\n"
        "0,run_a,1400000000000000,5735712.768124,True\n"
        "1,\"run, b\",1400000001000000,-3.5e2,False\r\n"
        "2,\"say \"\"hi\"\"\",7,1,1";
    CsvTable t = parse_csv(text, "mem.csv");
    REQUIRE(t.size() == 3);
    CHECK(t.header()[0] == "");
    CHECK(t.at(1, "track") == "run, b");
    CHECK(t.at(2, "track") == "say \"hi\"");
    CHECK(t.number(0, t.column("northing")) == doctest::Approx(5735712.768124));
    CHECK(t.number(1, t.column("northing")) == -350.0);
    CHECK(t.boolean(0, t.column("in_query")));
    CHECK(!t.boolean(1, t.column("in_query")));
    CHECK(t.boolean(2, t.column("in_query")));
  }
  TEST_CASE("csv: round trip through format_csv") {
    std::vector<std::string> h{"timestamp", "description"};
    std::vector<std::vector<std::string>> rows{{"1", "a red building, two trees"}, {"2", "a \"quoted\" word\nand a line"}};
    CsvTable t = parse_csv(format_csv(h, rows), "rt.csv");
    REQUIRE(t.size() == 2);
    CHECK(t.at(0, 1) == rows[0][1]);
    CHECK(t.at(1, 1) == rows[1][1]);
  }
  TEST_CASE("csv: errors name the file and the problem") {
    auto msg = [](auto f) {
      try {
        f();
      } catch (const IoError& e) {
        return std::string(e.what());
      }
      return std::string("no error");
    };
    CHECK(msg([] { parse_csv("a,b\n1,2,3\n", "x.csv"); }).find("x.csv: line 2 has 3 fields") != std::string::npos);
    CHECK(msg([] { parse_csv("a,b\n\"1,2\n", "q.csv"); }).find("q.csv: unterminated") != std::string::npos);
    CHECK(msg([] { parse_csv("", "e.csv"); }).find("e.csv: empty") != std::string::npos);
    CsvTable t = parse_csv("track,northing\nr,abc\n", "n.csv");
    CHECK(msg([&] { t.column("easting"); }).find("n.csv: missing column 'easting'") != std::string::npos);
    CHECK(msg([&] { t.number(0, 1); }).find("n.csv: line 2, column 'northing': 'abc' is not a finite number") !=
          std::string::npos);
    CHECK(msg([] { read_csv("/nonexistent/dir/file.csv"); }).find("/nonexistent/dir/file.csv: cannot open") !=
          std::string::npos);
  }
  TEST_CASE("csv: real PointNetVLAD Oxford evaluation locations (../shared/data)") {
    const std::string root = testing::shared_data("pointnetvlad_oxford_eval_csv");
    if (root.empty()) {
      MESSAGE("skipped: ../shared/data/pointnetvlad_oxford_eval_csv is absent");
      return;
    }
    CsvTable db = read_csv(root + "/evaluation_database.csv");
    CHECK(db.size() == 9492);
    const int cn = db.column("northing"), ce = db.column("easting");
    std::map<std::string, int> per_run;
    for (std::size_t r = 0; r < db.size(); ++r) {
      ++per_run[db.at(r, "run")];
      const double n = db.number(r, cn), e = db.number(r, ce);
      CHECK(n > 5.73e6);
      CHECK(n < 5.74e6);
      CHECK(e > 6.1e5);
      CHECK(e < 6.3e5);
    }
    CHECK(per_run.size() == 23);
    for (const auto& [run, n] : per_run) {
      CHECK(n >= 347);
      CHECK(n <= 445);
      CsvTable one = read_csv(root + "/benchmark_datasets/oxford/" + run + "/pointcloud_locations_20m.csv");
      CHECK(static_cast<int>(one.size()) == n);
      CHECK(one.has("timestamp"));
    }
  }
}
