// io/csv.hpp, the one CSV reader (dataset splits, per-camera description files,
// evaluation tables, PointNetVLAD location files): quoting, line ends, BOM, field counts; every cell through number() and boolean(); an
// accepted table must survive format_csv -> parse_csv unchanged.
#include <mssplace/io/csv.hpp>

#include "fuzz_support.hpp"

using namespace mssplace;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  io::CsvTable t;
  if (!fuzz::accepted([&] { t = io::parse_csv(fuzz::bytes(data, size), "fuzz.csv"); })) return 0;
  std::vector<std::vector<std::string>> rows;
  for (std::size_t r = 0; r < t.size(); ++r) {
    FUZZ_ASSERT(t.row(r).size() == t.header().size());
    for (int c = 0; c < static_cast<int>(t.header().size()); ++c) {
      fuzz::accepted([&] { FUZZ_ASSERT(std::isfinite(t.number(r, c))); });
      fuzz::accepted([&] { (void)t.boolean(r, c); });
    }
    rows.push_back(t.row(r));
  }
  if (!t.header().empty() && t.header()[0].rfind("\xEF\xBB\xBF", 0) == 0) return 0;  // a second BOM is data
  const auto back = io::parse_csv(io::format_csv(t.header(), rows), "round trip");
  FUZZ_ASSERT(back.header() == t.header() && back.size() == t.size());
  for (std::size_t r = 0; r < t.size(); ++r) FUZZ_ASSERT(back.row(r) == t.row(r));
  return 0;
}
