// mssplace text tfidf: TF-IDF + PCA text embeddings equal to scikit-learn's
// TfidfVectorizer() + PCA(n_components=K, svd_solver="full") (include/mssplace/text/).
//   mssplace text tfidf --fit TRAIN.txt --components K --transform IN.txt --output OUT.safetensors
//   mssplace text tfidf --fit TRAIN.txt --components K --save-model MODEL.safetensors
//   mssplace text tfidf --model MODEL.safetensors --transform IN.txt --output OUT.safetensors
// Files: UTF-8, one description per line (empty lines are empty descriptions, CRLF
// accepted). OUT holds `embeddings` float32 [N, K], row i = line i of IN.
// Invalid UTF-8 is an error naming the line unless --invalid-utf8 replace (U+FFFD, a
// word separator, like Python's errors="replace").
#include <chrono>
#include <cstdio>
#include <memory>
#include <mssplace/core/parallel.hpp>
#include <mssplace/text/tfidf_pca.hpp>
#include <string>

#include "command.hpp"

namespace mssplace::cli {
namespace {

struct TextArgs {
  std::string fit, model, transform, output, save_model, utf8 = "strict";
  long long components = 0;
  int threads = 0;
};

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

void run_tfidf(const TextArgs& a) {
  MSSPLACE_CHECK(a.fit.empty() != a.model.empty(), ValueError,
                 "text tfidf: give exactly one of --fit TRAIN.txt (fit a new model) or --model MODEL.safetensors");
  MSSPLACE_CHECK(!a.output.empty() || !a.save_model.empty(), ValueError,
                 "text tfidf: nothing to do; give --output (with --transform) and/or --save-model");
  MSSPLACE_CHECK(a.output.empty() == a.transform.empty(), ValueError,
                 "text tfidf: --output and --transform go together (--transform IN.txt --output OUT.safetensors)");
  MSSPLACE_CHECK(a.model.empty() || a.save_model.empty(), ValueError,
                 "text tfidf: --save-model needs --fit (the model given by --model is already saved)");
  if (a.threads > 0) set_num_threads(a.threads);
  text::TfidfPcaOptions opts;
  opts.utf8 = a.utf8 == "replace" ? text::Utf8Errors::replace : text::Utf8Errors::strict;
  text::TfidfPca m(opts);
  const auto t0 = std::chrono::steady_clock::now();
  if (!a.fit.empty()) {
    MSSPLACE_CHECK(a.components >= 1, ValueError, "text tfidf: --fit needs --components K (K >= 1)");
    const auto docs = text::read_descriptions(a.fit);
    try {
      m.fit(docs, a.components);
    } catch (const ValueError& e) {
      fail<ValueError>(a.fit, ": ", e.what());
    }
    std::printf("text tfidf: fitted on %zu descriptions of %s: %lld terms, %lld components (%.3f s)\n", docs.size(),
                a.fit.c_str(), static_cast<long long>(m.n_features()), static_cast<long long>(m.n_components()),
                seconds_since(t0));
    if (!a.save_model.empty()) {
      m.save(a.save_model);
      std::printf("text tfidf: model saved to %s\n", a.save_model.c_str());
    }
  } else {
    m = text::TfidfPca::load(a.model, opts);
    MSSPLACE_CHECK(a.components == 0 || a.components == m.n_components(), ValueError, "text tfidf: --components ",
                   a.components, " but ", a.model, " has ", m.n_components(), " components");
  }
  if (!a.transform.empty()) {
    const auto t1 = std::chrono::steady_clock::now();
    const auto docs = text::read_descriptions(a.transform);
    Tensor<float> y;
    try {
      y = m.transform_f32(docs);
    } catch (const ValueError& e) {
      fail<ValueError>(a.transform, ": ", e.what());
    }
    io::SafeTensors out;
    out.put("embeddings", y);
    out.metadata["format"] = "mssplace.text_embeddings";
    out.metadata["method"] = "tfidf+pca";
    out.metadata["n_components"] = std::to_string(m.n_components());
    out.metadata["source"] = a.transform;
    out.save(a.output);
    std::printf("text tfidf: %zu descriptions of %s -> %s embeddings [%lld, %lld] (%.3f s)\n", docs.size(),
                a.transform.c_str(), a.output.c_str(), static_cast<long long>(y.dim(0)),
                static_cast<long long>(y.dim(1)), seconds_since(t1));
  }
}

void setup(CLI::App& app) {
  app.require_subcommand(1);
  CLI::App* t = app.add_subcommand("tfidf", "TF-IDF + PCA embeddings equal to scikit-learn (fit, save, load, transform)");
  auto a = std::make_shared<TextArgs>();
  t->add_option("--fit", a->fit, "training descriptions (UTF-8, one per line) to fit TfidfVectorizer() + PCA on");
  t->add_option("--model", a->model, "a fitted model saved by --save-model (instead of --fit)");
  t->add_option("--components", a->components, "K, the PCA output size (1 <= K <= min(lines, terms))");
  t->add_option("--transform", a->transform, "descriptions to embed (UTF-8, one per line; empty lines allowed)");
  t->add_option("--output", a->output, "output .safetensors with `embeddings` float32 [N, K]");
  t->add_option("--save-model", a->save_model, "write the fitted model (vocabulary, idf, mean, components)");
  t->add_option("--invalid-utf8", a->utf8, "strict: invalid UTF-8 is an error (default); replace: U+FFFD")
      ->check(CLI::IsMember({"strict", "replace"}));
  t->add_option("--threads", a->threads, "threads (default: OpenMP's)");
  t->callback([a] { run_tfidf(*a); });
}

Register reg{{"text", "text-branch tools: TF-IDF + PCA embeddings (scikit-learn compatible)", setup}};

}  // namespace
}  // namespace mssplace::cli
