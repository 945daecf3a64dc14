#pragma once
// The run's configuration, stored with its weights: everything needed to turn raw
// data into the inputs the weights were trained on (modality, cameras, voxel size,
// image size and normalisation, BEV rasteriser parameters, fusion scales), where the
// weights come from (dataset, protocol, library version) and an `extra` object for
// anything else. It travels as one JSON string in the safetensors metadata under
// "mssplace.config", so a checkpoint needs no repeated flags:
//   {"modality": "lidar", "cameras": ["stereo_centre"], "voxel": 0.01,
//    "image": {"height": 160, "width": 320, "mean": [...], "std": [...]},
//    "bev": {...}, "fusion_scales": [1.2, 0.8], "dataset": "oxford",
//    "protocol": "...", "version": "0.1.0", "extra": {...}}
// Absent keys are "not recorded". Reading is strict: an unknown key, a value of the
// wrong type or out of range is an IoError naming the file and the key.
// reconcile() merges a command-line flag with a recorded value and refuses a flag
// that contradicts the checkpoint, naming both values.
#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "mssplace/core/error.hpp"
#include "mssplace/io/safetensors.hpp"
#include "mssplace/version.hpp"

namespace mssplace::io {

/// Image input size and the per-channel normalisation (x - mean) / std applied before the model.
struct ImageConfig {
  long long height = 0, width = 0;
  std::vector<double> mean, std;
  bool operator==(const ImageConfig&) const = default;
};

struct RunConfig {
  static constexpr const char* metadata_key = "mssplace.config";

  std::string modality;                 ///< a modality (lidar, image, ...) or a model name (mssplace-li, ...)
  std::vector<std::string> cameras;     ///< empty: not recorded / not used
  std::optional<double> voxel;          ///< LiDAR quantisation step
  std::optional<ImageConfig> image;
  nlohmann::json bev;                   ///< BEV rasteriser parameters (an object; null: not recorded)
  std::vector<double> fusion_scales;    ///< one factor per branch, in fusion order
  std::string dataset;                  ///< oxford | nclt | kitti | kitti-bev ("" = not recorded)
  std::string protocol;                 ///< evaluation protocol the run selected on (free text)
  std::string version = mssplace::version;  ///< library version that wrote the weights
  nlohmann::json extra = nlohmann::json::object();
  std::string source = "<memory>";      ///< file it was read from (for messages)

  /// Modalities and model names a configuration may name.
  static const std::vector<std::string>& known_modalities() { return modalities(); }
  /// Makes `name` a modality configurations may name (a task registered outside the library, e.g.
  /// examples/custom_modality.cpp); the recipes call it for the tasks they train.
  static void register_modality(const std::string& name) {
    auto& v = modalities();
    if (std::find(v.begin(), v.end(), name) == v.end()) v.push_back(name);
  }
  static const std::vector<std::string>& known_datasets() {
    static const std::vector<std::string> v{"oxford", "nclt", "kitti", "kitti-bev"};
    return v;
  }

  static std::vector<std::string>& modalities() {
    static std::vector<std::string> v{"lidar", "image", "semantic", "text", "bev", "late-fusion",
                                      "cloud", "text-clip-base", "text-clip-large", "text-tfidf",
                                      "mssplace-li", "mssplace-lis", "mssplace-lit", "mssplace-list"};
    return v;
  }

  nlohmann::ordered_json to_json() const {
    validate();
    nlohmann::ordered_json j;
    j["modality"] = modality;
    if (!cameras.empty()) j["cameras"] = cameras;
    if (voxel) j["voxel"] = *voxel;
    if (image) j["image"] = {{"height", image->height}, {"width", image->width}, {"mean", image->mean}, {"std", image->std}};
    if (!bev.is_null()) j["bev"] = nlohmann::ordered_json::parse(bev.dump());
    if (!fusion_scales.empty()) j["fusion_scales"] = fusion_scales;
    if (!dataset.empty()) j["dataset"] = dataset;
    if (!protocol.empty()) j["protocol"] = protocol;
    j["version"] = version;
    if (!extra.empty()) j["extra"] = nlohmann::ordered_json::parse(extra.dump());
    return j;
  }

