// mssplace assemble: builds a late-fusion checkpoint from separately trained
// unimodal branches, as the paper does (reference §8.1): the branch weights are
// stored under image_module., semantic_module., cloud_module. and text_module.
// (the LateFusionModel state-dict names), ready for `mssplace infer --model mssplace-*`.
#include <mssplace/io/safetensors.hpp>

#include "command.hpp"

namespace {

void run(const std::string& image, const std::string& semantic, const std::string& cloud, const std::string& text,
         const std::string& out) {
  using namespace mssplace;
  io::SafeTensors merged;
  merged.source = out;
  int branches = 0;
  auto add = [&](const std::string& path, const std::string& prefix) {
    if (path.empty()) return;
    const auto st = io::SafeTensors::load(path);
    MSSPLACE_CHECK(!st.tensors.empty(), IoError, path, ": no tensors");
    for (const auto& [k, e] : st.tensors) {
      MSSPLACE_CHECK(k.rfind("_module.") == std::string::npos, IoError, path, ": key '", k,
                     "' already has a late-fusion prefix; pass a unimodal branch checkpoint");
      merged.tensors[prefix + k] = e;
    }
    merged.metadata[prefix + "source"] = path;
    ++branches;
  };
  add(image, "image_module.");
  add(semantic, "semantic_module.");
  add(cloud, "cloud_module.");
  add(text, "text_module.");
  MSSPLACE_CHECK(branches >= 1, ValueError, "assemble: give at least one of --image, --semantic, --cloud, --text");
  merged.metadata["format"] = "mssplace-weights";
  merged.save(out);
  std::printf("assembled %d branches, %zu tensors -> %s\n", branches, merged.tensors.size(), out.c_str());
}

mssplace::cli::Register reg{{"assemble", "Concatenate separately trained branches into a late-fusion checkpoint",
                             [](CLI::App& app) {
                               auto image = std::make_shared<std::string>();
                               auto semantic = std::make_shared<std::string>();
                               auto cloud = std::make_shared<std::string>();
                               auto text = std::make_shared<std::string>();
                               auto out = std::make_shared<std::string>();
                               app.add_option("--image", *image, "image branch weights (.safetensors)");
                               app.add_option("--semantic", *semantic, "semantic branch weights");
                               app.add_option("--cloud", *cloud, "LiDAR branch weights");
                               app.add_option("--text", *text, "text branch weights");
                               app.add_option("--output,-o", *out, "late-fusion checkpoint to write")->required();
                               app.callback([=] { run(*image, *semantic, *cloud, *text, *out); });
                             }}};

}  // namespace
