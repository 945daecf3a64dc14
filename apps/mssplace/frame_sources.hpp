#pragma once
// What `describe` and `eval` share: the data a command describes (a dataset of one kind
// — oxford, nclt, kitti, kitti-bev — or a folder of raw files), the weights with the run
// configuration they carry (io::RunConfig, metadata "mssplace.config"), and the descriptors
// of every frame / CSV row in order. A flag that contradicts the configuration is refused
// naming both values; weights without a configuration need --modality.
#include <algorithm>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include <mssplace/data/bev_raster.hpp>
#include <mssplace/data/cameras.hpp>
#include <mssplace/data/kitti.hpp>
#include <mssplace/data/kitti_bev.hpp>
#include <mssplace/io/run_config.hpp>
#include <mssplace/io/state_dict.hpp>
#include <mssplace/task/bev.hpp>
#include <mssplace/task/registry.hpp>
#include <mssplace_app/recipes/unimodal.hpp>

namespace mssplace::cli {

/// Flags shared by describe and eval.
struct SourceArgs {
  std::string dataset = "oxford", data, sequence, split = "test";
  std::string images, clouds, cloud_format = "kitti";
  std::string weights, modality, cameras, tfidf;
  std::optional<double> voxel;
};

inline const std::vector<std::string>& dataset_names() {
  static const std::vector<std::string> v{"oxford", "nclt", "kitti", "kitti-bev"};
  return v;
}
inline void check_dataset(const std::string& d) {
  MSSPLACE_CHECK(std::find(dataset_names().begin(), dataset_names().end(), d) != dataset_names().end(), ValueError,
                 "unknown dataset '", d, "' (expected oxford, nclt, kitti or kitti-bev)");
}

/// Frame positions (x, y in metres) of a KITTI sequence of either kind.
inline std::vector<Position> kitti_positions(const std::string& dataset, const std::string& root, const std::string& seq) {
  if (dataset == "kitti-bev") return data::open_kitti_bev(root, seq).positions();
  MSSPLACE_CHECK(dataset == "kitti", ValueError, "frame positions: dataset ", dataset, " is not a KITTI kind");
  const std::string dir = data::kitti_sequence_dir(root, seq);
  MSSPLACE_CHECK(std::filesystem::is_directory(dir), IoError, dir, ": no such KITTI sequence directory");
  return data::kitti_positions(data::KittiSequence(dir));
}

/// Weights and their configuration; the modality from the configuration or --modality (never contradicting).
struct LoadedWeights {
  io::SafeTensors st;
  io::RunConfig config;
  bool recorded = false;  ///< the file carried a configuration
};

inline LoadedWeights load_weights(const SourceArgs& a) {
  MSSPLACE_CHECK(!a.weights.empty(), ValueError, "no --weights given");
  LoadedWeights w;
  w.st = io::SafeTensors::load(a.weights);
  auto rc = io::RunConfig::read(w.st);
  w.recorded = rc.has_value();
  if (rc) {
    w.config = *rc;
  } else {
    MSSPLACE_CHECK(!a.modality.empty(), ValueError, a.weights, ": no run configuration (", io::RunConfig::metadata_key,
                   ") in the weights; say which model they are with --modality");
    w.config.modality = a.modality;
    w.config.source = a.weights;
  }
  const auto given = a.modality.empty() ? std::nullopt : std::optional<std::string>(a.modality);
  w.config.modality = w.config.reconcile<std::string>("--modality", given, w.config.modality, "modality", "");
  return w;
}

/// Every *.png / *.jpg of a folder, sorted by name.
inline std::vector<std::string> list_files(const std::string& dir, const std::vector<std::string>& exts, const char* what) {
  MSSPLACE_CHECK(std::filesystem::is_directory(dir), IoError, dir, ": no such directory");
  std::vector<std::string> out;
  for (const auto& e : std::filesystem::directory_iterator(dir))
    if (e.is_regular_file() && std::find(exts.begin(), exts.end(), e.path().extension().string()) != exts.end())
      out.push_back(e.path().string());
  std::sort(out.begin(), out.end());
  MSSPLACE_CHECK(!out.empty(), IoError, dir, ": no ", what, " files");
  return out;
}

inline data::CloudFormat cloud_format(const std::string& f) {
  if (f == "kitti") return data::CloudFormat::f32_xyzr;
  if (f == "nclt") return data::CloudFormat::f32_xyz;
  if (f == "oxford") return data::CloudFormat::f64_xyz;
  fail<ValueError>("unknown --cloud-format '", f, "' (expected kitti, oxford or nclt)");
}

inline std::vector<std::string> camera_list(const std::string& s, data::DatasetKind k) {
  return s.empty() ? data::camera_set("F", k) : data::camera_set(s, k);
}

/// The raw scans of the source in order: every .bin of --clouds DIR (in --cloud-format), or the
/// velodyne scans of a KITTI odometry sequence (--dataset kitti --sequence S).
struct ScanFiles {
  std::vector<std::string> files;
  data::CloudFormat format = data::CloudFormat::f32_xyzr;
};
inline ScanFiles scan_files(const SourceArgs& a) {
  ScanFiles f;
  if (!a.clouds.empty()) {
    f.files = list_files(a.clouds, {".bin"}, "cloud (.bin)");
    f.format = cloud_format(a.cloud_format);
    return f;
  }
  MSSPLACE_CHECK(!a.sequence.empty(), ValueError, "--dataset kitti needs --sequence");
  data::KittiSequence s(data::kitti_sequence_dir(a.data, a.sequence));
  for (index_t i = 0; i < s.size(); ++i) f.files.push_back(s.scan_path(i));
  return f;
}

/// Raw scans (--clouds DIR or a KITTI odometry sequence) rasterised to BEV images with the
/// rasteriser parameters the weights were trained with (config bev.raster; BEVPlace's defaults
/// when absent), in file order (data::rasterise_scans: parallel, an error names the scan).
inline std::vector<data::Image8> rasterised_clouds(const SourceArgs& a, const io::RunConfig& rc, int w, int h) {
  const data::BevRasterOptions ro = rc.bev.is_object() && rc.bev.contains("raster")
                                        ? data::bev_options_from_json(rc.bev["raster"], rc.source)
                                        : data::BevRasterOptions{};
  MSSPLACE_CHECK(ro.side() == w && ro.side() == h, ValueError, rc.source, ": the rasteriser gives ", ro.side(), "x",
                 ro.side(), " images but the model was trained on ", w, "x", h);
  const ScanFiles scans = scan_files(a);
  return data::rasterise_scans(scans.files, scans.format, ro);
}

/// BEV images of the source (kitti-bev sequence or --images folder), checked against the config's size.
inline std::vector<data::Image8> bev_images(const SourceArgs& a, const io::RunConfig& rc) {
  int w = 151, h = 151;
  if (rc.bev.is_object() && rc.bev.contains("width") && rc.bev.contains("height"))
    w = rc.bev["width"].get<int>(), h = rc.bev["height"].get<int>();
  if (!a.images.empty()) {
    std::vector<data::Image8> out;
    for (const auto& p : list_files(a.images, {".png"}, "PNG")) out.push_back(data::read_image(p, {.channels = 1, .width = w, .height = h}));
    return out;
  }
  if (!a.clouds.empty() || a.dataset == "kitti") return rasterised_clouds(a, rc, w, h);
  MSSPLACE_CHECK(a.dataset == "kitti-bev", ValueError, rc.source, ": bev weights describe BEV images, not the ", a.dataset,
                 " dataset (use --dataset kitti-bev, --images DIR or --clouds DIR)");
  MSSPLACE_CHECK(!a.sequence.empty(), ValueError, "--dataset kitti-bev needs --sequence");
  return data::open_kitti_bev(a.data, a.sequence, {.width = w, .height = h}).load_all();
}

/// describe_source for the weights of task Tk: a dataset split, or raw files one by one.
template <class Tk>
Tensor<float> describe_task(const SourceArgs& a, const LoadedWeights& w) {
  const io::RunConfig& rc = w.config;
  const auto kind = a.dataset == "nclt" ? data::DatasetKind::nclt : data::DatasetKind::oxford;
  const auto cams_given = a.cameras.empty() ? std::nullopt : std::optional(camera_list(a.cameras, kind));
  const auto cams_rec = rc.cameras.empty() ? std::nullopt : std::optional(rc.cameras);
  const auto cams = rc.reconcile<std::vector<std::string>>("--cameras", cams_given, cams_rec, "cameras", camera_list("", kind));
  const double voxel = rc.reconcile<double>("--voxel", a.voxel, rc.voxel, "voxel", 0.01);
  Rng rng(0);
  Tk task(TaskSettings{.cameras = cams, .voxel = voxel}, rng);
  io::load_state_dict(task.model, w.st);
  if constexpr (requires { task.load_extra(a.weights, a.tfidf); }) task.load_extra(a.weights, a.tfidf);
  // Raw files or a KITTI sequence: the clouds / images one by one, in order.
  std::vector<std::string> files;
  data::CloudFormat fmt = data::CloudFormat::f32_xyzr;
  if (!a.images.empty() && a.clouds.empty()) {
    files = list_files(a.images, {".png", ".jpg"}, "image");
  } else if (!a.clouds.empty() || a.dataset == "kitti") {
    ScanFiles scans = scan_files(a);
    files = std::move(scans.files);
    fmt = scans.format;
  }
  if (!files.empty()) {
    MSSPLACE_CHECK(Tk::files == FileKind::clouds ? a.images.empty() : a.clouds.empty() && a.dataset != "kitti", ValueError,
                   a.weights, ": ", rc.modality, " weights cannot describe ",
                   a.clouds.empty() && a.dataset != "kitti" ? "images" : "point clouds");
    if constexpr (Tk::files == FileKind::none) {
      fail<ValueError>(Tk::name, " weights describe a dataset's descriptions (use --data)");
    } else {
      return eval::compute_descriptors(static_cast<index_t>(files.size()), [&](index_t b, index_t e) {
        std::vector<data::PlaceSample> samples;
        for (index_t i = b; i < e; ++i) {
          data::PlaceSample s = task.read_file(files[static_cast<std::size_t>(i)], fmt);
          s.index = i;
          samples.push_back(std::move(s));
        }
        const auto pb = data::collate(samples);
        Context<float> ctx(Mode::eval);
        NoGradGuard<float> ng(ctx);
        return task.forward(ctx, pb).value().clone();
      });
    }
  }
  if constexpr (!reads_place_dataset<Tk>) {
    fail<ValueError>(a.weights, ": ", Tk::name, " weights describe BEV images (--dataset kitti-bev, --images or --clouds)");
    return Tensor<float>();
  } else {
    UnimodalConfig c;
    c.modality = std::string(Tk::name);
    c.root = a.data;
    c.dataset = a.dataset;
    c.cameras = cams;
    return describe(task, open_dataset<TaskList<Tk>>(c, a.split));
  }
}

/// The descriptors of the source with the weights of a task in `Tasks` (the one rc.modality names).
template <class... Ts>
Tensor<float> describe_with_task(const SourceArgs& a, const LoadedWeights& w, TaskList<Ts...> tasks) {
  const io::RunConfig& rc = w.config;
  const std::vector<std::string> uni = task_names(tasks);
  std::string names;
  for (const auto& n : task_names(tasks, false)) names += (names.empty() ? "" : ", ") + n;
  MSSPLACE_CHECK(std::find(uni.begin(), uni.end(), rc.modality) != uni.end(), ValueError, a.weights, ": modality '",
                 rc.modality, "' cannot be described here (", names, " branch weights)");
  return with_task(tasks, rc.modality, [&]<class Tk>(std::type_identity<Tk>) { return describe_task<Tk>(a, w); });
}

/// Descriptors [N, D] of the source, one row per frame / file / CSV row, in order.
inline Tensor<float> describe_source(const SourceArgs& a) {
  check_dataset(a.dataset);
  MSSPLACE_CHECK(a.images.empty() || a.clouds.empty(), ValueError, "give --images or --clouds, not both");
  MSSPLACE_CHECK(!a.images.empty() || !a.clouds.empty() || !a.data.empty(), ValueError,
                 "nothing to describe: give --data (with --dataset), --images DIR or --clouds DIR");
  LoadedWeights w = load_weights(a);
  const io::RunConfig& rc = w.config;
  if (rc.modality == "bev") {
    const auto images = bev_images(a, rc);
    return with_bev_task(bev_head(rc), bev_input_options(rc), 0, [&](auto& task) {
      io::load_state_dict(task.model, w.st);
      return task.describe(images);
    });
  }
  return describe_with_task(a, w, BuiltinTasks{});
}

}  // namespace mssplace::cli
