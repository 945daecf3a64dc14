#pragma once
// Models available to `mssplace infer`. A branch contributor adds a file
// apps/mssplace/infer_<model>.cpp with
//   static mssplace::cli::RegisterInferModel reg{{"cloud", "MinkLoc3Dv2 LiDAR branch", run}};
// where run(weights, inputs) builds the model, loads the weights strictly
// (all missing/unexpected keys reported at once), runs it in eval mode and
// returns the outputs (at least "final_descriptor" float32 [B, D]).
#include <functional>
#include <mssplace/io/safetensors.hpp>
#include <string>
#include <vector>

namespace mssplace::cli {

struct InferModel {
  std::string name;
  std::string help;
  std::function<io::SafeTensors(const io::SafeTensors& weights, const io::SafeTensors& inputs)> run;
};

std::vector<InferModel>& infer_models();

struct RegisterInferModel {
  explicit RegisterInferModel(InferModel m) { infer_models().push_back(std::move(m)); }
};

/// Every model name of the infer contract, registered or not (the others answer "not available yet").
inline const std::vector<std::string>& infer_model_names() {
  static const std::vector<std::string> names{"image",           "semantic",     "cloud",       "text-clip-base",
                                              "text-clip-large", "text-tfidf",   "mssplace-li", "mssplace-lis",
                                              "mssplace-lit",    "mssplace-list"};
  return names;
}

}  // namespace mssplace::cli