  /// Parses and validates; `source` names the file in every error.
  static RunConfig from_json(const nlohmann::json& j, const std::string& source = "<memory>") {
    RunConfig c;
    c.source = source;
    auto bad = [&](const std::string& key, const auto&... why) -> void {
      fail<IoError>(source, ": ", metadata_key, " key '", key, "' ", why...);
    };
    if (!j.is_object()) fail<IoError>(source, ": ", metadata_key, " is not a JSON object");
    static const std::vector<std::string> keys{"modality", "cameras", "voxel",    "image",   "bev",
                                               "fusion_scales", "dataset", "protocol", "version", "extra"};
    for (auto it = j.begin(); it != j.end(); ++it)
      if (std::find(keys.begin(), keys.end(), it.key()) == keys.end())
        bad(it.key(), "is unknown (known: modality, cameras, voxel, image, bev, fusion_scales, dataset, protocol, "
                      "version, extra; put anything else under extra)");
    auto str = [&](const char* key) -> std::string {
      if (!j.contains(key)) return {};
      if (!j[key].is_string() || j[key].get<std::string>().empty()) bad(key, "must be a non-empty string, got ", j[key].dump());
      return j[key].get<std::string>();
    };
    auto number = [&](const nlohmann::json& v, const std::string& key) -> double {
      if (!v.is_number()) bad(key, "must be a number, got ", v.dump());
      return v.get<double>();
    };
    auto numbers = [&](const nlohmann::json& v, const std::string& key) {
      if (!v.is_array()) bad(key, "must be an array of numbers, got ", v.dump());
      std::vector<double> out;
      for (const auto& x : v) out.push_back(number(x, key));
      return out;
    };
    if (!j.contains("modality")) bad("modality", "is missing (every configuration names its modality or model)");
    c.modality = str("modality");
    if (j.contains("cameras")) {
      if (!j["cameras"].is_array()) bad("cameras", "must be an array of camera names, got ", j["cameras"].dump());
      for (const auto& x : j["cameras"]) {
        if (!x.is_string() || x.get<std::string>().empty()) bad("cameras", "holds ", x.dump(), ", not a camera name");
        c.cameras.push_back(x.get<std::string>());
      }
    }
    if (j.contains("voxel")) c.voxel = number(j["voxel"], "voxel");
    if (j.contains("image")) {
      const auto& im = j["image"];
      if (!im.is_object()) bad("image", "must be an object {height, width, mean, std}, got ", im.dump());
      ImageConfig ic;
      for (auto it = im.begin(); it != im.end(); ++it) {
        const std::string k = "image." + it.key();
        if (it.key() == "height" || it.key() == "width") {
          if (!it->is_number_integer()) bad(k, "must be an integer, got ", it->dump());
          (it.key() == "height" ? ic.height : ic.width) = it->get<long long>();
        } else if (it.key() == "mean" || it.key() == "std") {
          (it.key() == "mean" ? ic.mean : ic.std) = numbers(*it, k);
        } else {
          bad(k, "is unknown (image has height, width, mean, std)");
        }
      }
      c.image = ic;
    }
    if (j.contains("bev")) {
      if (!j["bev"].is_object()) bad("bev", "must be an object of rasteriser parameters, got ", j["bev"].dump());
      c.bev = j["bev"];
    }
    if (j.contains("fusion_scales")) c.fusion_scales = numbers(j["fusion_scales"], "fusion_scales");
    c.dataset = str("dataset");
    c.protocol = str("protocol");
    c.version = j.contains("version") ? str("version") : std::string("unknown");
    if (j.contains("extra")) {
      if (!j["extra"].is_object()) bad("extra", "must be an object, got ", j["extra"].dump());
      c.extra = j["extra"];
    }
    c.validate();
    return c;
  }
  static RunConfig parse(const std::string& text, const std::string& source = "<memory>") {
    nlohmann::json j;
    try {
      j = nlohmann::json::parse(text);
    } catch (const nlohmann::json::exception& e) {
      fail<IoError>(source, ": ", metadata_key, " is not valid JSON: ", e.what());
    }
    return from_json(j, source);
  }

