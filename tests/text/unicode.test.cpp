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
