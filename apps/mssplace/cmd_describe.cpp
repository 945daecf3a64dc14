// mssplace describe: descriptors of a dataset or of raw files with trained weights.
//   mssplace describe --dataset kitti-bev --data ROOT --sequence 02 --weights W --output D.safetensors
//   mssplace describe --dataset oxford|nclt --data ROOT [--split test] --weights W --output D.safetensors
//   mssplace describe --dataset kitti --data ROOT --sequence 00 --weights W --output D.safetensors
//   mssplace describe --images DIR | --clouds DIR [--cloud-format kitti|oxford|nclt] --weights W --output D.safetensors
// D.safetensors holds `descriptors` float32 [N, dim], one row per frame in frame order (Oxford,
// NCLT: CSV row order; folders: file names sorted), written atomically; its metadata records the
// source and the weights' configuration. The weights' configuration (mssplace.config) supplies the
// modality, input size and normalisation; a flag contradicting it is refused.
#include <chrono>
#include <cstdio>
#include <memory>

#include "command.hpp"
#include "frame_sources.hpp"

namespace mssplace::cli {
namespace {

struct DescribeArgs : SourceArgs {
  std::string output;
  double voxel_flag = 0;
};

void run_describe(DescribeArgs a) {
  if (a.voxel_flag > 0) a.voxel = a.voxel_flag;
  MSSPLACE_CHECK(!a.output.empty(), ValueError, "describe needs --output");
  const auto t0 = std::chrono::steady_clock::now();
  Tensor<float> d = describe_source(a);
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  io::SafeTensors st;
  st.put("descriptors", d);
  st.metadata["format"] = "mssplace-descriptors";
  st.metadata["weights"] = a.weights;
  st.metadata["source"] = !a.images.empty() ? "images:" + a.images
                          : !a.clouds.empty() ? "clouds:" + a.clouds
                                              : a.dataset + ":" + a.data + (a.sequence.empty() ? "" : ":" + a.sequence);
  if (auto rc = io::RunConfig::read(io::SafeTensors::load(a.weights))) rc->write(st);
  st.save(a.output);
  std::printf("described %lld frames (dim %lld) in %.1f s (%.1f frames/s); wrote %s\n", static_cast<long long>(d.dim(0)),
              static_cast<long long>(d.dim(1)), s, static_cast<double>(d.dim(0)) / std::max(s, 1e-9), a.output.c_str());
}

void setup(CLI::App& app) {
  auto a = std::make_shared<DescribeArgs>();
  app.add_option("--dataset", a->dataset, "oxford | nclt | kitti | kitti-bev")
      ->check(CLI::IsMember({"oxford", "nclt", "kitti", "kitti-bev"}))->capture_default_str();
  app.add_option("--data,-d", a->data, "dataset root")->check(CLI::ExistingDirectory);
  app.add_option("--sequence", a->sequence, "kitti / kitti-bev: the sequence (e.g. 02)");
  app.add_option("--split", a->split, "oxford / nclt: the CSV (train, val, test)")->capture_default_str();
  app.add_option("--images", a->images, "describe every .png of this folder (sorted by name)");
  app.add_option("--clouds", a->clouds, "describe every .bin of this folder (sorted by name)");
  app.add_option("--cloud-format", a->cloud_format, "kitti (float32 x,y,z,r) | oxford (float64 x,y,z) | nclt (float32 x,y,z)")
      ->check(CLI::IsMember({"kitti", "oxford", "nclt"}))->capture_default_str();
  app.add_option("--weights,-w", a->weights, "trained weights (.safetensors)")->required()->check(CLI::ExistingFile);
  app.add_option("--modality", a->modality, "only for weights without a stored configuration: lidar | image | semantic | text | bev");
  app.add_option("--cameras", a->cameras, "camera set (default: the weights' configuration)");
  app.add_option("--voxel", a->voxel_flag, "lidar quantisation step (default: the weights' configuration)");
  app.add_option("--output,-o", a->output, "descriptors file (.safetensors)")->required();
  app.callback([a] { run_describe(*a); });
}

Register reg{{"describe", "Descriptors of a dataset (frame / CSV order) or of raw image / cloud files", setup}};

}  // namespace
}  // namespace mssplace::cli
