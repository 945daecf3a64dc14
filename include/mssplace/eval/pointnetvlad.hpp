#pragma once
// The PointNetVLAD Oxford benchmark split (mssplace-reference.md §9.1), turned
// into OpenPlaceRecognition-style CSVs (§9.2):
//  * test.csv: every row of `<run>/pointcloud_locations_20m.csv` of the 23
//    evaluation runs (database = all submaps of a run), with in_query = the
//    submap lies inside one of the region boxes P1..P4 (strict, 150 m half
//    width, written as MLM's check_in_test_set: P - w < x < P + w);
//  * train.csv: the out-of-box rows of `<run>/pointcloud_locations_20m_10overlap.csv`
//    of the training runs: all run folders in sorted order except the last one
//    (MLM generate_training_tuples_baseline.py; with a partial copy, "the last"
//    is the last folder present, exactly what that script would do on it).
// The evaluation runs are named, not indexed (the reference's sorted-folder
// indices [5, 6, 7, 9, ..., 44] of the full 45-folder benchmark), so a partial
// copy still gets the right runs. Columns: pandas index (empty header), track,
// pointcloud (timestamp), northing, easting[, in_query]; the coordinates are
// copied as written in the source CSVs (no reformatting).
#include <algorithm>
#include <array>
#include <filesystem>
#include <string>
#include <vector>

#include "mssplace/core/shape.hpp"
#include "mssplace/io/atomic_file.hpp"
#include "mssplace/io/csv.hpp"