  /// Stores the configuration in st's metadata (replacing an earlier one).
  void write(SafeTensors& st) const { st.metadata[metadata_key] = to_json().dump(); }
  /// The configuration stored in st, or nullopt when it has none (weights from PyTorch or an older mssplace).
  static std::optional<RunConfig> read(const SafeTensors& st) {
    auto it = st.metadata.find(metadata_key);
    if (it == st.metadata.end()) return std::nullopt;
    return parse(it->second, st.source);
  }

  /// Value ranges (the same rules for configurations built in code and read from files).
  void validate() const {
    auto bad = [&](const std::string& key, const auto&... why) -> void {
      fail<IoError>(source, ": ", metadata_key, " key '", key, "' ", why...);
    };
    const auto& mods = known_modalities();
    if (std::find(mods.begin(), mods.end(), modality) == mods.end())
      bad("modality", "is '", modality, "', expected one of ", join(mods));
    if (voxel && !(std::isfinite(*voxel) && *voxel > 0)) bad("voxel", "must be a positive number, got ", *voxel);
    if (image) {
      if (image->height <= 0 || image->width <= 0)
        bad("image", "needs a positive height and width, got ", image->height, " x ", image->width);
      if (image->mean.size() != image->std.size() || (image->mean.size() != 1 && image->mean.size() != 3))
        bad("image", "needs mean and std with one value per channel (1 or 3), got ", image->mean.size(), " and ",
            image->std.size());
      for (double s : image->std)
        if (!(std::isfinite(s) && s > 0)) bad("image.std", "must hold positive numbers, got ", s);
      for (double m : image->mean)
        if (!std::isfinite(m)) bad("image.mean", "must hold finite numbers, got ", m);
    }
    for (double s : fusion_scales)
      if (!(std::isfinite(s) && s > 0)) bad("fusion_scales", "must hold positive numbers, got ", s);
    if (!bev.is_null() && !bev.is_object()) bad("bev", "must be an object");
    const auto& ds = known_datasets();
    if (!dataset.empty() && std::find(ds.begin(), ds.end(), dataset) == ds.end())
      bad("dataset", "is '", dataset, "', expected one of ", join(ds));
    if (!extra.is_object()) bad("extra", "must be an object");
  }

  /// The value a command uses for one setting: the flag when given, else the recorded value,
  /// else `fallback`. A given flag that differs from a recorded value is refused:
  ///   "--voxel 0.02 contradicts the checkpoint's voxel 0.01 (W.safetensors)".
  template <class T>
  T reconcile(const std::string& flag, const std::optional<T>& given, const std::optional<T>& recorded,
              const std::string& key, const T& fallback) const {
    if (given && recorded && !same(*given, *recorded))
      fail<ValueError>(flag, " ", show(*given), " contradicts the checkpoint's ", key, " ", show(*recorded), " (",
                       source, "); leave the flag out to use the checkpoint's value");
    if (given) return *given;
    if (recorded) return *recorded;
    return fallback;
  }

  static std::string join(const std::vector<std::string>& v, const char* sep = ", ") {
    std::string s;
    for (const auto& x : v) s += (s.empty() ? "" : sep) + x;
    return s;
  }

 private:
  static bool same(double a, double b) { return std::abs(a - b) <= 1e-9 * std::max({1.0, std::abs(a), std::abs(b)}); }
  static bool same(const std::vector<double>& a, const std::vector<double>& b) {
    if (a.size() != b.size()) return false;
    for (std::size_t i = 0; i < a.size(); ++i)
      if (!same(a[i], b[i])) return false;
    return true;
  }
  template <class T>
  static bool same(const T& a, const T& b) { return a == b; }

  static std::string show(double v) { return nlohmann::json(v).dump(); }
  static std::string show(const std::string& v) { return v; }
  static std::string show(const std::vector<std::string>& v) { return join(v, ","); }
  static std::string show(const std::vector<double>& v) { return nlohmann::json(v).dump(); }
  static std::string show(const ImageConfig& v) {
    return std::to_string(v.height) + "x" + std::to_string(v.width) + " mean " + show(v.mean) + " std " + show(v.std);
  }
  template <class T>
  static std::string show(const T& v) { return nlohmann::json(v).dump(); }
};

}  // namespace mssplace::io
