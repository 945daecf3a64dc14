#pragma once
// PlaceDataset: the common part of the Oxford and NCLT loaders (oxford.hpp,
// nclt.hpp build its rows from their CSV conventions). One row = one place
// sample: a point-cloud file, one image/mask/text per camera, a position.
//   <root>/<track>/<cloud_dir>/<pointcloud>.bin
//   <root>/<track>/images_small/<cam>/<ts>.png
//   <root>/<track>/segmentation_masks_small/<cam>/<ts>.png
//   <root>/<track>/descriptions/<cam>.csv          (columns: timestamp, description)
//   <root>/<track>/<text_embeddings>/<cam>/<ts>.bin|.npy|.safetensors (float32 [D]; torch .pt must be converted)
// Construction checks that every needed file exists (and that cloud sizes are
// whole records) so a missing file is reported before training starts; a row
// repeating an earlier row's sample (the same cloud file, or without clouds the
// same track and timestamp) is bad too. With BadSamplePolicy::skip those rows are
// dropped and listed in bad_samples(). A description file that repeats a
// timestamp is an error naming the file and both lines.
#include <cmath>
#include <cstring>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "mssplace/core/error.hpp"
#include "mssplace/core/tensor.hpp"
#include "mssplace/data/cameras.hpp"
#include "mssplace/data/cloud_io.hpp"
#include "mssplace/data/image_io.hpp"
#include "mssplace/data/sample.hpp"
#include "mssplace/io/csv.hpp"
#include "mssplace/text/text_inputs.hpp"

namespace mssplace::data {

struct PlaceDatasetOptions {
  std::string subset = "train";      ///< train | val | test (the CSV file name)
  std::vector<std::string> cameras;  ///< e.g. camera_set("A", kind); used by images, masks and texts
  bool clouds = true;
  bool images = true;
  bool masks = false;
  bool texts = false;                ///< raw descriptions from descriptions/<cam>.csv
  std::string text_embeddings;       ///< folder name of precomputed float32 embeddings ("" = none)
  std::string images_dir = "images_small";
  std::string masks_dir = "segmentation_masks_small";
  int image_width = 0, image_height = 0;  ///< required image size (0 = any)
  ColorOrder color = ColorOrder::rgb;
  double max_point_distance = 0;     ///< NCLT range filter in metres (0 = none)
  BadSamplePolicy on_bad = BadSamplePolicy::fail;
  bool check_files = true;           ///< stat every file at construction
  /// File type of the precomputed text embeddings: ".bin" (raw float32), ".npy" or ".safetensors"
  /// (torch .pt files: convert them with tools/convert_text_embeddings.py).
  std::string text_embedding_ext = ".bin";

  /// Whether any per-camera input (image, mask, text) is read, so camera columns are required.
  bool per_camera_inputs() const { return images || masks || texts || !text_embeddings.empty(); }
};

struct PlaceRow {
  index_t csv_row = -1;
  std::string track;
  double northing = 0, easting = 0;
  bool in_query = true;
  std::string cloud_path;
  std::map<std::string, std::string> image_ts;  ///< camera -> timestamp (file stem)
};

class PlaceDataset {
 public:
  PlaceDataset() = default;
  PlaceDataset(DatasetKind kind, std::string root, std::string csv_path, std::vector<PlaceRow> rows,
               PlaceDatasetOptions o, CloudFormat fmt, index_t expected_points)
      : kind_(kind), root_(std::move(root)), csv_path_(std::move(csv_path)), opt_(std::move(o)), fmt_(fmt),
        expected_points_(expected_points) {
    for (const auto& c : opt_.cameras) check_camera(c, kind_);
    if (opt_.texts) load_descriptions(rows);
    std::map<std::string, index_t> seen;  // sample file -> first CSV row (duplicated rows)
    for (auto& r : rows) {
      std::string problem, path;
      const std::string key = opt_.clouds ? r.cloud_path : r.track + "/" + first_timestamp(r);
      if (auto [it, fresh] = seen.emplace(key, r.csv_row); !fresh) {
        path = csv_path_;
        problem = "duplicated sample " + key + " (also on line " + std::to_string(it->second + 2) + ")";
      }
      if (problem.empty() && opt_.check_files) check_row(r, path, problem);
      if (problem.empty() && opt_.texts) text_problem(r, path, problem);
      if (!problem.empty()) {
        if (opt_.on_bad == BadSamplePolicy::fail) fail<IoError>(path, ": ", problem, " (", csv_path_, " line ", r.csv_row + 2, ")");
        bad_.push_back({r.csv_row, path, path + ": " + problem});
        continue;
      }
      rows_.push_back(std::move(r));
    }
  }

