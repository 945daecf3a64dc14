#pragma once
// TfidfPca: TfidfVectorizer() followed by PCA(n_components=K, svd_solver="full"),
// the offline text pipeline behind MSSPlace's "tfidf_pca" 128-D embeddings,
// fitted on training descriptions, saved to / loaded from one safetensors file:
//   vocabulary  U8  [bytes]   terms in sorted order, each followed by '\n'
//   idf         F64 [V]       components  F64 [K, V]     mean F64 [V]
//   explained_variance, explained_variance_ratio, singular_values  F64 [K]
//   __metadata__: format = "mssplace.tfidf_pca", version = "1", n_samples, unicode.
// Saving is atomic (io::write_file_atomic); loading validates every part.
//
// Description files (read_descriptions): UTF-8, one description per line;
// '\n' separates lines, one trailing '\r' per line is dropped (CRLF files), a
// final newline does not start an extra description, and empty lines are kept
// as empty descriptions (all-zero TF-IDF rows) so output row i is line i.
#include <string>
#include <string_view>
#include <vector>

#include "mssplace/core/tensor.hpp"
#include "mssplace/io/safetensors.hpp"
#include "mssplace/text/pca.hpp"
#include "mssplace/text/tfidf.hpp"

namespace mssplace::text {

/// Splits file contents into descriptions (see the header comment for the rules).
inline std::vector<std::string> split_lines(std::string_view data) {
  std::vector<std::string> out;
  std::size_t pos = 0;
  while (pos < data.size()) {
    std::size_t e = data.find('\n', pos);
    if (e == std::string_view::npos) e = data.size();
    std::string_view line = data.substr(pos, e - pos);
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    out.emplace_back(line);
    pos = e + 1;
  }
  return out;
}
inline std::vector<std::string> read_descriptions(const std::string& path) { return split_lines(io::read_file(path)); }

struct TfidfPcaOptions {
  Utf8Errors utf8 = Utf8Errors::strict;  ///< invalid UTF-8 in descriptions: throw, or U+FFFD
  PcaOptions pca{};
};

class TfidfPca {
 public:
  using Options = TfidfPcaOptions;
  static constexpr const char* format_name = "mssplace.tfidf_pca";

  TfidfPca() = default;
  explicit TfidfPca(Options o) : opts_(o), tfidf_({o.utf8}), pca_(o.pca) {}

  bool fitted() const { return pca_.fitted(); }
  index_t n_components() const { return pca_.n_components(); }
  index_t n_features() const { return tfidf_.n_features(); }
  const TfidfVectorizer& tfidf() const { return tfidf_; }
  const Pca& pca() const { return pca_; }

  /// Fits both stages on the training descriptions.
  void fit(const std::vector<std::string>& docs, index_t n_components) {
    MSSPLACE_CHECK(!docs.empty(), ValueError, "TfidfPca::fit: no descriptions");
    SparseMatrix x = tfidf_.fit_transform(docs);
    pca_.fit(x, n_components);
  }
  /// [N, K] embeddings in double (what sklearn's pca.transform(tfidf.transform(docs).toarray()) gives).
  Pca::Matrix transform(const std::vector<std::string>& docs) const {
    MSSPLACE_CHECK(fitted(), ValueError, "TfidfPca::transform: not fitted");
    return pca_.transform(tfidf_.transform(docs));
  }
  /// Same as transform, as a float32 tensor [N, K] (the dataset / model input type).
  Tensor<float> transform_f32(const std::vector<std::string>& docs) const {
    const auto y = transform(docs);
    Tensor<float> t = Tensor<float>::empty(Shape{y.rows(), y.cols()});
    t.matrix() = y.cast<float>();
    return t;
  }

  io::SafeTensors to_safetensors() const {
    MSSPLACE_CHECK(fitted(), ValueError, "TfidfPca::save: not fitted");
    io::SafeTensors st;
    std::string vocab;
    for (const auto& w : tfidf_.vocabulary()) vocab += w + '\n';
    st.put_raw("vocabulary", io::DType::U8, Shape{static_cast<index_t>(vocab.size())}, vocab.data(), vocab.size());
    const index_t k = n_components(), v = n_features();
    st.put<double>("idf", Shape{v}, tfidf_.idf());
    st.put<double>("mean", Shape{v}, std::vector<double>(pca_.mean().data(), pca_.mean().data() + v));
    st.put_raw("components", io::DType::F64, Shape{k, v}, pca_.components().data(),
               static_cast<std::size_t>(k * v) * sizeof(double));
    auto vec = [](const Eigen::VectorXd& e) { return std::vector<double>(e.data(), e.data() + e.size()); };
    st.put<double>("explained_variance", Shape{k}, vec(pca_.explained_variance()));
    st.put<double>("explained_variance_ratio", Shape{k}, vec(pca_.explained_variance_ratio()));
    st.put<double>("singular_values", Shape{k}, vec(pca_.singular_values()));
    st.metadata["format"] = format_name;
    st.metadata["version"] = "1";
    st.metadata["n_samples"] = std::to_string(pca_.n_samples());
    st.metadata["analyzer"] = "sklearn TfidfVectorizer() defaults; PCA svd_solver=full";
    st.metadata["unicode"] = "14.0.0";
    return st;
  }
  void save(const std::string& path) const { to_safetensors().save(path); }

