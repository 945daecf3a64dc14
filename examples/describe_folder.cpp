// Descriptors for a folder of images with weights converted from PyTorch.
//   1. a model whose state dict has PyTorch's names: MSSPlace's image branch (`image`, e.g. the
//      authors' checkpoint converted by tools/convert_checkpoint.py) or a small CNN (`tiny`,
//      whose PyTorch twin is in tools/golden/describe_folder.py);
//   2. strict loading (io::load_state_dict: every missing, unexpected or mis-shaped key is
//      reported at once), so wrong weights never run silently;
//   3. every PNG/JPEG of the folder (file-name order) read, ImageNet-normalised and described in
//      eval mode without a tape; the [N, D] descriptors written as .safetensors
//      (final_descriptor, metadata "files") or .csv (file, d0, d1, ...).
// Run: example_describe_folder --model image|tiny --weights W.safetensors --images DIR --output OUT
//      example_describe_folder --smoke   (tiny model on tests/golden/describe_folder, checked
//                                          against PyTorch's descriptors; used by ctest)
#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <mssplace/compose/sequential.hpp>
#include <mssplace/data/image_io.hpp>
#include <mssplace/io/state_dict.hpp>
#include <mssplace/layers/activation.hpp>
#include <mssplace/layers/batch_norm.hpp>
#include <mssplace/layers/conv2d.hpp>
#include <mssplace/layers/gem.hpp>
#include <mssplace/layers/pool2d.hpp>
#include <mssplace/models/image_branch.hpp>
#include "mssplace_app/platform/blas_reexec.hpp"  // application layer: OpenBLAS kernel choice, programs only
#include <string>
#include <vector>

namespace ms = mssplace;
namespace fs = std::filesystem;

// The `tiny` model: names backbone.0.weight, backbone.1.running_mean, ..., head.p, as the
// PyTorch nn.Sequential of tools/golden/describe_folder.py.
using TinyBackbone = ms::Sequential<ms::Conv2d<3, 16>, ms::BatchNorm2d<16>, ms::ReLU<>, ms::MaxPool2d<>,
                                    ms::Conv2d<16, 32>, ms::BatchNorm2d<32>, ms::ReLU<>, ms::MaxPool2d<>,
                                    ms::Conv2d<32, 64>, ms::BatchNorm2d<64>, ms::ReLU<>>;
using TinyImageModel = ms::ImageBranch<TinyBackbone, ms::GeM<>>;

std::vector<fs::path> image_files(const fs::path& dir) {
  MSSPLACE_CHECK(fs::is_directory(dir), ms::IoError, dir.string(), ": not a folder");
  std::vector<fs::path> files;
  for (const auto& e : fs::directory_iterator(dir)) {
    std::string ext = e.path().extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
    if (e.is_regular_file() && (ext == ".png" || ext == ".jpg" || ext == ".jpeg")) files.push_back(e.path());
  }
  std::sort(files.begin(), files.end());
  MSSPLACE_CHECK(!files.empty(), ms::IoError, dir.string(), ": no .png / .jpg images");
  return files;
}

/// [N, D] descriptors, one image at a time (images may differ in size).
template <class Model>
ms::Tensor<float> describe(const std::string& weights, const std::vector<fs::path>& files) {
  ms::Rng rng(0);
  Model model(rng);
  ms::io::load_state_dict(model, weights);  // strict: throws naming every bad key
  ms::Tensor<float> out;
  for (std::size_t i = 0; i < files.size(); ++i) {
    const auto img = ms::data::image_to_tensor(ms::data::read_image(files[i].string(), {.channels = 3}));
    ms::Context<float> ctx(ms::Mode::eval);  // BatchNorm uses its running statistics
    ms::NoGradGuard<float> ng(ctx);          // nothing kept for a backward pass
    const auto d = model.forward(ctx, ctx.input(img.reshape({1, img.dim(0), img.dim(1), img.dim(2)}))).value();
    if (!out.defined()) out = ms::Tensor<float>({static_cast<ms::index_t>(files.size()), d.dim(1)});
    std::copy_n(d.data(), d.numel(), out.data() + static_cast<ms::index_t>(i) * d.dim(1));
    std::cout << "\r" << i + 1 << "/" << files.size() << " images" << std::flush;
  }
  std::cout << "\n";
  return out;
}

