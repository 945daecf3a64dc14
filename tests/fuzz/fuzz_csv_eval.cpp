// eval/csv.hpp (evaluation tables, PointNetVLAD location files): the strict
// reader; every cell through number() and boolean(); format_csv -> parse_csv
// must give the same table back.
#include <mssplace/eval/csv.hpp>

#include "fuzz_support.hpp"

using namespace mssplace;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  eval::CsvTable t;
  if (!fuzz::accepted([&] { t = eval::parse_csv(fuzz::bytes(data, size), "fuzz.csv"); })) return 0;
  for (index_t r = 0; r < t.size(); ++r) {
    FUZZ_ASSERT(t.rows[static_cast<std::size_t>(r)].size() == t.header.size());
    for (int c = 0; c < static_cast<int>(t.header.size()); ++c) {
      fuzz::accepted([&] { FUZZ_ASSERT(std::isfinite(t.number(r, c))); });
      fuzz::accepted([&] { (void)t.boolean(r, c); });
    }
  }
  if (!t.header.empty() && t.header[0].rfind("\xEF\xBB\xBF", 0) == 0) return 0;  // a second BOM is data
  const auto back = eval::parse_csv(eval::format_csv(t.header, t.rows), "round trip");
  FUZZ_ASSERT(back.header == t.header && back.rows == t.rows);
  return 0;
}
