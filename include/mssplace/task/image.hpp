#pragma once
// The camera tasks: image (ImageModel: ResNet18 trunk + lateral 1x1 + GeM on
// normalised RGB, the cameras summed) and semantic (SemanticModel: the same on
// one-channel masks, class id / 255). Both read the run's cameras, augment per
// camera on the train split and store the input size and normalisation.
#include <array>
#include <cmath>
#include <map>
#include <string_view>

#include "mssplace/data/augment_image.hpp"
#include "mssplace/data/image_io.hpp"
#include "mssplace/models/image_branch.hpp"
#include "mssplace/task/task.hpp"

namespace mssplace {

namespace detail {
/// The batch's tensors of each camera, in the run's camera order.
inline std::vector<Var<float>> camera_inputs(Context<float>& ctx, const std::map<std::string, Tensor<float>>& m,
                                             const std::vector<std::string>& cams) {
  std::vector<Var<float>> xs;
  for (const auto& c : cams) {
    auto it = m.find(c);
    MSSPLACE_CHECK(it != m.end(), ValueError, "task: batch has no input for camera ", c);
    xs.push_back(ctx.input(it->second));
  }
  return xs;
}

/// Input size of the first training image and the normalisation (x - mean) / std the tensors carry.
inline io::ImageConfig camera_config(const data::Image8& img, bool rgb) {
  io::ImageConfig ic{img.height, img.width, {}, {}};
  if (rgb) {  // data::image_to_tensor: (pixel / 255 - mean) / std
    for (int k = 0; k < 3; ++k) {  // the float constants as the decimals they stand for (0.485, not 0.48500001)
      ic.mean.push_back(std::round(double(data::imagenet_mean[k]) * 1e6) / 1e6);
      ic.std.push_back(std::round(double(data::imagenet_std[k]) * 1e6) / 1e6);
    }
  } else {  // data::mask_to_tensor: class id / 255
    ic.mean = {0.0};
    ic.std = {1.0};
  }
  return ic;
}
}  // namespace detail

/// A task on the run's cameras; Kind says what each camera gives (image or mask) and which model reads it.
template <class Kind>
struct CameraTask {
  static constexpr std::string_view name = Kind::name;
  using Model = typename Kind::Model;
  static constexpr index_t dim = 256;
  static constexpr index_t default_chunk = 128;  // ~15 MB of tape per sample
  static constexpr FileKind files = FileKind::images;

  Model model;
  std::vector<std::string> cameras;
  CameraTask(const TaskSettings& s, Rng& init) : model(init), cameras(s.cameras) {}

  static void select(data::PlaceDatasetOptions& o) { Kind::select(o); }
  data::PlaceSample load(const data::PlaceDataset& ds, index_t row, Rng& rng, bool augment) const {
    data::PlaceSample s;
    s.index = row;
    for (const auto& c : cameras) {
      auto img = Kind::read(ds, row, c);
      if (augment) Kind::augment(img, rng);
      Kind::inputs(s)[c] = Kind::to_tensor(img);
    }
    return s;
  }
  data::PlaceSample read_file(const std::string& path, data::CloudFormat) const {
    data::PlaceSample s;
    Kind::inputs(s)[cameras.at(0)] = Kind::to_tensor(data::read_image(path, {.channels = Kind::channels}));
    return s;
  }
  Var<float> forward(Context<float>& ctx, const data::PlaceBatch& b) {
    return model.forward(ctx, detail::camera_inputs(ctx, Kind::inputs(b), cameras));
  }
  void run_config(io::RunConfig& r, const data::PlaceDataset& train) const {
    r.cameras = cameras;
    if (train.size() > 0 && !cameras.empty()) r.image = detail::camera_config(Kind::read(train, 0, cameras[0]), Kind::channels == 3);
  }
};

/// Normalised RGB images into ImageModel.
struct CameraImages {
  static constexpr std::string_view name = "image";
  using Model = ImageModel<float>;
  static constexpr int channels = 3;
  static void select(data::PlaceDatasetOptions& o) { o.images = true; }
  static data::Image8 read(const data::PlaceDataset& ds, index_t row, const std::string& cam) { return ds.load_image(row, cam); }
  static void augment(data::Image8& img, Rng& rng) { data::augment_image(img, rng); }
  static Tensor<float> to_tensor(const data::Image8& img) { return data::image_to_tensor(img); }
  template <class S>
  static auto& inputs(S& s) { return s.images; }
};

/// Semantic masks (class id / 255) into SemanticModel.
struct CameraMasks {
  static constexpr std::string_view name = "semantic";
  using Model = SemanticModel<float>;
  static constexpr int channels = 1;
  static void select(data::PlaceDatasetOptions& o) { o.masks = true; }
  static data::Image8 read(const data::PlaceDataset& ds, index_t row, const std::string& cam) { return ds.load_mask(row, cam); }
  static void augment(data::Image8& img, Rng& rng) { data::augment_mask(img, rng); }
  static Tensor<float> to_tensor(const data::Image8& img) { return data::mask_to_tensor(img); }
  template <class S>
  static auto& inputs(S& s) { return s.masks; }
};

using ImageTask = CameraTask<CameraImages>;
using SemanticTask = CameraTask<CameraMasks>;

}  // namespace mssplace