void write(const std::string& path, const ms::Tensor<float>& d, const std::vector<fs::path>& files) {
  if (fs::path(path).extension() == ".csv") {
    std::ofstream f(path);
    MSSPLACE_CHECK(f.good(), ms::IoError, path, ": cannot write");
    for (ms::index_t i = 0; i < d.dim(0); ++i) {
      f << files[static_cast<std::size_t>(i)].filename().string();
      for (ms::index_t j = 0; j < d.dim(1); ++j) f << "," << d.at(i, j);
      f << "\n";
    }
    return;
  }
  ms::io::SafeTensors st;
  st.put("final_descriptor", d);
  std::string names;
  for (const auto& f : files) names += (names.empty() ? "" : ",") + f.filename().string();
  st.metadata["files"] = names;
  st.save(path);
}

int main(int argc, char** argv) try {
  ms::apps::prefer_avx512_blas(argv);  // OpenBLAS's AVX-512 kernels where its CPU table falls short
  std::string model = "image", weights, images, output;
  bool smoke = false;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&]() -> std::string {
      MSSPLACE_CHECK(i + 1 < argc, ms::ValueError, a, " needs a value");
      return argv[++i];
    };
    if (a == "--smoke") smoke = true;
    else if (a == "--model") model = value();
    else if (a == "--weights") weights = value();
    else if (a == "--images") images = value();
    else if (a == "--output") output = value();
    else {
      std::cout << "usage: example_describe_folder --model image|tiny --weights W.safetensors --images DIR "
                   "--output OUT.safetensors|OUT.csv\n       example_describe_folder --smoke\n";
      return a == "--help" || a == "-h" ? 0 : 2;
    }
  }
  const fs::path golden = "tests/golden/describe_folder";  // ctest runs examples from the source root
  if (smoke) {
    model = "tiny";
    weights = (golden / "weights.safetensors").string();
    images = (golden / "images").string();
    output = (fs::temp_directory_path() / "mssplace_describe_folder.safetensors").string();
  }
  MSSPLACE_CHECK(!weights.empty() && !images.empty() && !output.empty(), ms::ValueError,
                 "--weights, --images and --output are required (see --help)");
  const auto files = image_files(images);
  ms::Tensor<float> d;
  if (model == "image") d = describe<ms::ImageModel<float>>(weights, files);
  else if (model == "tiny") d = describe<TinyImageModel>(weights, files);
  else ms::fail<ms::ValueError>("unknown --model '", model, "' (expected image or tiny)");
  write(output, d, files);
  std::cout << "wrote " << d.dim(0) << " descriptors of " << d.dim(1) << " values to " << output << "\n";

  if (smoke) {  // the weights really loaded: PyTorch's descriptors of the same files
    const auto ref = ms::io::SafeTensors::load((golden / "reference.safetensors").string());
    const auto want = ref.get<double>("final_descriptor");
    const auto got = ms::io::SafeTensors::load(output).get<float>("final_descriptor");
    MSSPLACE_CHECK(got.shape() == want.shape(), ms::ShapeError, "descriptors ", got.shape().str(), " vs PyTorch ",
                   want.shape().str());
    double scale = 0, err = 0;
    for (ms::index_t i = 0; i < want.numel(); ++i) {
      scale = std::max(scale, std::abs(want[i]));
      err = std::max(err, std::abs(double(got[i]) - want[i]));
    }
    std::cout << "max |mssplace - PyTorch| = " << err << " (" << err / scale << " of the largest value)\n";
    fs::remove(output);
    return err / scale < 1e-5 ? 0 : 1;
  }
  return 0;
} catch (const std::exception& e) {
  std::cerr << "describe_folder: " << e.what() << "\n";
  return 1;
}
