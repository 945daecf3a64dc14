#pragma once
// TF-IDF equal to scikit-learn's TfidfVectorizer() with default arguments
// (sklearn 1.2): lowercase (Python str.lower(), see text/unicode.hpp), tokens
// = token_pattern r"(?u)\b\w\w+\b", i.e. every maximal run of two or more word
// characters; raw term counts; vocabulary = every term of the fitted documents
// in code-point (= UTF-8 byte) order; smooth idf = ln((1 + n) / (1 + df)) + 1;
// rows scaled to unit l2 norm (an all-zero row stays zero). The result is a
// sparse CSR matrix in double, like sklearn's float64 output.
//
// Documented edge cases: an empty description (or one without any token) is an
// all-zero row; words never seen at fit time are ignored at transform time;
// fitting on documents without a single token throws ValueError (sklearn: "empty
// vocabulary"); invalid UTF-8 throws ValueError naming the description under
// Utf8Errors::strict, and becomes U+FFFD (a token separator) under ::replace.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <string>
#include <string_view>
#include <unordered_map>
#include <vector>

#include "mssplace/core/error.hpp"
#include "mssplace/core/parallel.hpp"
#include "mssplace/core/shape.hpp"
#include "mssplace/text/unicode.hpp"

namespace mssplace::text {

/// Compressed sparse rows; column indices strictly increasing within a row.
struct SparseMatrix {
  index_t rows = 0, cols = 0;
  std::vector<std::int64_t> indptr{0};  ///< rows + 1 entries
  std::vector<std::int32_t> indices;
  std::vector<double> values;

  index_t nnz() const { return static_cast<index_t>(values.size()); }
  /// Dense copy (tests and small inputs only).
  std::vector<double> dense() const {
    std::vector<double> d(static_cast<std::size_t>(rows * cols), 0.0);
    for (index_t r = 0; r < rows; ++r)
      for (auto p = indptr[static_cast<std::size_t>(r)]; p < indptr[static_cast<std::size_t>(r + 1)]; ++p)
        d[static_cast<std::size_t>(r * cols + indices[static_cast<std::size_t>(p)])] = values[static_cast<std::size_t>(p)];
    return d;
  }
};

/// scikit-learn's default analyzer: str.lower() then every maximal run of >= 2
/// word characters, in order of appearance (UTF-8 strings).
inline std::vector<std::string> tokenize(std::string_view doc, Utf8Errors errors = Utf8Errors::strict,
                                         std::string_view where = "description") {
  std::vector<std::string> out;
  if (std::all_of(doc.begin(), doc.end(), [](char c) { return static_cast<unsigned char>(c) < 0x80; })) {
    // ASCII fast path (same rules: [A-Za-z0-9_] are the word characters, A-Z lowercased).
    auto word = [](char c) { return is_word_char(static_cast<unsigned char>(c)); };
    std::size_t i = 0;
    while (i < doc.size()) {
      if (!word(doc[i])) {
        ++i;
        continue;
      }
      std::size_t j = i;
      while (j < doc.size() && word(doc[j])) ++j;
      if (j - i >= 2) {
        std::string w(doc.substr(i, j - i));
        for (char& c : w)
          if (c >= 'A' && c <= 'Z') c = static_cast<char>(c + 32);
        out.push_back(std::move(w));
      }
      i = j;
    }
    return out;
  }
  const std::u32string s = lower(decode_utf8(doc, errors, where));
  const std::size_t n = s.size();
  std::size_t i = 0;
  while (i < n) {
    if (!is_word_char(s[i])) {
      ++i;
      continue;
    }
    std::size_t j = i;
    while (j < n && is_word_char(s[j])) ++j;
    if (j - i >= 2) out.push_back(encode_utf8(std::u32string_view(s).substr(i, j - i)));
    i = j;
  }
  return out;
}

struct TfidfOptions {
  Utf8Errors utf8 = Utf8Errors::strict;  ///< what invalid UTF-8 in a description does
};

class TfidfVectorizer {
 public:
  using Options = TfidfOptions;

  TfidfVectorizer() = default;
  explicit TfidfVectorizer(Options o) : opts_(o) {}

  /// A fitted vectorizer from its parts (e.g. loaded from a file); validates them.
  static TfidfVectorizer from_parts(std::vector<std::string> vocabulary, std::vector<double> idf, Options o = {}) {
    MSSPLACE_CHECK(vocabulary.size() == idf.size(), ValueError, "TfidfVectorizer: ", vocabulary.size(),
                   " vocabulary terms but ", idf.size(), " idf values");
    MSSPLACE_CHECK(!vocabulary.empty(), ValueError, "TfidfVectorizer: empty vocabulary");
    for (std::size_t i = 0; i < vocabulary.size(); ++i) {
      MSSPLACE_CHECK(i == 0 || vocabulary[i - 1] < vocabulary[i], ValueError,
                     "TfidfVectorizer: vocabulary is not strictly sorted at term ", i, " ('", vocabulary[i], "')");
      MSSPLACE_CHECK(std::isfinite(idf[i]) && idf[i] >= 1.0, ValueError, "TfidfVectorizer: idf[", i, "] = ", idf[i],
                     " (smooth idf is always >= 1)");
    }
    TfidfVectorizer v(o);
    v.vocab_ = std::move(vocabulary);
    v.idf_ = std::move(idf);
    v.build_index();
    return v;
  }