  DatasetKind kind() const { return kind_; }
  const std::string& root() const { return root_; }
  const PlaceDatasetOptions& options() const { return opt_; }
  index_t size() const { return static_cast<index_t>(rows_.size()); }
  const PlaceRow& row(index_t i) const { return rows_.at(static_cast<std::size_t>(i)); }
  /// Rows dropped at construction (BadSamplePolicy::skip), with the reason.
  const std::vector<BadSample>& bad_samples() const { return bad_; }

  /// [N, 2] (northing, easting) of every row.
  Tensor<double> utms() const {
    auto t = Tensor<double>::empty({size(), 2});
    for (index_t i = 0; i < size(); ++i) {
      t[2 * i] = rows_[static_cast<std::size_t>(i)].northing;
      t[2 * i + 1] = rows_[static_cast<std::size_t>(i)].easting;
    }
    return t;
  }

  std::string image_path(index_t i, const std::string& cam) const { return cam_path(row(i), opt_.images_dir, cam, ".png"); }
  std::string mask_path(index_t i, const std::string& cam) const { return cam_path(row(i), opt_.masks_dir, cam, ".png"); }
  std::string embedding_path(index_t i, const std::string& cam) const {
    return cam_path(row(i), opt_.text_embeddings, cam, opt_.text_embedding_ext.c_str());
  }

  Tensor<float> load_cloud(index_t i) const {
    CloudReadOptions co;
    co.max_point_distance = opt_.max_point_distance;
    co.expected_points = expected_points_;
    return read_cloud(row(i).cloud_path, fmt_, co);
  }
  Image8 load_image(index_t i, const std::string& cam) const {
    return read_image(image_path(i, cam), {3, opt_.image_width, opt_.image_height}, opt_.color);
  }
  Image8 load_mask(index_t i, const std::string& cam) const {
    return read_image(mask_path(i, cam), {1, opt_.image_width, opt_.image_height});
  }

  /// Loads and decodes every enabled modality of row i (throws IoError naming the file on bad input).
  PlaceSample get(index_t i) const {
    const PlaceRow& r = row(i);
    PlaceSample s;
    s.index = i;
    s.track = r.track;
    s.northing = r.northing;
    s.easting = r.easting;
    s.in_query = r.in_query;
    if (opt_.clouds) s.cloud = load_cloud(i);
    for (const auto& cam : opt_.cameras) {
      if (opt_.images) s.images[cam] = image_to_tensor(load_image(i, cam));
      if (opt_.masks) s.masks[cam] = mask_to_tensor(load_mask(i, cam));
      if (opt_.texts) s.texts[cam] = descriptions_.at(r.track + "/" + cam).at(r.image_ts.at(cam));
      if (!opt_.text_embeddings.empty()) {
        const std::string p = embedding_path(i, cam);
        auto t = text::load_text_embedding(p);  // .bin, .npy or .safetensors
        for (index_t k = 0; k < t.numel(); ++k)
          MSSPLACE_CHECK(std::isfinite(t[k]), IoError, p, ": non-finite value at ", k);
        s.text_embeddings[cam] = t;
      }
    }
    return s;
  }

 private:
  std::string cam_path(const PlaceRow& r, const std::string& dir, const std::string& cam, const char* ext) const {
    auto it = r.image_ts.find(cam);
    MSSPLACE_CHECK(it != r.image_ts.end(), ValueError, csv_path_, ": row ", r.csv_row, " has no timestamp for camera ", cam);
    return root_ + "/" + r.track + "/" + dir + "/" + cam + "/" + it->second + ext;
  }

  static std::string first_timestamp(const PlaceRow& r) {
    return r.image_ts.empty() ? std::to_string(r.csv_row) : r.image_ts.begin()->second;
  }

  void check_row(const PlaceRow& r, std::string& path, std::string& problem) const {
    namespace fs = std::filesystem;
    auto missing = [&](const std::string& p) {
      std::error_code ec;
      if (fs::is_regular_file(p, ec)) return false;
      path = p;
      problem = "missing file";
      return true;
    };
    if (opt_.clouds) {
      if (missing(r.cloud_path)) return;
      std::error_code ec;
      const auto sz = fs::file_size(r.cloud_path, ec);
      const auto rec = static_cast<std::uintmax_t>(cloud_record_bytes(fmt_));
      if (ec || sz == 0 || sz % rec != 0) {
        path = r.cloud_path;
        problem = "size " + std::to_string(sz) + " bytes is not a positive multiple of " + std::to_string(rec) + " (" +
                  cloud_format_name(fmt_) + " records)";
        return;
      }
      if (expected_points_ > 0 && sz != rec * static_cast<std::uintmax_t>(expected_points_)) {
        path = r.cloud_path;
        problem = std::to_string(sz / rec) + " points, expected " + std::to_string(expected_points_);
        return;
      }
    }
    for (const auto& cam : opt_.cameras) {
      if (opt_.images && missing(cam_path(r, opt_.images_dir, cam, ".png"))) return;
      if (opt_.masks && missing(cam_path(r, opt_.masks_dir, cam, ".png"))) return;
      if (!opt_.text_embeddings.empty() && missing(cam_path(r, opt_.text_embeddings, cam, opt_.text_embedding_ext.c_str())))
        return;
    }
  }

