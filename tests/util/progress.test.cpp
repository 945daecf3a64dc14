#include <doctest/doctest.h>

#include <mssplace/util/progress.hpp>
#include <stdexcept>
#include <string>
#include <vector>

using namespace mssplace;

namespace {
// Records every call, so the order and the arguments can be checked.
struct RecordingSink final : ProgressSink {
  std::vector<std::string> calls;
  void begin(const std::string& label, long long total) override {
    calls.push_back("begin " + label + " " + std::to_string(total));
  }
  void update(long long done, const ProgressFields& f) override {
    std::string s = "update " + std::to_string(done);
    for (const auto& [k, v] : f) s += " " + k + "=" + v;
    calls.push_back(s);
  }
  void end() override { calls.push_back("end"); }
};
}  // namespace

TEST_SUITE("util") {
  TEST_CASE("ProgressTask: begin, updates and one end, also when the work stops on an exception") {
    RecordingSink sink;
    {
      ProgressTask t(&sink, "train e1", 3);
      CHECK(static_cast<bool>(t));
      t.update(1, {{"loss", format_number(0.41, "%.4f")}});
      t.end();
      t.end();  // a second end() reports nothing
    }
    CHECK(sink.calls == std::vector<std::string>{"begin train e1 3", "update 1 loss=0.4100", "end"});
    sink.calls.clear();
    try {
      ProgressTask t(&sink, "e2", 5);
      t.update(2);
      throw std::runtime_error("stop");
    } catch (const std::runtime_error&) {
    }
    CHECK(sink.calls == std::vector<std::string>{"begin e2 5", "update 2", "end"});
  }

  TEST_CASE("ProgressTask without a sink reports nowhere") {
    ProgressTask t(nullptr, "quiet", 10);
    CHECK_FALSE(static_cast<bool>(t));
    t.update(5, {{"a", "b"}});
    t.end();
    CHECK(format_number(1e-3, "%.0e") == "1e-03");
  }
}
