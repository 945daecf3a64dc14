// The TF-IDF tokenizer on arbitrary bytes (text/tfidf.hpp, text/unicode.hpp):
// strict UTF-8 (rejects) and replacement mode (never rejects); the ASCII fast
// path must agree with the Unicode path; a vectorizer fitted on the input's
// lines gives finite, L2-normalised rows.
#include <mssplace/text/tfidf.hpp>

#include "fuzz_support.hpp"

using namespace mssplace;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string doc = fuzz::bytes(data, size);
  std::vector<std::string> strict;
  const bool ok = fuzz::accepted([&] { strict = text::tokenize(doc, text::Utf8Errors::strict); });
  const auto loose = text::tokenize(doc, text::Utf8Errors::replace);
  if (ok) FUZZ_ASSERT(strict == loose);
  for (const auto& t : loose) FUZZ_ASSERT(!t.empty());
  // " é" forces the Unicode path without adding a token (one-letter words are dropped).
  if (ok) FUZZ_ASSERT(text::tokenize(doc + " \xC3\xA9", text::Utf8Errors::strict) == strict);

  std::vector<std::string> lines;
  std::size_t pos = 0;
  while (pos <= doc.size() && lines.size() < 64) {
    const std::size_t e = std::min(doc.find('\n', pos), doc.size());
    lines.push_back(doc.substr(pos, e - pos));
    pos = e + 1;
  }
  text::TfidfVectorizer v(text::TfidfOptions{text::Utf8Errors::replace});
  text::SparseMatrix m;
  if (!fuzz::accepted([&] { m = v.fit_transform(lines); })) return 0;  // e.g. no token at all
  FUZZ_ASSERT(m.rows == static_cast<index_t>(lines.size()));
  for (index_t r = 0; r < m.rows; ++r) {
    double s = 0;
    for (auto p = m.indptr[static_cast<std::size_t>(r)]; p < m.indptr[static_cast<std::size_t>(r + 1)]; ++p) {
      const double x = m.values[static_cast<std::size_t>(p)];
      FUZZ_ASSERT(std::isfinite(x));
      s += x * x;
    }
    FUZZ_ASSERT(s == 0 || std::abs(s - 1) < 1e-9);
  }
  return 0;
}
