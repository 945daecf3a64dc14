#pragma once
// generate_dataset: renders the synthetic world into the OpenPlaceRecognition
// Oxford layout (reference §9.2), which data::open_oxford reads unchanged:
//   <out>/train.csv, val.csv, test.csv   (index, track, pointcloud, northing, easting,
//                                         stereo_centre, mono_left, mono_rear, mono_right[, in_query])
//   <out>/<track>/pointcloud_20m_10overlap/<ts>.bin   train/val keyframes (every train_spacing m)
//   <out>/<track>/pointcloud_20m/<ts>.bin             test keyframes (every test_spacing m)
//   <out>/<track>/images_small/<cam>/<ts>.png         RGB, image_w x image_h
//   <out>/<track>/segmentation_masks_small/<cam>/<ts>.png  uint8 class ids
//   <out>/<track>/descriptions/<cam>.csv              timestamp, description
//   <out>/synth_meta.json                             preset, seed, sizes, classes, track conditions
// Splits: train = out-of-box keyframes of tracks 0..T-2; val = out-of-box
// keyframes of the last track; test = all test keyframes of every track, with
// in_query = inside a test box (as PointNetVLAD's region split).
// Deterministic: every keyframe has its own Rng seeded from (seed, track,
// keyframe); keyframes render in parallel but each writes only its own files,
// so the same seed gives byte-identical files for any thread count.
#include <fcntl.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "mssplace/core/parallel.hpp"
#include "mssplace/data/cloud_io.hpp"
#include "mssplace/data/image_io.hpp"
#include "mssplace/data/loader.hpp"
#include "mssplace/io/csv.hpp"
#include "mssplace_app/synth/render.hpp"
#include "mssplace_app/synth/text.hpp"