  static TfidfPca from_safetensors(const io::SafeTensors& st, Options o = {}) {
    const std::string& src = st.source;
    auto meta = st.metadata.find("format");
    MSSPLACE_CHECK(meta != st.metadata.end() && meta->second == format_name, IoError, src,
                   ": not a mssplace TF-IDF+PCA model (metadata format is '",
                   meta == st.metadata.end() ? std::string("<missing>") : meta->second, "', expected '", format_name,
                   "')");
    auto ver = st.metadata.find("version");
    MSSPLACE_CHECK(ver != st.metadata.end() && ver->second == "1", IoError, src, ": unsupported model version");
    const auto& ve = st.at("vocabulary");
    MSSPLACE_CHECK(ve.dtype == io::DType::U8 && ve.shape.rank() == 1, IoError, src,
                   ": 'vocabulary' must be U8 [bytes]");
    std::vector<std::string> vocab;
    {
      const std::string& b = ve.bytes;
      MSSPLACE_CHECK(!b.empty() && b.back() == '\n', IoError, src, ": 'vocabulary' must end with a newline");
      std::size_t pos = 0;
      while (pos < b.size()) {
        const std::size_t e = b.find('\n', pos);
        vocab.emplace_back(b.substr(pos, e - pos));
        MSSPLACE_CHECK(!vocab.back().empty(), IoError, src, ": empty term in 'vocabulary' at index ", vocab.size() - 1);
        try {
          (void)decode_utf8(vocab.back(), Utf8Errors::strict, "vocabulary term");
        } catch (const ValueError& err) {
          fail<IoError>(src, ": ", err.what());
        }
        pos = e + 1;
      }
    }
    const auto v = static_cast<index_t>(vocab.size());
    auto f64 = [&](const char* key, const Shape& want) {
      const auto& e = st.at(key);
      MSSPLACE_CHECK(e.dtype == io::DType::F64 && e.shape == want, IoError, src, ": '", key, "' is ",
                     io::dtype_name(e.dtype), " ", e.shape.str(), ", expected F64 ", want.str());
      return e.values<double>();
    };
    const auto& ce = st.at("components");
    MSSPLACE_CHECK(ce.shape.rank() == 2 && ce.shape[1] == v, IoError, src, ": 'components' has shape ",
                   ce.shape.str(), ", expected [K, ", v, "] (one column per vocabulary term)");
    const index_t k = ce.shape[0];
    auto to_vec = [](const std::vector<double>& d) {
      return Eigen::VectorXd(Eigen::Map<const Eigen::VectorXd>(d.data(), static_cast<index_t>(d.size())));
    };
    const auto comp = f64("components", Shape{k, v});
    Pca::Matrix cm = Eigen::Map<const Pca::Matrix>(comp.data(), k, v);
    index_t n_samples = 0;
    if (auto it = st.metadata.find("n_samples"); it != st.metadata.end()) {
      try {
        n_samples = std::stoll(it->second);
      } catch (const std::exception&) {
        fail<IoError>(src, ": metadata n_samples '", it->second, "' is not an integer");
      }
    }
    TfidfPca m(o);
    try {
      m.tfidf_ = TfidfVectorizer::from_parts(std::move(vocab), f64("idf", Shape{v}), {o.utf8});
      m.pca_ = Pca::from_parts(to_vec(f64("mean", Shape{v})), std::move(cm), to_vec(f64("explained_variance", Shape{k})),
                               to_vec(f64("explained_variance_ratio", Shape{k})),
                               to_vec(f64("singular_values", Shape{k})), n_samples);
    } catch (const ValueError& err) {
      fail<IoError>(src, ": ", err.what());
    }
    return m;
  }
  static TfidfPca load(const std::string& path, Options o = {}) {
    return from_safetensors(io::SafeTensors::load(path), o);
  }

 private:
  Options opts_;
  TfidfVectorizer tfidf_;
  Pca pca_;
};

}  // namespace mssplace::text
