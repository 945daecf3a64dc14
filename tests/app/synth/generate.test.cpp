#include <doctest/doctest.h>

#include <filesystem>
#include <mssplace/data/oxford.hpp>
#include <mssplace_app/synth/generate.hpp>
#include <set>

#include "support/testing.hpp"

using namespace mssplace;
namespace fs = std::filesystem;

namespace {
std::string tmp(const std::string& name) {
  return (fs::temp_directory_path() / ("mssplace_synth_" + name + "_" + std::to_string(::getpid()))).string();
}
/// relative path -> bytes of every file under root
std::map<std::string, std::string> snapshot(const std::string& root) {
  std::map<std::string, std::string> m;
  for (const auto& e : fs::recursive_directory_iterator(root))
    if (e.is_regular_file()) m[fs::relative(e.path(), root).string()] = io::read_file(e.path().string());
  return m;
}
}  // namespace

TEST_SUITE("synth") {
  TEST_CASE("synth: tiny preset is byte-identical for a seed, whatever the thread count") {
    const std::string a = tmp("a"), b = tmp("b"), c = tmp("c");
    for (const auto& d : {a, b, c}) fs::remove_all(d);
    const auto cfg = synth::preset_config("tiny");
    const int nt = num_threads();
    set_num_threads(1);
    const auto st = synth::generate_dataset(a, cfg, 5);
    set_num_threads(2);
    synth::generate_dataset(b, cfg, 5);
    set_num_threads(nt);
    synth::generate_dataset(c, cfg, 6);
    const auto sa = snapshot(a), sb = snapshot(b), sc = snapshot(c);
    CHECK(static_cast<index_t>(sa.size()) == st.files);
    CHECK(sa.size() == sb.size());
    bool same = true;
    for (const auto& [k, v] : sa) {
      auto it = sb.find(k);
      if (it == sb.end() || it->second != v) {
        same = false;
        MESSAGE("differs: ", k);
        break;
      }
    }
    CHECK(same);
    CHECK(sa.at("train.csv") != sc.at("train.csv"));  // another seed, another world
    CHECK(sa.at("track_00/descriptions/mono_left.csv") != sc.at("track_00/descriptions/mono_left.csv"));
    // an existing output is refused unless overwrite
    CHECK_THROWS_WITH_AS(synth::generate_dataset(a, cfg, 5), doctest::Contains("not empty"), IoError);
    synth::generate_dataset(a, cfg, 5, true);
    CHECK(snapshot(a) == sa);
    for (const auto& d : {a, b, c}) fs::remove_all(d);
  }
  TEST_CASE("synth: the Oxford loader reads every modality of the output") {
    const std::string d = tmp("read");
    fs::remove_all(d);
    const auto cfg = synth::preset_config("tiny");
    const auto st = synth::generate_dataset(d, cfg, 1);
    CHECK(st.train_rows > 0);
    CHECK(st.val_rows > 0);
    CHECK(st.queries > 0);
    CHECK(st.queries < st.test_rows);
    const std::set<int> classes{13, 15, 17, 24, 27, 29, 30, 45, 50, 55};
    for (const char* subset : {"train", "val", "test"}) {
      data::PlaceDatasetOptions o;
      o.subset = subset;
      o.cameras = data::camera_set("A", data::DatasetKind::oxford);
      o.masks = o.texts = true;
      o.image_width = cfg.image_w;
      o.image_height = cfg.image_h;
      data::PlaceDataset ds = data::open_oxford(d, o);
      CHECK(ds.bad_samples().empty());
      const index_t want = std::string(subset) == "train" ? st.train_rows : std::string(subset) == "val" ? st.val_rows : st.test_rows;
      CHECK(ds.size() == want);
      for (index_t i = 0; i < ds.size(); i += 7) {
        data::PlaceSample s = ds.get(i);
        CHECK(s.cloud.shape() == Shape{4096, 3});
        float lo = 1, hi = -1;
        for (index_t k = 0; k < s.cloud.numel(); ++k) lo = std::min(lo, s.cloud[k]), hi = std::max(hi, s.cloud[k]);
        CHECK(lo >= -1.0f);
        CHECK(hi <= 1.0f);
        CHECK(hi - lo > 0.5f);
        CHECK(s.images.size() == 4);
        CHECK(s.images.at("mono_left").shape() == Shape{3, cfg.image_h, cfg.image_w});
        for (const auto& [cam, m] : s.masks)
          for (index_t k = 0; k < m.numel(); k += 13) CHECK(classes.count(static_cast<int>(std::lround(m[k] * 255))) == 1);
        for (const auto& [cam, t] : s.texts) CHECK(t.size() > 5);
      }
    }
    // positions: test rows of different tracks revisit the same places
    data::PlaceDatasetOptions o;
    o.subset = "test";
    o.clouds = o.images = false;
    data::PlaceDataset ds = data::open_oxford(d, o);
    auto u = ds.utms();
    int matched = 0, queries = 0;
    for (index_t i = 0; i < ds.size(); ++i) {
      if (ds.row(i).track != "track_00" || !ds.row(i).in_query) continue;
      ++queries;
      for (index_t j = 0; j < ds.size(); ++j)
        if (ds.row(j).track == "track_01" && std::hypot(u[2 * i] - u[2 * j], u[2 * i + 1] - u[2 * j + 1]) <= 25) {
          ++matched;
          break;
        }
    }
    CHECK(queries > 0);
    CHECK(matched == queries);
    fs::remove_all(d);
  }

  TEST_CASE("synth: a full disk part-way stops with a clear error and leaves no half-written file") {
    const std::string a = tmp("full_a"), b = tmp("full_b");
    for (const auto& d : {a, b}) fs::remove_all(d);
    const auto cfg = synth::preset_config("tiny");
    const auto st = synth::generate_dataset(a, cfg, 5);
    const auto whole = snapshot(a);
    std::string err;
    {
      io::WriteFaultScope disk_full(static_cast<std::int64_t>(st.bytes / 2));  // the disk fills half-way
      try {
        synth::generate_dataset(b, cfg, 5);
      } catch (const IoError& e) {
        err = e.what();
      }
    }
    CHECK(err.find("write failed: No space left on device") != std::string::npos);
    const auto part = snapshot(b);
    CHECK(!part.empty());
    CHECK(part.size() < whole.size());
    CHECK(!part.count("synth_meta.json"));  // written last: its absence marks an unfinished output
    for (const auto& [k, v] : part) {
      CHECK_MESSAGE(k.find(".tmp.") == std::string::npos, "temporary left behind: ", k);
      CHECK_MESSAGE((whole.count(k) && whole.at(k) == v), "half-written or foreign file: ", k);
    }
    for (const auto& d : {a, b}) fs::remove_all(d);
  }
}
