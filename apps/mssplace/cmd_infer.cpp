// mssplace infer: run one model in eval mode on a safetensors batch.
//   mssplace infer --model NAME --weights W.safetensors --input IN.safetensors --output OUT.safetensors
// The models are the rows of the application layer's inference registry
// (mssplace_app/infer/registry.hpp).
// The output holds final_descriptor float32 [B, D] (B = 1 gives [1, D]).
// Weights that carry the run's configuration (io::RunConfig, written by `train` and `demo`)
// need no repeated flags: see mssplace_app/infer/config.hpp (model, cameras, voxel for raw points,
// fusion scales); --voxel / --cameras that contradict it are refused.
#include <algorithm>
#include <optional>
#include <mssplace/core/error.hpp>
#include <mssplace/io/safetensors.hpp>
#include <string>

#include <mssplace_app/infer/config.hpp>
#include <mssplace_app/infer/registry.hpp>

#include "command.hpp"

namespace mssplace::cli {
namespace {

std::string join(const std::vector<std::string>& v) {
  std::string s;
  for (const auto& x : v) s += (s.empty() ? "" : ", ") + x;
  return s;
}

struct InferArgs {
  std::string model, weights, input, output;
  std::optional<double> voxel;
  std::optional<std::vector<std::string>> cameras;
};

void run_infer(const InferArgs& a) {
  const InferModel* m = find_infer_model(a.model);
  MSSPLACE_CHECK(m, ValueError, "unknown model '", a.model, "' (models: ", join(infer_model_names()), ")");
  const io::SafeTensors w = io::SafeTensors::load(a.weights);
  const auto cfg = io::RunConfig::read(w);
  if (cfg) check_model(a.model, *cfg);
  const io::SafeTensors raw = io::SafeTensors::load(a.input);
  check_cameras(raw, cfg ? &*cfg : nullptr, a.cameras);
  if (cfg) check_image_size(raw, *cfg);
  const io::SafeTensors in = quantise_points(raw, cfg ? &*cfg : nullptr, a.voxel);
  io::SafeTensors out = m->run(w, in);
  MSSPLACE_CHECK(out.contains("final_descriptor"), Error, "model ", a.model, " produced no final_descriptor");
  const auto& d = out.at("final_descriptor");
  MSSPLACE_CHECK(d.dtype == io::DType::F32 && d.shape.rank() == 2, Error, "model ", a.model,
                 " produced final_descriptor ", io::dtype_name(d.dtype), " ", d.shape.str(), ", expected F32 [B, D]");
  if (cfg) apply_fusion_scales(out, *cfg);
  out.metadata["model"] = a.model;
  out.save(a.output);
}

void setup(CLI::App& app) {
  auto a = std::make_shared<InferArgs>();
  auto voxel = std::make_shared<double>(0.0);
  auto cameras = std::make_shared<std::vector<std::string>>();
  std::string names;
  for (const auto& n : infer_model_names()) names += "\n  " + n;
  app.add_option("--model", a->model, "model name:" + names)->required();
  app.add_option("--weights", a->weights, "weights (.safetensors, PyTorch state-dict names)")->required();
  app.add_option("--input", a->input,
                 "input batch (.safetensors, OpenPlaceRecognition keys; raw clouds as pointclouds_lidar_points "
                 "float32 [N, 3] + pointclouds_lidar_lengths int32 [B])")
      ->required();
  app.add_option("--output", a->output, "output (.safetensors with final_descriptor float32 [B, D])")->required();
  auto* vo = app.add_option("--voxel", *voxel, "quantisation step for raw points (default: the checkpoint's)");
  auto* co = app.add_option("--cameras", *cameras, "cameras the batch must hold (default: the checkpoint's)")
                 ->delimiter(',');
  app.callback([a, voxel, cameras, vo, co] {
    if (vo->count()) a->voxel = *voxel;
    if (co->count()) a->cameras = *cameras;
    run_infer(*a);
  });
}

Register reg{{"infer", "compute place descriptors with a model in eval mode", setup}};

}  // namespace
}  // namespace mssplace::cli
