// mssplace infer: run one model in eval mode on a safetensors batch.
//   mssplace infer --model NAME --weights W.safetensors --input IN.safetensors --output OUT.safetensors
// The models are registered by apps/mssplace/infer_<model>.cpp (see infer_registry.hpp);
// contract names that no file registers yet answer "model NAME is not available yet".
// The output holds final_descriptor float32 [B, D] (B = 1 gives [1, D]).
#include <algorithm>
#include <mssplace/core/error.hpp>
#include <mssplace/io/safetensors.hpp>
#include <string>

#include "command.hpp"
#include "infer_registry.hpp"

namespace mssplace::cli {
namespace {

std::string join(const std::vector<std::string>& v) {
  std::string s;
  for (const auto& x : v) s += (s.empty() ? "" : ", ") + x;
  return s;
}

void run_infer(const std::string& model, const std::string& weights, const std::string& input,
               const std::string& output) {
  const auto& names = infer_model_names();
  const InferModel* m = nullptr;
  for (const auto& r : infer_models())
    if (r.name == model) m = &r;
  if (!m) {
    MSSPLACE_CHECK(std::find(names.begin(), names.end(), model) != names.end(), ValueError, "unknown model '",
                   model, "' (models: ", join(names), ")");
    fail<ValueError>("model ", model, " is not available yet (its branch is not built into this mssplace)");
  }
  const io::SafeTensors w = io::SafeTensors::load(weights);
  const io::SafeTensors in = io::SafeTensors::load(input);
  io::SafeTensors out = m->run(w, in);
  MSSPLACE_CHECK(out.contains("final_descriptor"), Error, "model ", model, " produced no final_descriptor");
  const auto& d = out.at("final_descriptor");
  MSSPLACE_CHECK(d.dtype == io::DType::F32 && d.shape.rank() == 2, Error, "model ", model,
                 " produced final_descriptor ", io::dtype_name(d.dtype), " ", d.shape.str(), ", expected F32 [B, D]");
  out.metadata["model"] = model;
  out.save(output);
}

void setup(CLI::App& app) {
  struct Args {
    std::string model, weights, input, output;
  };
  auto a = std::make_shared<Args>();
  std::string names;
  for (const auto& n : infer_model_names()) {
    bool avail = false;
    for (const auto& r : infer_models()) avail = avail || r.name == n;
    names += "\n  " + n + (avail ? "" : " (not available yet)");
  }
  app.add_option("--model", a->model, "model name:" + names)->required();
  app.add_option("--weights", a->weights, "weights (.safetensors, PyTorch state-dict names)")->required();
  app.add_option("--input", a->input, "input batch (.safetensors, OpenPlaceRecognition keys)")->required();
  app.add_option("--output", a->output, "output (.safetensors with final_descriptor float32 [B, D])")->required();
  app.callback([a] { run_infer(a->model, a->weights, a->input, a->output); });
}

Register reg{{"infer", "compute place descriptors with a model in eval mode", setup}};

}  // namespace
}  // namespace mssplace::cli
