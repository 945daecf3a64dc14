#include <doctest/doctest.h>

#include <cstdio>
#include <mssplace_app/progress/terminal.hpp>
#include <string>

using namespace mssplace;

namespace {
// Everything written to a (non-terminal) temporary file.
std::string contents(std::FILE* f) {
  std::fflush(f);
  std::rewind(f);
  std::string s;
  for (int c; (c = std::fgetc(f)) != EOF;) s += static_cast<char>(c);
  return s;
}
}  // namespace

TEST_SUITE("app/progress") {
  TEST_CASE("TerminalProgress: plain lines off a terminal, one final line per task") {
    std::FILE* f = std::tmpfile();
    REQUIRE(f);
    {
      TerminalProgress sink(f, /*plain_interval=*/1000);  // then no line for 1000 s (the first is due at once)
      ProgressTask t(&sink, "train e1", 4);
      t.update(1, {{"loss", "0.5"}});  // the first update draws (nothing drawn yet)
      t.update(2, {{"loss", "0.4"}});  // within the interval: not drawn
      t.update(4, {{"loss", "0.3"}});
    }
    const std::string out = contents(f);
    std::fclose(f);
    CHECK(out.find("[train e1] 1/4 25%  loss 0.5  ETA ") == 0);
    CHECK(out.find("2/4") == std::string::npos);
    CHECK(out.find("[train e1] 4/4 100%  loss 0.3  done in ") != std::string::npos);
    CHECK(out.find('\r') == std::string::npos);  // no redraws in a log file
    CHECK(out.find("#") == std::string::npos);   // and no bar
  }
}
