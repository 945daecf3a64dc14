#include <doctest/doctest.h>

#include <mssplace/text/tfidf.hpp>
#include <mssplace/text/tfidf_pca.hpp>

#include "support/testing.hpp"

using namespace mssplace;
using namespace mssplace::text;

namespace {
std::vector<std::string> golden_vocab(const io::SafeTensors& g, const std::string& key) {
  const std::string& b = g.at(key).bytes;
  std::vector<std::string> out;
  std::size_t pos = 0;
  while (pos < b.size()) {
    const auto e = b.find('\n', pos);
    out.push_back(b.substr(pos, e - pos));
    pos = e + 1;
  }
  return out;
}
std::string corpus(const char* name) { return std::string(MSSPLACE_GOLDEN_DIR) + "/text/" + name; }
}  // namespace

TEST_SUITE("text") {
  TEST_CASE("TF-IDF equals scikit-learn's TfidfVectorizer() on the golden corpus") {
    const auto g = testing::golden("text_tfidf");
    const auto train = read_descriptions(corpus("tfidf_train.txt"));
    REQUIRE(train.size() == 150);
    CHECK(train[2].empty());
    for (const char* tag : {"cov", "gram"}) {
      CAPTURE(tag);
      std::vector<std::string> docs = train;
      if (std::string(tag) == "gram") docs.resize(30);
      TfidfVectorizer vec({Utf8Errors::replace});
      const SparseMatrix x = vec.fit_transform(docs);
      CHECK(vec.vocabulary() == golden_vocab(g, std::string(tag) + "_vocabulary"));
      const auto idf = g.at(std::string(tag) + "_idf").values<double>();
      REQUIRE(idf.size() == vec.idf().size());
      for (std::size_t i = 0; i < idf.size(); ++i) CHECK(vec.idf()[i] == doctest::Approx(idf[i]).epsilon(1e-14));
      const auto want = g.at(std::string(tag) + "_tfidf").values<double>();
      const auto got = x.dense();
      REQUIRE(got.size() == want.size());
      double worst = 0;
      for (std::size_t i = 0; i < got.size(); ++i) worst = std::max(worst, std::abs(got[i] - want[i]));
      CHECK(worst < 1e-14);
      // Column indices strictly increasing within each row.
      for (index_t r = 0; r < x.rows; ++r)
        for (auto p = x.indptr[r] + 1; p < x.indptr[r + 1]; ++p) CHECK(x.indices[p - 1] < x.indices[p]);
    }
  }
  TEST_CASE("TF-IDF edge cases: empty rows, unseen words, empty vocabulary, strict UTF-8") {
    TfidfVectorizer vec;
    const auto x = vec.fit_transform({"red car", "", "red red road"});
    CHECK(vec.vocabulary() == std::vector<std::string>{"car", "red", "road"});
    CHECK(x.indptr == std::vector<std::int64_t>{0, 2, 2, 4});
    // idf = ln(4 / (1 + df)) + 1
    CHECK(vec.idf()[0] == doctest::Approx(std::log(4.0 / 2.0) + 1));
    CHECK(vec.idf()[1] == doctest::Approx(std::log(4.0 / 3.0) + 1));
    const auto y = vec.transform({"unknown words only", "CAR xyz"});
    CHECK(y.indptr == std::vector<std::int64_t>{0, 0, 1});
    CHECK(y.values[0] == doctest::Approx(1.0));
    TfidfVectorizer empty;
    CHECK_THROWS_WITH_AS(empty.fit({"", "a b c", "!!"}), doctest::Contains("empty vocabulary"), ValueError);
    TfidfVectorizer strict;
    CHECK_THROWS_WITH_AS(strict.fit({"fine", "bad \xff byte"}), doctest::Contains("description 2"), ValueError);
    CHECK_THROWS_AS(TfidfVectorizer().transform({"x"}), ValueError);
    CHECK_THROWS_AS(TfidfVectorizer::from_parts({"b", "a"}, {1.0, 1.0}), ValueError);
  }
  TEST_CASE("description files: CRLF, empty lines, final newline") {
    CHECK(split_lines("a\r\n\nb\n") == std::vector<std::string>{"a", "", "b"});
    CHECK(split_lines("a\nb") == std::vector<std::string>{"a", "b"});
    CHECK(split_lines("\n") == std::vector<std::string>{""});
    CHECK(split_lines("").empty());
    CHECK_THROWS_AS(read_descriptions("/nonexistent/file.txt"), IoError);
  }
}
