#include <doctest/doctest.h>

#include <mssplace/text/tfidf.hpp>
#include <mssplace/text/unicode.hpp>

using namespace mssplace;
using namespace mssplace::text;

TEST_SUITE("text") {
  TEST_CASE("utf-8 decoding: valid, strict errors, Python-style replacement") {
    CHECK(decode_utf8("a\xc3\xa9\xe6\x9d\xb1\xf0\x9f\x98\x80") == std::u32string{U'a', 0xE9, 0x6771, 0x1F600});
    CHECK_THROWS_AS(decode_utf8("ok \xff"), ValueError);
    CHECK_THROWS_WITH_AS(decode_utf8("ab\xc3(", Utf8Errors::strict, "line 3"),
                         doctest::Contains("line 3: invalid UTF-8 byte 0xc3 at byte offset 2"), ValueError);
    // Python: b"\xff\xfe".decode(errors="replace") -> 2 x U+FFFD; b"\xc3(" -> U+FFFD "(";
    // b"\xe2\x82 " -> one U+FFFD (maximal subpart) then " "; overlong / surrogate leads are single errors.
    CHECK(decode_utf8("\xff\xfe", Utf8Errors::replace) == std::u32string{0xFFFD, 0xFFFD});
    CHECK(decode_utf8("\xc3(", Utf8Errors::replace) == std::u32string{0xFFFD, U'('});
    CHECK(decode_utf8("\xe2\x82 ", Utf8Errors::replace) == std::u32string{0xFFFD, U' '});
    CHECK(decode_utf8("\xe0\x80\x80", Utf8Errors::replace) == std::u32string{0xFFFD, 0xFFFD, 0xFFFD});
    CHECK(decode_utf8("\xed\xa0\x80", Utf8Errors::replace) == std::u32string{0xFFFD, 0xFFFD, 0xFFFD});
    CHECK(decode_utf8("\xf0\x9f\x98", Utf8Errors::replace) == std::u32string{0xFFFD});
    CHECK(encode_utf8(decode_utf8("h\xc3\xa9llo \xe6\x9d\xb1")) == "h\xc3\xa9llo \xe6\x9d\xb1");
  }
  TEST_CASE("lowercase follows Python str.lower()") {
    CHECK(encode_utf8(lower(decode_utf8("ABC \xc3\x89""COLE"))) == "abc \xc3\xa9""cole");             // ÉCOLE
    CHECK(encode_utf8(lower(decode_utf8("\xc4\xb0"))) == "i\xcc\x87");                             // İ -> i + U+0307
    CHECK(encode_utf8(lower(decode_utf8("\xce\x9f\xce\x94\xce\x9f\xce\xa3"))) == "\xce\xbf\xce\xb4\xce\xbf\xcf\x82");  // ΟΔΟΣ -> οδος (final sigma)
    CHECK(encode_utf8(lower(decode_utf8("\xce\xa3"))) == "\xcf\x83");                              // lone Σ -> σ
    CHECK(encode_utf8(lower(decode_utf8("\xce\xa3\xce\x91\xce\xa3"))) == "\xcf\x83\xce\xb1\xcf\x82");  // ΣΑΣ -> σας
    CHECK(encode_utf8(lower(decode_utf8("STRA\xc3\x9f""E"))) == "stra\xc3\x9f""e");                  // ß unchanged
  }
  TEST_CASE("word characters follow re's \\w for str") {
    CHECK(is_word_char(U'a'));
    CHECK(is_word_char(U'_'));
    CHECK(is_word_char(U'7'));
    CHECK(is_word_char(0xE9));     // é
    CHECK(is_word_char(0x6771));   // 東
    CHECK(is_word_char(0x0663));   // Arabic-Indic digit three
    CHECK(is_word_char(0x00B2));   // superscript two (numeric)
    CHECK_FALSE(is_word_char(0x0301));  // combining acute (Mn) splits words, as in Python
    CHECK_FALSE(is_word_char(U'-'));
    CHECK_FALSE(is_word_char(0xFFFD));
    CHECK_FALSE(is_word_char(0x00A0));
  }
  TEST_CASE("tokenizer: maximal runs of two or more word characters") {
    using V = std::vector<std::string>;
    CHECK(tokenize("A red car, the CAR is red!") == V{"red", "car", "the", "car", "is", "red"});
    CHECK(tokenize("e-mail foo@bar.com 2024-05-01 a b") == V{"mail", "foo", "bar", "com", "2024", "05", "01"});
    CHECK(tokenize("snake_case __x__") == V{"snake_case", "__x__"});
    CHECK(tokenize("Cafe\xcc\x81 caf\xc3\xa9") == V{"cafe", "caf\xc3\xa9"});
    CHECK(tokenize("").empty());
    CHECK(tokenize("   ! ? a").empty());
    CHECK(tokenize("ab\xff""cd", Utf8Errors::replace) == V{"ab", "cd"});
    CHECK_THROWS_AS(tokenize("ab\xff""cd"), ValueError);
  }
}

#include "support/testing.hpp"

TEST_SUITE("text") {
  TEST_CASE("every code point: lower() and \\w equal Python 3.11's (hash of all 1,112,064)") {
    const auto g = testing::golden("text_tfidf");
    const auto want = g.at("unicode_fnv1a").values<std::uint8_t>();
    std::uint64_t expect = 0;
    for (int i = 7; i >= 0; --i) expect = (expect << 8) | want[static_cast<std::size_t>(i)];
    std::uint64_t h = 0xCBF29CE484222325ull;
    auto mix = [&](unsigned char b) { h = (h ^ b) * 0x100000001B3ull; };
    for (char32_t c = 0; c < 0x110000; ++c) {
      if (c >= 0xD800 && c <= 0xDFFF) continue;
      const char32_t one[1] = {c};
      for (char32_t l : lower(std::u32string_view(one, 1)))
        for (int k = 0; k < 4; ++k) mix(static_cast<unsigned char>((l >> (8 * k)) & 0xFF));
      mix(is_word_char(c) ? 1 : 0);
    }
    CHECK(h == expect);
  }
}