  bool fitted() const { return !vocab_.empty(); }
  index_t n_features() const { return static_cast<index_t>(vocab_.size()); }
  const std::vector<std::string>& vocabulary() const { return vocab_; }
  const std::vector<double>& idf() const { return idf_; }
  const Options& options() const { return opts_; }
  /// Column of a term, or -1 when it is not in the vocabulary.
  std::int32_t index_of(const std::string& term) const {
    auto it = index_.find(term);
    return it == index_.end() ? -1 : it->second;
  }

  void fit(const std::vector<std::string>& docs) { fit_tokens(tokenize_all(docs)); }
  SparseMatrix transform(const std::vector<std::string>& docs) const {
    MSSPLACE_CHECK(fitted(), ValueError, "TfidfVectorizer::transform: not fitted");
    return transform_tokens(tokenize_all(docs));
  }
  SparseMatrix fit_transform(const std::vector<std::string>& docs) {
    auto toks = tokenize_all(docs);
    fit_tokens(toks);
    return transform_tokens(toks);
  }

 private:
  std::vector<std::vector<std::string>> tokenize_all(const std::vector<std::string>& docs) const {
    std::vector<std::vector<std::string>> toks(docs.size());
    const auto n = static_cast<std::int64_t>(docs.size());
    std::vector<std::string> errors(static_cast<std::size_t>(num_threads()));
    parallel_chunks(n, [&](int t, std::int64_t lo, std::int64_t hi) {
      for (std::int64_t i = lo; i < hi; ++i) {
        try {
          toks[static_cast<std::size_t>(i)] =
              tokenize(docs[static_cast<std::size_t>(i)], opts_.utf8, mssplace::detail::cat("description ", i + 1));
        } catch (const Error& e) {
          if (errors[static_cast<std::size_t>(t)].empty()) errors[static_cast<std::size_t>(t)] = e.what();
          return;
        }
      }
    }, 64);
    for (const auto& e : errors)
      if (!e.empty()) throw ValueError(e);
    return toks;
  }

  void fit_tokens(const std::vector<std::vector<std::string>>& toks) {
    // term -> {document frequency, 1 + index of the last document that counted it}
    std::unordered_map<std::string, std::pair<std::int64_t, std::int64_t>> df;
    for (std::size_t d = 0; d < toks.size(); ++d) {
      const auto tag = static_cast<std::int64_t>(d) + 1;
      for (const auto& w : toks[d]) {
        auto& e = df[w];
        if (e.second != tag) {
          ++e.first;
          e.second = tag;
        }
      }
    }
    MSSPLACE_CHECK(!df.empty(), ValueError, "TfidfVectorizer::fit: empty vocabulary (none of the ", toks.size(),
                   " descriptions contains a word of two or more letters/digits)");
    vocab_.clear();
    vocab_.reserve(df.size());
    for (const auto& [w, c] : df) vocab_.push_back(w);
    std::sort(vocab_.begin(), vocab_.end());  // byte order of UTF-8 == code-point order (Python's sort)
    const double n = static_cast<double>(toks.size());
    idf_.resize(vocab_.size());
    for (std::size_t i = 0; i < vocab_.size(); ++i)
      idf_[i] = std::log((1.0 + n) / (1.0 + static_cast<double>(df[vocab_[i]].first))) + 1.0;
    build_index();
  }

  SparseMatrix transform_tokens(const std::vector<std::vector<std::string>>& toks) const {
    const auto n = static_cast<std::int64_t>(toks.size());
    std::vector<std::vector<std::pair<std::int32_t, double>>> rows(toks.size());
    parallel_for(0, n, [&](std::int64_t d) {
      auto& row = rows[static_cast<std::size_t>(d)];
      std::vector<std::int32_t> ids;
      ids.reserve(toks[static_cast<std::size_t>(d)].size());
      for (const auto& w : toks[static_cast<std::size_t>(d)]) {
        auto it = index_.find(w);
        if (it != index_.end()) ids.push_back(it->second);  // unseen words are ignored
      }
      std::sort(ids.begin(), ids.end());
      double ss = 0;
      for (std::size_t i = 0; i < ids.size();) {
        std::size_t j = i;
        while (j < ids.size() && ids[j] == ids[i]) ++j;
        const double v = static_cast<double>(j - i) * idf_[static_cast<std::size_t>(ids[i])];
        row.emplace_back(ids[i], v);
        ss += v * v;
        i = j;
      }
      if (ss > 0) {
        const double norm = std::sqrt(ss);
        for (auto& e : row) e.second /= norm;
      }
    }, 64);
    SparseMatrix m;
    m.rows = n;
    m.cols = n_features();
    m.indptr.assign(1, 0);
    m.indptr.reserve(toks.size() + 1);
    std::size_t nnz = 0;
    for (const auto& r : rows) nnz += r.size();
    m.indices.reserve(nnz);
    m.values.reserve(nnz);
    for (const auto& r : rows) {
      for (const auto& [c, v] : r) {
        m.indices.push_back(c);
        m.values.push_back(v);
      }
      m.indptr.push_back(static_cast<std::int64_t>(m.indices.size()));
    }
    return m;
  }

  void build_index() {
    index_.clear();
    index_.reserve(vocab_.size());
    for (std::size_t i = 0; i < vocab_.size(); ++i) index_.emplace(vocab_[i], static_cast<std::int32_t>(i));
  }

  Options opts_;
  std::vector<std::string> vocab_;
  std::vector<double> idf_;
  std::unordered_map<std::string, std::int32_t> index_;
};

}  // namespace mssplace::text
