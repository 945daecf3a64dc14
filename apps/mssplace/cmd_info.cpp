// mssplace info: what a weights file holds.
//   mssplace info W.safetensors [--json] [--tensors]
// Prints the run's configuration stored with the weights (io::RunConfig: modality, cameras,
// voxel, image size and normalisation, BEV rasteriser, fusion scales, dataset, protocol,
// library version) and a summary: format, epoch, tensor count, parameter count (learned
// tensors; BatchNorm running statistics and counters are buffers), the other metadata.
#include <iostream>
#include <map>
#include <mssplace/io/run_config.hpp>
#include <mssplace/io/safetensors.hpp>
#include <string>

#include "command.hpp"

namespace mssplace::cli {
namespace {

bool is_buffer(const std::string& key) {
  for (const char* b : {"running_mean", "running_var", "num_batches_tracked"}) {
    const std::string s = b;
    if (key.size() >= s.size() && key.compare(key.size() - s.size(), s.size(), s) == 0) return true;
  }
  return false;
}

nlohmann::ordered_json summary(const io::SafeTensors& st) {
  long long params = 0, buffers = 0;
  std::map<std::string, long long> dtypes;
  for (const auto& [k, e] : st.tensors) {
    (is_buffer(k) ? buffers : params) += e.numel();
    dtypes[io::dtype_name(e.dtype)] += 1;
  }
  nlohmann::ordered_json j;
  j["file"] = st.source;
  auto meta = [&](const char* k) { return st.metadata.count(k) ? st.metadata.at(k) : std::string("(not recorded)"); };
  j["format"] = meta("format");
  j["epoch"] = meta("epoch");
  j["tensors"] = st.tensors.size();
  j["parameters"] = params;
  j["buffer_values"] = buffers;
  j["dtypes"] = dtypes;
  nlohmann::ordered_json other = nlohmann::ordered_json::object();
  for (const auto& [k, v] : st.metadata)
    if (k != "format" && k != "epoch" && k != io::RunConfig::metadata_key) other[k] = v;
  j["metadata"] = other;
  return j;
}

void run_info(const std::string& path, bool json, bool tensors) {
  const auto st = io::SafeTensors::load(path);
  const auto cfg = io::RunConfig::read(st);
  nlohmann::ordered_json j = summary(st);
  j["config"] = cfg ? cfg->to_json() : nlohmann::ordered_json(nullptr);
  if (tensors) {
    nlohmann::ordered_json t = nlohmann::ordered_json::object();
    for (const auto& [k, e] : st.tensors) t[k] = std::string(io::dtype_name(e.dtype)) + " " + e.shape.str();
    j["tensor_shapes"] = t;
  }
  if (json) {
    std::cout << j.dump(2) << "\n";
    return;
  }
  std::cout << "file        " << path << "\n"
            << "format      " << j["format"].get<std::string>() << "\n"
            << "epoch       " << j["epoch"].get<std::string>() << "\n"
            << "tensors     " << st.tensors.size() << " (" << j["dtypes"].dump() << ")\n"
            << "parameters  " << j["parameters"].get<long long>() << " (+ " << j["buffer_values"].get<long long>()
            << " buffer values)\n";
  if (cfg) {
    std::cout << "configuration (" << io::RunConfig::metadata_key << "):\n";
    for (auto it = j["config"].begin(); it != j["config"].end(); ++it)
      std::cout << "  " << it.key() << std::string(it.key().size() < 14 ? 14 - it.key().size() : 1, ' ')
                << (it->is_string() ? it->get<std::string>() : it->dump()) << "\n";
  } else {
    std::cout << "configuration: none recorded (weights from PyTorch or an older mssplace: pass the flags)\n";
  }
  for (auto it = j["metadata"].begin(); it != j["metadata"].end(); ++it)
    std::cout << "metadata    " << it.key() << " = " << it->get<std::string>() << "\n";
  if (tensors)
    for (auto it = j["tensor_shapes"].begin(); it != j["tensor_shapes"].end(); ++it)
      std::cout << "  " << it.key() << "  " << it->get<std::string>() << "\n";
}

void setup(CLI::App& app) {
  auto path = std::make_shared<std::string>();
  auto json = std::make_shared<bool>(false), tensors = std::make_shared<bool>(false);
  app.add_option("weights", *path, "weights file (.safetensors)")->required()->check(CLI::ExistingFile);
  app.add_flag("--json", *json, "print JSON (summary, config, metadata)");
  app.add_flag("--tensors", *tensors, "also list every tensor with its dtype and shape");
  app.callback([path, json, tensors] { run_info(*path, *json, *tensors); });
}

Register reg{{"info", "show a weights file's stored configuration and a summary (tensors, parameters, epoch)", setup}};

}  // namespace
}  // namespace mssplace::cli