namespace mssplace::eval {

struct RegionBox {
  double northing, easting;
};
/// P1..P4 of the PointNetVLAD split; half width 150 m in both axes.
inline constexpr std::array<RegionBox, 4> pointnetvlad_boxes{{{5735712.768124, 620084.402381},
                                                              {5735611.299219, 620540.270327},
                                                              {5735237.358209, 620543.094379},
                                                              {5734749.303802, 619932.693364}}};
inline constexpr double pointnetvlad_box_half_width = 150.0;

/// True when (northing, easting) is inside one of the test region boxes (strict).
inline bool pointnetvlad_in_test_region(double northing, double easting) {
  const double w = pointnetvlad_box_half_width;
  for (const auto& p : pointnetvlad_boxes)
    if (p.northing - w < northing && northing < p.northing + w && p.easting - w < easting && easting < p.easting + w)
      return true;
  return false;
}

/// The 23 evaluation runs (sorted-folder indices 5, 6, 7, 9..19, 22, 24, 31..33, 38, 39, 43, 44).
inline const std::vector<std::string>& pointnetvlad_eval_runs() {
  static const std::vector<std::string> runs{
      "2014-11-14-16-34-33", "2014-11-18-13-20-12", "2014-12-02-15-30-08", "2014-12-09-13-21-02",
      "2014-12-10-18-10-50", "2014-12-12-10-45-15", "2014-12-16-09-14-09", "2014-12-16-18-44-24",
      "2015-02-03-08-45-10", "2015-02-10-11-58-05", "2015-02-13-09-16-26", "2015-02-17-14-42-12",
      "2015-03-10-14-18-10", "2015-03-17-11-08-44", "2015-05-19-14-06-38", "2015-06-09-15-06-29",
      "2015-08-12-15-04-18", "2015-08-13-16-02-58", "2015-08-14-14-54-57", "2015-08-28-09-50-22",
      "2015-10-30-13-52-14", "2015-11-12-11-22-05", "2015-11-13-10-28-08"};
  return runs;
}

struct PointNetVladSplit {
  std::vector<std::string> test_header{"", "track", "pointcloud", "northing", "easting", "in_query"};
  std::vector<std::string> train_header{"", "track", "pointcloud", "northing", "easting"};
  std::vector<std::vector<std::string>> test_rows, train_rows;
  std::vector<std::string> eval_runs_found, eval_runs_missing, train_runs, runs_without_train_csv;
  index_t num_queries = 0;
  index_t missing_test_clouds = 0, missing_train_clouds = 0;  ///< listed submaps whose .bin is absent
};

namespace detail {
inline std::filesystem::path pointnetvlad_oxford_dir(const std::filesystem::path& root) {
  namespace fs = std::filesystem;
  if (fs::is_directory(root / "oxford")) return root / "oxford";
  // Accept the oxford folder itself.
  MSSPLACE_CHECK(fs::is_directory(root), IoError, root.string(), ": not a directory");
  for (const auto& e : fs::directory_iterator(root))
    if (e.is_directory() && fs::exists(e.path() / "pointcloud_locations_20m.csv")) return root;
  fail<IoError>(root.string(), ": no oxford/ folder (expected BENCHMARK_DATASETS/oxford/<run>/pointcloud_locations_20m.csv)");
}

/// Rows of a location CSV: (timestamp, northing text, easting text, northing, easting).
struct LocationRow {
  std::string timestamp, northing_text, easting_text;
  double northing, easting;
};
inline std::vector<LocationRow> read_locations(const std::filesystem::path& file) {
  const io::CsvTable t = io::read_csv(file.string());
  const int ct = t.column("timestamp"), cn = t.column("northing"), ce = t.column("easting");
  std::vector<LocationRow> out;
  out.reserve(t.size());
  for (std::size_t r = 0; r < t.size(); ++r) {
    const std::string& ts = t.at(r, ct);
    MSSPLACE_CHECK(!ts.empty() && std::all_of(ts.begin(), ts.end(), [](char c) { return c >= '0' && c <= '9'; }),
                   IoError, file.string(), ": line ", r + 2, ": timestamp '", ts, "' is not an integer");
    out.push_back({ts, t.at(r, cn), t.at(r, ce), t.number(r, cn), t.number(r, ce)});
  }
  return out;
}
}  // namespace detail

/// Builds both tables from BENCHMARK_DATASETS (or its oxford/ folder). Throws IoError when no run is usable.
inline PointNetVladSplit make_pointnetvlad_split(const std::filesystem::path& root) {
  namespace fs = std::filesystem;
  const fs::path oxford = detail::pointnetvlad_oxford_dir(root);
  std::vector<std::string> folders;
  for (const auto& e : fs::directory_iterator(oxford))
    if (e.is_directory()) folders.push_back(e.path().filename().string());
  std::sort(folders.begin(), folders.end());
  PointNetVladSplit s;
  index_t test_index = 0, train_index = 0;
  for (const auto& run : pointnetvlad_eval_runs()) {
    const fs::path csv = oxford / run / "pointcloud_locations_20m.csv";
    if (!fs::exists(csv)) {
      s.eval_runs_missing.push_back(run);
      continue;
    }
    s.eval_runs_found.push_back(run);
    const fs::path clouds = oxford / run / "pointcloud_20m";
    const bool have_dir = fs::is_directory(clouds);
    for (const auto& r : detail::read_locations(csv)) {
      const bool q = pointnetvlad_in_test_region(r.northing, r.easting);
      s.num_queries += q;
      if (!have_dir || !fs::exists(clouds / (r.timestamp + ".bin"))) ++s.missing_test_clouds;
      s.test_rows.push_back({std::to_string(test_index++), run, r.timestamp, r.northing_text, r.easting_text,
                             q ? "True" : "False"});
    }
  }
  // Training: all folders but the last (sorted), out-of-box rows of the 10-overlap CSV.
  for (std::size_t f = 0; f + 1 < folders.size(); ++f) {
    const std::string& run = folders[f];
    const fs::path csv = oxford / run / "pointcloud_locations_20m_10overlap.csv";
    if (!fs::exists(csv)) {
      s.runs_without_train_csv.push_back(run);
      continue;
    }
    s.train_runs.push_back(run);
    const fs::path clouds = oxford / run / "pointcloud_20m_10overlap";
    const bool have_dir = fs::is_directory(clouds);
    for (const auto& r : detail::read_locations(csv)) {
      if (pointnetvlad_in_test_region(r.northing, r.easting)) continue;
      if (!have_dir || !fs::exists(clouds / (r.timestamp + ".bin"))) ++s.missing_train_clouds;
      s.train_rows.push_back({std::to_string(train_index++), run, r.timestamp, r.northing_text, r.easting_text});
    }
  }
  if (!folders.empty()) {
    const fs::path last = oxford / folders.back() / "pointcloud_locations_20m_10overlap.csv";
    if (!fs::exists(last)) s.runs_without_train_csv.push_back(folders.back() + " (last folder, never used for training)");
  }
  MSSPLACE_CHECK(!s.test_rows.empty() || !s.train_rows.empty(), IoError, oxford.string(),
                 ": no evaluation run with pointcloud_locations_20m.csv and no training run with "
                 "pointcloud_locations_20m_10overlap.csv");
  return s;
}

/// Writes test.csv and/or train.csv (whichever has rows) into out_dir, atomically.
inline std::vector<std::string> write_pointnetvlad_split(const PointNetVladSplit& s, const std::filesystem::path& out_dir) {
  std::filesystem::create_directories(out_dir);
  std::vector<std::string> written;
  if (!s.test_rows.empty()) {
    const auto p = (out_dir / "test.csv").string();
    io::write_file_atomic(p, io::format_csv(s.test_header, s.test_rows));
    written.push_back(p);
  }
  if (!s.train_rows.empty()) {
    const auto p = (out_dir / "train.csv").string();
    io::write_file_atomic(p, io::format_csv(s.train_header, s.train_rows));
    written.push_back(p);
  }
  return written;
}

}  // namespace mssplace::eval