  void load_descriptions(const std::vector<PlaceRow>& rows) {
    for (const auto& r : rows)
      for (const auto& cam : opt_.cameras) {
        const std::string key = r.track + "/" + cam;
        if (descriptions_.count(key)) continue;
        const std::string p = root_ + "/" + r.track + "/descriptions/" + cam + ".csv";
        auto& m = descriptions_[key];
        if (!std::filesystem::exists(p)) continue;  // reported per row by text_problem
        io::CsvTable t = io::read_csv(p);
        int ts = -1, tx = -1;
        for (const char* n : {"timestamp", "image", "image_ts", "ts"})
          if (ts < 0) ts = t.find(n);
        for (const char* n : {"description", "text", "caption"})
          if (tx < 0) tx = t.find(n);
        MSSPLACE_CHECK(ts >= 0 && tx >= 0, IoError, p, ": expected columns 'timestamp' and 'description'");
        std::map<std::string, std::size_t> line;
        for (std::size_t k = 0; k < t.size(); ++k) {
          const auto [it, fresh] = line.emplace(t.at(k, ts), k);
          MSSPLACE_CHECK(fresh, IoError, p, ": line ", k + 2, ": timestamp ", t.at(k, ts),
                         " is duplicated (first on line ", it->second + 2, ")");
          m[t.at(k, ts)] = t.at(k, tx);
        }
      }
  }
  void text_problem(const PlaceRow& r, std::string& path, std::string& problem) const {
    for (const auto& cam : opt_.cameras) {
      const auto& m = descriptions_.at(r.track + "/" + cam);
      if (!m.count(r.image_ts.at(cam))) {
        path = root_ + "/" + r.track + "/descriptions/" + cam + ".csv";
        problem = m.empty() ? "missing or empty description file" : "no description for timestamp " + r.image_ts.at(cam);
        return;
      }
    }
  }

  DatasetKind kind_ = DatasetKind::oxford;
  std::string root_, csv_path_;
  PlaceDatasetOptions opt_;
  CloudFormat fmt_ = CloudFormat::f64_xyz;
  index_t expected_points_ = 0;
  std::vector<PlaceRow> rows_;
  std::vector<BadSample> bad_;
  std::map<std::string, std::map<std::string, std::string>> descriptions_;
};

/// The CSV conventions shared by the OpenPlaceRecognition loaders: subset
/// train/val/test, known camera names, and columns track, pointcloud, northing
/// and easting in <root>/<subset>.csv. Each loader adds its layout's own
/// fields (cloud path, image timestamps, in_query) in rows()'s callback.
struct PlaceCsv {
  std::string path;
  io::CsvTable table;
  int track = -1, pointcloud = -1, northing = -1, easting = -1;

  PlaceCsv(const char* who, const std::string& root, const PlaceDatasetOptions& o, DatasetKind kind) {
    MSSPLACE_CHECK(o.subset == "train" || o.subset == "val" || o.subset == "test", ValueError, who, ": subset '",
                   o.subset, "' (expected train, val or test)");
    for (const auto& c : o.cameras) check_camera(c, kind);
    path = root + "/" + o.subset + ".csv";
    table = io::read_csv(path);
    track = table.column("track");
    pointcloud = table.column("pointcloud");
    northing = table.column("northing");
    easting = table.column("easting");
  }

  /// One PlaceRow per line with the common fields; fill(row, line) adds the rest.
  template <class Fill>
  std::vector<PlaceRow> rows(Fill&& fill) const {
    std::vector<PlaceRow> out;
    out.reserve(table.size());
    for (std::size_t r = 0; r < table.size(); ++r) {
      PlaceRow row;
      row.csv_row = static_cast<index_t>(r);
      row.track = table.at(r, track);
      row.northing = table.number(r, northing);
      row.easting = table.number(r, easting);
      fill(row, r);
      out.push_back(std::move(row));
    }
    return out;
  }
};

}  // namespace mssplace::data
