#include <doctest/doctest.h>

#include <cstdio>
#include <filesystem>
#include <mssplace/text/pca.hpp>
#include <mssplace/text/tfidf_pca.hpp>

#include "support/testing.hpp"

using namespace mssplace;
using namespace mssplace::text;

namespace {
std::string corpus(const char* name) { return std::string(MSSPLACE_GOLDEN_DIR) + "/text/" + name; }
double max_abs(const Pca::Matrix& a, const std::vector<double>& b) {
  REQUIRE(static_cast<std::size_t>(a.size()) == b.size());
  double w = 0;
  for (index_t i = 0; i < a.size(); ++i) w = std::max(w, std::abs(a.data()[i] - b[static_cast<std::size_t>(i)]));
  return w;
}
double max_abs(const Eigen::VectorXd& a, const std::vector<double>& b) {
  REQUIRE(static_cast<std::size_t>(a.size()) == b.size());
  double w = 0;
  for (index_t i = 0; i < a.size(); ++i) w = std::max(w, std::abs(a[i] - b[static_cast<std::size_t>(i)]));
  return w;
}
}  // namespace

TEST_SUITE("text") {
  TEST_CASE("TF-IDF + PCA equals scikit-learn (covariance and Gram routes)") {
    const auto g = testing::golden("text_tfidf");
    const auto train = read_descriptions(corpus("tfidf_train.txt"));
    const auto test = read_descriptions(corpus("tfidf_test.txt"));
    for (const char* tag_c : {"cov", "gram"}) {
      const std::string tag = tag_c;
      CAPTURE(tag);
      std::vector<std::string> docs = train;
      if (tag == "gram") docs.resize(30);
      const index_t k = tag == "cov" ? 6 : 5;
      TfidfPca m({.utf8 = Utf8Errors::replace});
      m.fit(docs, k);
      if (tag == "cov") CHECK(m.n_features() <= 150);
      else CHECK(m.n_features() > 30);
      const auto& p = m.pca();
      CHECK(max_abs(p.mean(), g.at(tag + "_mean").values<double>()) < 1e-14);
      CHECK(max_abs(p.components(), g.at(tag + "_components").values<double>()) < 1e-10);
      CHECK(max_abs(p.explained_variance(), g.at(tag + "_explained_variance").values<double>()) < 1e-12);
      CHECK(max_abs(p.explained_variance_ratio(), g.at(tag + "_explained_variance_ratio").values<double>()) < 1e-12);
      CHECK(max_abs(p.singular_values(), g.at(tag + "_singular_values").values<double>()) < 1e-12);
      CHECK(max_abs(m.transform(docs), g.at(tag + "_train_embeddings").values<double>()) < 1e-10);
      CHECK(max_abs(m.transform(test), g.at(tag + "_test_embeddings").values<double>()) < 1e-10);
      const auto f = m.transform_f32(test);
      CHECK(f.shape() == Shape{static_cast<index_t>(test.size()), k});
    }
  }
  TEST_CASE("PCA bad input: too many components, one sample, rank deficiency") {
    TfidfPca m;
    CHECK_THROWS_WITH_AS(m.fit({"red car", "blue bus", "green tree"}, 4),
                         doctest::Contains("must be between 1 and min(n_samples, n_features)"), ValueError);
    CHECK_THROWS_WITH_AS(m.fit({"red car road"}, 1), doctest::Contains("at least 2"), ValueError);
    CHECK_THROWS_AS(m.fit({"red car", "blue bus"}, 0), ValueError);
    // K = n_samples: centred data has rank n - 1, the last component is zero (documented).
    m.fit({"red car", "blue bus", "green tree"}, 3);
    CHECK(m.pca().components().row(2).norm() == 0.0);
    CHECK(m.pca().explained_variance()[2] == 0.0);
    CHECK(m.pca().components().row(0).norm() == doctest::Approx(1.0));
    const auto y = m.transform({"red car"});
    CHECK(y(0, 2) == 0.0);
    // Identical documents: zero variance everywhere, all components zero, no NaN.
    TfidfPca same;
    same.fit({"road", "road", "road"}, 1);
    CHECK(same.transform({"road", "car"}).allFinite());
  }
  TEST_CASE("fitted model save / load round trip and validation") {
    const auto train = read_descriptions(corpus("tfidf_train.txt"));
    const auto test = read_descriptions(corpus("tfidf_test.txt"));
    TfidfPca m({.utf8 = Utf8Errors::replace});
    m.fit(train, 6);
    const auto dir = std::filesystem::temp_directory_path() / ("mssplace_text_" + std::to_string(::getpid()));
    std::filesystem::create_directories(dir);
    const std::string path = (dir / "model.safetensors").string();
    m.save(path);
    const auto l = TfidfPca::load(path, {.utf8 = Utf8Errors::replace});
    CHECK(l.tfidf().vocabulary() == m.tfidf().vocabulary());
    CHECK(l.n_components() == 6);
    CHECK(l.pca().n_samples() == 150);
    CHECK((l.transform(test) - m.transform(test)).cwiseAbs().maxCoeff() == 0.0);
    // Corrupted files give IoError naming the problem.
    auto st = io::SafeTensors::load(path);
    st.metadata["format"] = "something else";
    CHECK_THROWS_WITH_AS(TfidfPca::from_safetensors(st), doctest::Contains("not a mssplace TF-IDF+PCA model"), IoError);
    st = io::SafeTensors::load(path);
    st.tensors.erase("idf");
    CHECK_THROWS_WITH_AS(TfidfPca::from_safetensors(st), doctest::Contains("missing tensor 'idf'"), IoError);
    st = io::SafeTensors::load(path);
    st.put<double>("mean", Shape{3}, std::vector<double>{1, 2, 3});
    CHECK_THROWS_AS(TfidfPca::from_safetensors(st), IoError);
    st = io::SafeTensors::load(path);
    std::string v = "zeta\nalpha\n";
    st.put_raw("vocabulary", io::DType::U8, Shape{static_cast<index_t>(v.size())}, v.data(), v.size());
    CHECK_THROWS_AS(TfidfPca::from_safetensors(st), IoError);
    std::filesystem::remove_all(dir);
  }
}
