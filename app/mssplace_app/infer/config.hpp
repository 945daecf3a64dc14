#pragma once
// `mssplace infer` and the run's configuration stored with the weights (io::RunConfig):
//   - the model named by --model must be the one the weights were trained as;
//   - the batch's cameras (images_<cam>, masks_<cam>, texts_<cam>) must be the recorded cameras;
//   - raw points (pointclouds_lidar_points float32 [N, 3] + pointclouds_lidar_lengths int32 [B],
//     the clouds one after another) are quantised with the recorded voxel size, like training did;
//   - late-fusion weights multiply each branch's descriptor by its recorded fusion scale.
// A flag (--voxel, --cameras) that contradicts the configuration is refused naming both values.
#include <mssplace/io/run_config.hpp>
#include <mssplace/sparse/quantize.hpp>
#include <optional>
#include <set>
#include <string>
#include <vector>

namespace mssplace::cli {

/// The modality a configuration records for an infer model name ("cloud" weights come from `train --modality lidar`).
inline bool infer_model_matches(const std::string& model, const std::string& modality) {
  return model == modality || (model == "cloud" && modality == "lidar") ||
         (model == "text-tfidf" && modality == "text");
}

inline void check_model(const std::string& model, const io::RunConfig& cfg) {
  MSSPLACE_CHECK(infer_model_matches(model, cfg.modality), ValueError, "--model ", model,
                 " contradicts the checkpoint's modality ", cfg.modality, " (", cfg.source, ")");
}

/// Camera names of the batch: the suffixes of images_ / masks_ / texts_ keys.
inline std::vector<std::string> batch_cameras(const io::SafeTensors& in) {
  std::set<std::string> cams;
  for (const auto& [k, e] : in.tensors)
    for (const char* p : {"images_", "masks_", "texts_"}) {
      const std::string prefix = p;
      if (k.size() > prefix.size() && k.compare(0, prefix.size(), prefix) == 0) cams.insert(k.substr(prefix.size()));
    }
  return {cams.begin(), cams.end()};
}

/// The batch must hold exactly the cameras the weights were trained with (the flag, when given, too).
inline void check_cameras(const io::SafeTensors& in, const io::RunConfig* cfg,
                          const std::optional<std::vector<std::string>>& flag) {
  std::optional<std::vector<std::string>> recorded;
  if (cfg && !cfg->cameras.empty()) recorded = cfg->cameras;
  auto sorted = [](std::optional<std::vector<std::string>> v) {
    if (v) std::sort(v->begin(), v->end());
    return v;
  };
  io::RunConfig none;
  const io::RunConfig& c = cfg ? *cfg : none;
  const auto want = c.reconcile("--cameras", sorted(flag), sorted(recorded), "cameras", std::vector<std::string>{});
  const auto have = batch_cameras(in);
  if (want.empty() || have.empty()) return;
  MSSPLACE_CHECK(have == want, ValueError, in.source, ": the batch has cameras ", io::RunConfig::join(have, ","),
                 " but the model takes ", io::RunConfig::join(want, ","),
                 flag ? " (--cameras)" : std::string(" (the checkpoint's cameras, ") + c.source + ")");
}

/// Camera images must have the size the weights were trained on (the configuration's image height x width):
/// images_<cam> for image and late-fusion weights, masks_<cam> for semantic ones.
inline void check_image_size(const io::SafeTensors& in, const io::RunConfig& cfg) {
  if (!cfg.image) return;
  const std::string prefix = cfg.modality == "semantic" ? "masks_" : "images_";
  for (const auto& [k, e] : in.tensors) {
    if (k.compare(0, prefix.size(), prefix) != 0 || e.shape.rank() != 4) continue;
    MSSPLACE_CHECK(e.shape[2] == cfg.image->height && e.shape[3] == cfg.image->width, ValueError, in.source,
                   ": key ", k, " holds ", e.shape[2], " x ", e.shape[3], " images but the checkpoint's image size is ",
                   cfg.image->height, " x ", cfg.image->width, " (", cfg.source, ")");
  }
}

/// Replaces raw points by the quantised pointclouds_lidar_coords / _feats the models take.
inline io::SafeTensors quantise_points(const io::SafeTensors& in, const io::RunConfig* cfg,
                                       const std::optional<double>& flag) {
  const bool has_points = in.contains("pointclouds_lidar_points"), has_lengths = in.contains("pointclouds_lidar_lengths");
  io::RunConfig none;
  const io::RunConfig& c = cfg ? *cfg : none;
  const std::optional<double> recorded = cfg ? cfg->voxel : std::nullopt;
  if (!has_points && !has_lengths) {
    if (flag) c.reconcile("--voxel", flag, recorded, "voxel", 0.0);  // still refuse a contradiction
    return in;
  }
  MSSPLACE_CHECK(has_points && has_lengths, ValueError, in.source,
                 ": raw clouds need both pointclouds_lidar_points float32 [N, 3] and pointclouds_lidar_lengths "
                 "int32 [B] (points per cloud)");
  MSSPLACE_CHECK(!in.contains("pointclouds_lidar_coords") && !in.contains("pointclouds_lidar_feats"), ValueError,
                 in.source, ": give either raw points (pointclouds_lidar_points) or quantised coordinates "
                 "(pointclouds_lidar_coords / _feats), not both");
  const double voxel = c.reconcile("--voxel", flag, recorded, "voxel", 0.0);
  MSSPLACE_CHECK(voxel > 0, ValueError, in.source,
                 ": raw points need a voxel size: pass --voxel, or weights whose configuration records one");
  const auto& pe = in.at("pointclouds_lidar_points");
  const auto& le = in.at("pointclouds_lidar_lengths");
  MSSPLACE_CHECK(pe.dtype == io::DType::F32 && pe.shape.rank() == 2 && pe.shape[1] == 3, ValueError, in.source,
                 ": key pointclouds_lidar_points has ", io::dtype_name(pe.dtype), " ", pe.shape.str(),
                 ", expected F32 [N, 3]");
  MSSPLACE_CHECK(le.dtype == io::DType::I32 && le.shape.rank() == 1 && le.shape[0] > 0, ValueError, in.source,
                 ": key pointclouds_lidar_lengths has ", io::dtype_name(le.dtype), " ", le.shape.str(),
                 ", expected I32 [B] with B > 0");
  const Tensor<float> pts = pe.tensor<float>();
  const auto lengths = le.values<std::int64_t>();
  std::int64_t total = 0;
  for (std::size_t b = 0; b < lengths.size(); ++b) {
    MSSPLACE_CHECK(lengths[b] > 0, ValueError, in.source, ": pointclouds_lidar_lengths[", b, "] is ", lengths[b],
                   "; every cloud needs at least one point");
    total += lengths[b];
  }
  MSSPLACE_CHECK(total == pts.dim(0), ValueError, in.source, ": pointclouds_lidar_lengths add up to ", total,
                 " points but pointclouds_lidar_points has ", pts.dim(0), " rows");
  for (index_t i = 0; i < pts.numel(); ++i)
    MSSPLACE_CHECK(std::isfinite(pts[i]), ValueError, in.source, ": pointclouds_lidar_points row ", i / 3,
                   " is not finite");
  std::vector<sparse::QuantizedCloud<3, float>> q;
  index_t row = 0;
  for (std::size_t b = 0; b < lengths.size(); ++b) {
    const index_t n = lengths[b];
    Tensor<float> cloud = Tensor<float>::empty({n, 3});
    std::copy_n(pts.data() + row * 3, n * 3, cloud.data());
    row += n;
    q.push_back(sparse::quantize<3>(cloud, Tensor<float>::full({n, 1}, 1.0f), voxel, static_cast<int>(b)));
  }
  auto [coords, feats] = sparse::collate(q);
  io::SafeTensors out = in;
  out.tensors.erase("pointclouds_lidar_points");
  out.tensors.erase("pointclouds_lidar_lengths");
  out.put("pointclouds_lidar_coords", coords);
  out.put("pointclouds_lidar_feats", feats);
  return out;
}

/// Multiplies branch m's block of final_descriptor [B, D] by fusion_scales[m] (equal blocks, fusion order).
inline void apply_fusion_scales(io::SafeTensors& out, const io::RunConfig& cfg) {
  if (cfg.fusion_scales.empty()) return;
  Tensor<float> d = out.get<float>("final_descriptor");
  const index_t n = static_cast<index_t>(cfg.fusion_scales.size()), D = d.dim(1);
  MSSPLACE_CHECK(D % n == 0, ValueError, cfg.source, ": ", n, " fusion scales for a ", D,
                 "-D descriptor (not one equal block per branch)");
  const index_t block = D / n;
  for (index_t i = 0; i < d.dim(0); ++i)
    for (index_t k = 0; k < D; ++k) d.data()[i * D + k] *= static_cast<float>(cfg.fusion_scales[static_cast<std::size_t>(k / block)]);
  out.put("final_descriptor", d);
}

}  // namespace mssplace::cli
