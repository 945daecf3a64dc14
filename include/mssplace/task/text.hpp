#pragma once
// The text task: TF-IDF + PCA (fitted on the training descriptions, 128
// components, zero-padded when a small corpus gives fewer) then the
// 128 -> 128 -> 128 MLP per camera, summed (TextTfidf). The fitted TF-IDF+PCA
// lives beside the weights as tfidf.safetensors.
#include <algorithm>
#include <filesystem>
#include <string_view>

#include "mssplace/models/text_model.hpp"
#include "mssplace/task/task.hpp"
#include "mssplace/text/tfidf_pca.hpp"

namespace mssplace {

struct TextTask {
  static constexpr std::string_view name = "text";
  using Model = TextTfidf<float>;
  static constexpr index_t dim = 128;
  static constexpr index_t default_chunk = 0;  // a few kB per sample: never chunked
  static constexpr FileKind files = FileKind::none;

  Model model;
  std::vector<std::string> cameras;
  index_t components;
  text::TfidfPca tfidf;
  TextTask(const TaskSettings& s, Rng& init) : model(init), cameras(s.cameras), components(s.text_components) {}

  static void select(data::PlaceDatasetOptions& o) { o.texts = true; }
  data::PlaceSample load(const data::PlaceDataset& ds, index_t row, Rng&, bool) const {
    data::PlaceSample s;
    s.index = row;
    s.texts = ds.get(row).texts;
    return s;
  }

  /// Fits TF-IDF + PCA on the training descriptions (or reads the resumed run's) and saves it.
  void prepare(const TaskPrepare& p) {
    if (!p.resume.empty()) {
      tfidf = text::TfidfPca::load((std::filesystem::path(p.resume).parent_path() / "tfidf.safetensors").string());
      return;
    }
    std::vector<std::string> docs;
    for (index_t i = 0; i < p.train.size(); ++i)
      for (const auto& [cam, t] : p.train.get(i).texts) docs.push_back(t);
    // PCA can give at most min(documents, vocabulary) components; a small corpus
    // (the synthetic world) gets fewer than 128 and features() zero-pads them.
    text::TfidfVectorizer vocab;
    vocab.fit(docs);
    const index_t k = std::min({components, vocab.n_features(), static_cast<index_t>(docs.size())});
    tfidf.fit(docs, k);
    if (!p.out_dir.empty() && p.writes) {
      std::filesystem::create_directories(p.out_dir);
      tfidf.save(p.out_dir + "/tfidf.safetensors");
    }
  }
  /// describe: the TF-IDF+PCA beside the weights, or at override_path.
  void load_extra(const std::string& weights, const std::string& override_path) {
    tfidf = text::TfidfPca::load(override_path.empty()
                                     ? (std::filesystem::path(weights).parent_path() / "tfidf.safetensors").string()
                                     : override_path);
  }

  /// [N, 128] TF-IDF + PCA features, zero-padded when fewer components could be fitted.
  Tensor<float> features(const std::vector<std::string>& docs) const {
    Tensor<float> y = tfidf.transform_f32(docs);
    if (y.dim(1) == 128) return y;
    Tensor<float> out({y.dim(0), 128});
    for (index_t i = 0; i < y.dim(0); ++i)
      for (index_t k = 0; k < y.dim(1); ++k) out.at(i, k) = y.at(i, k);
    return out;
  }
  Var<float> forward(Context<float>& ctx, const data::PlaceBatch& b) {
    std::vector<Var<float>> xs;
    for (const auto& c : cameras) xs.push_back(ctx.input(features(b.texts.at(c))));
    return model.forward(ctx, xs);
  }
  void run_config(io::RunConfig& r, const data::PlaceDataset&) const {
    r.cameras = cameras;
    r.extra["tfidf"] = "tfidf.safetensors";
  }
};

}  // namespace mssplace