namespace mssplace::synth {

struct SynthStats {
  index_t train_rows = 0, val_rows = 0, test_rows = 0, queries = 0, files = 0;
  std::uint64_t bytes = 0;
  double seconds = 0;
};

namespace detail {
/// Atomic write without a per-file fsync: a dataset is thousands of files and
/// one fsync costs milliseconds here, so generate_dataset syncs the file system
/// once at the end instead.
inline void write_file_nosync(const std::string& path, const std::string& bytes) {
  io::write_file_atomic(path, bytes, {.fsync = false});
}

struct Keyframe {
  int track;
  bool test;
  float s;
  VehiclePose pose;
  long long ts;
  bool in_box;
};

inline std::string fmt6(double v) {
  char b[64];
  std::snprintf(b, sizeof b, "%.6f", v);
  return b;
}
}  // namespace detail

inline std::string track_name(int t) {
  char b[32];
  std::snprintf(b, sizeof b, "track_%02d", t);
  return b;
}

/// Test-region centres: evenly along the route, jittered.
inline std::vector<std::array<float, 2>> test_boxes(const World& w, std::uint64_t seed) {
  Rng rng(seed ^ 0xB0C5B0C5ull);
  std::vector<std::array<float, 2>> out;
  for (int b = 0; b < w.cfg.test_boxes; ++b) {
    const float s = w.route_length * (b + 0.5f) / w.cfg.test_boxes + static_cast<float>(rng.uniform(-15, 15));
    const auto p = route_at(w, s);
    out.push_back({p.x, p.y});
  }
  return out;
}

inline bool in_test_box(const World& w, float x, float y) {
  for (const auto& b : w.boxes)
    if (std::abs(x - b[0]) < w.cfg.box_half && std::abs(y - b[1]) < w.cfg.box_half) return true;
  return false;
}

/// Renders the dataset into `out` (created; an existing non-empty folder is refused unless overwrite).
inline SynthStats generate_dataset(const std::string& out, const WorldConfig& cfg, std::uint64_t seed,
                                   bool overwrite = false) {
  namespace fs = std::filesystem;
  using detail::Keyframe;
  const auto t0 = std::chrono::steady_clock::now();
  std::error_code ec;
  if (fs::exists(out) && !fs::is_empty(out)) {
    MSSPLACE_CHECK(overwrite, IoError, out, ": folder exists and is not empty (pass --overwrite to replace a synth output)");
    for (const auto& e : fs::directory_iterator(out)) {
      const std::string n = e.path().filename().string();
      if (n.rfind("track_", 0) == 0 || n == "train.csv" || n == "val.csv" || n == "test.csv" || n == "synth_meta.json")
        fs::remove_all(e.path());
    }
  }
  fs::create_directories(out, ec);
  MSSPLACE_CHECK(fs::is_directory(out), IoError, out, ": cannot create folder: ", ec.message());

  World w = make_world(cfg, seed);
  w.boxes = test_boxes(w, seed);
  const auto& cams = cameras();
  LidarSpec ls;
  ls.beams = cfg.lidar_beams;
  ls.azimuth = cfg.lidar_azimuth;
  ls.range = cfg.lidar_range;
  ls.crop = cfg.crop;
  ls.points = cfg.points;

  std::vector<std::vector<std::string>> rows[3];  // train, val, test
  SynthStats st;
  nlohmann::json meta_tracks = nlohmann::json::array();
  std::atomic<index_t> files{0};
  std::atomic<std::uint64_t> bytes{0};
  for (int t = 0; t < cfg.tracks; ++t) {
    const TrackConditions cond = make_conditions(w, t, seed);
    const TrackScene scene = make_track_scene(w, cond);
    const std::string tn = track_name(t);
    const std::string tdir = out + "/" + tn;
    for (const char* d : {"pointcloud_20m_10overlap", "pointcloud_20m", "descriptions"}) fs::create_directories(tdir + "/" + d);
    for (const auto& c : cams) {
      fs::create_directories(tdir + "/images_small/" + c.name);
      fs::create_directories(tdir + "/segmentation_masks_small/" + c.name);
    }
    std::vector<Keyframe> kfs;
    const long long base_ts = 1400000000000000LL + 10000000000LL * t;
    for (int test = 0; test < 2; ++test) {
      const float sp = test ? cfg.test_spacing : cfg.train_spacing;
      for (float s = cond.start_offset * sp; s < w.route_length - 0.5f; s += sp) {
        Keyframe k{t, test == 1, s, drive_at(w, cond, s), base_ts + 1000000LL * static_cast<long long>(kfs.size()), false};
        k.in_box = in_test_box(w, k.pose.x, k.pose.y);
        if (!k.test && k.in_box) continue;  // training keyframes avoid the test regions
        kfs.push_back(k);
      }
    }
    std::vector<std::array<std::string, 4>> texts(kfs.size());
    std::vector<std::string> errors(kfs.size());
    parallel_for(0, static_cast<std::int64_t>(kfs.size()), [&](std::int64_t i) {
      try {
        const Keyframe& k = kfs[static_cast<std::size_t>(i)];
        Rng rng(mix_seed(seed, static_cast<std::uint64_t>(t), static_cast<std::uint64_t>(i)));
        const auto cloud = render_lidar(scene.scene, k.pose, ls, rng);
        const std::string cb = data::encode_cloud_f64(cloud);
        const std::string ts = std::to_string(k.ts);
        detail::write_file_nosync(tdir + (k.test ? "/pointcloud_20m/" : "/pointcloud_20m_10overlap/") + ts + ".bin", cb);
        std::uint64_t nb = cb.size();
        for (std::size_t c = 0; c < cams.size(); ++c) {
          const CameraFrame f = render_camera(scene, cond, k.pose, cams[c], cfg.image_w, cfg.image_h, rng);
          const std::string cts = std::to_string(k.ts + 1000LL * static_cast<long long>(c + 1));
          const std::string png = data::encode_png(f.image), mpng = data::encode_png(f.mask);
          detail::write_file_nosync(tdir + "/images_small/" + cams[c].name + "/" + cts + ".png", png);
          detail::write_file_nosync(tdir + "/segmentation_masks_small/" + cams[c].name + "/" + cts + ".png", mpng);
          nb += png.size() + mpng.size();
          texts[static_cast<std::size_t>(i)][c] = describe_view(f, scene.entities, cond.season, rng, 0.012, cfg.text_vagueness);
        }
        files += 9;
        bytes += nb;
      } catch (const std::exception& e) {
        errors[static_cast<std::size_t>(i)] = e.what();
      }
    }, 1);
    for (const auto& e : errors) MSSPLACE_CHECK(e.empty(), IoError, "synth: ", e);
    // CSV rows and per-camera descriptions.
    std::vector<std::vector<std::string>> desc[4];
    for (std::size_t i = 0; i < kfs.size(); ++i) {
      const Keyframe& k = kfs[i];
      std::vector<std::string> r{"", tn, std::to_string(k.ts), detail::fmt6(World::base_northing + k.pose.y),
                                 detail::fmt6(World::base_easting + k.pose.x)};
      for (std::size_t c = 0; c < cams.size(); ++c) {
        const std::string cts = std::to_string(k.ts + 1000LL * static_cast<long long>(c + 1));
        r.push_back(cts);
        desc[c].push_back({cts, texts[i][c]});
      }
      const int split = k.test ? 2 : (t == cfg.tracks - 1 ? 1 : 0);
      if (k.test) r.push_back(k.in_box ? "True" : "False");
      if (k.test && k.in_box) ++st.queries;
      rows[split].push_back(std::move(r));
    }
    for (std::size_t c = 0; c < cams.size(); ++c) {
      detail::write_file_nosync(tdir + "/descriptions/" + cams[c].name + ".csv",
                                io::format_csv({"timestamp", "description"}, desc[c]));
      ++files;
    }
    meta_tracks.push_back({{"name", tn},
                           {"season", season_name(cond.season)},
                           {"brightness", cond.brightness},
                           {"cast", cond.cast},
                           {"noise", cond.noise},
                           {"keyframes", kfs.size()}});
  }
  std::vector<std::string> header{"", "track", "pointcloud", "northing", "easting"};
  for (const auto& c : cams) header.push_back(c.name);
  const char* names[3] = {"train.csv", "val.csv", "test.csv"};
  for (int sp = 0; sp < 3; ++sp) {
    for (std::size_t i = 0; i < rows[sp].size(); ++i) rows[sp][i][0] = std::to_string(i);
    auto h = header;
    if (sp == 2) h.push_back("in_query");
    detail::write_file_nosync(out + "/" + names[sp], io::format_csv(h, rows[sp]));
  }
  st.train_rows = static_cast<index_t>(rows[0].size());
  st.val_rows = static_cast<index_t>(rows[1].size());
  st.test_rows = static_cast<index_t>(rows[2].size());
  nlohmann::json meta = {
      {"generator", "mssplace synth"},
      {"preset", cfg.preset},
      {"seed", seed},
      {"image_size", {cfg.image_w, cfg.image_h}},
      {"points", cfg.points},
      {"lidar", {{"beams", cfg.lidar_beams}, {"azimuth_steps", cfg.lidar_azimuth}, {"range_m", cfg.lidar_range}, {"crop_m", cfg.crop}}},
      {"grid", {cfg.grid_x, cfg.grid_y}},
      {"block_m", cfg.block},
      {"route_length_m", w.route_length},
      {"train_spacing_m", cfg.train_spacing},
      {"test_spacing_m", cfg.test_spacing},
      {"test_box_half_m", cfg.box_half},
      {"test_boxes_northing_easting", nlohmann::json::array()},
      {"rows", {{"train", st.train_rows}, {"val", st.val_rows}, {"test", st.test_rows}, {"test_queries", st.queries}}},
      {"classes", {{"road", cls::road}, {"sidewalk", cls::sidewalk}, {"building", cls::building}, {"lane_marking", cls::lane_marking},
                   {"sky", cls::sky}, {"terrain", cls::terrain}, {"vegetation", cls::vegetation}, {"pole", cls::pole},
                   {"sign", cls::sign}, {"car", cls::car}}},
      {"tracks", meta_tracks}};
  for (const auto& b : w.boxes)
    meta["test_boxes_northing_easting"].push_back({World::base_northing + b[1], World::base_easting + b[0]});
  detail::write_file_nosync(out + "/synth_meta.json", meta.dump(2) + "\n");
  files += 4;
  {  // one file-system sync for everything written above
    const int fd = ::open(out.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
    if (fd >= 0) {
      ::syncfs(fd);
      ::close(fd);
    }
  }
  st.files = files;
  st.bytes = bytes;
  st.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return st;
}

}  // namespace mssplace::synth
