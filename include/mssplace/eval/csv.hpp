#pragma once
// A small, strict CSV reader/writer for the evaluation and dataset-split tables
// (pandas to_csv output, PointNetVLAD location files): RFC 4180 quoting ("a,b",
// doubled quotes), LF or CRLF line ends, a header row, an empty first header
// name for a pandas index column. Every error names the file, line and column.
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <string>
#include <string_view>
#include <vector>

#include "mssplace/core/error.hpp"
#include "mssplace/core/shape.hpp"
#include "mssplace/io/atomic_file.hpp"

namespace mssplace::eval {

struct CsvTable {
  std::string source = "<memory>";
  std::vector<std::string> header;
  std::vector<std::vector<std::string>> rows;

  index_t size() const { return static_cast<index_t>(rows.size()); }
  /// Column position, or -1 when absent.
  int find(std::string_view name) const {
    for (std::size_t i = 0; i < header.size(); ++i)
      if (header[i] == name) return static_cast<int>(i);
    return -1;
  }
  /// Column position; IoError naming the file and the columns it has when absent.
  int column(std::string_view name) const {
    const int c = find(name);
    if (c < 0) {
      std::string have;
      for (const auto& h : header) have += (have.empty() ? "" : ", ") + (h.empty() ? std::string("<index>") : h);
      fail<IoError>(source, ": missing column '", name, "' (columns: ", have, ")");
    }
    return c;
  }
  const std::string& cell(index_t row, int col) const {
    return rows[static_cast<std::size_t>(row)][static_cast<std::size_t>(col)];
  }
  /// Cell as a finite double (row is 0-based over the data rows; messages use file lines).
  double number(index_t row, int col) const {
    const std::string& s = cell(row, col);
    char* end = nullptr;
    errno = 0;
    const double v = std::strtod(s.c_str(), &end);
    MSSPLACE_CHECK(!s.empty() && end == s.c_str() + s.size() && errno != ERANGE && std::isfinite(v), IoError, source,
                   ": line ", row + 2, ", column '", header[static_cast<std::size_t>(col)], "': '", s,
                   "' is not a finite number");
    return v;
  }
  /// Cell as a boolean: true/false, True/False, TRUE/FALSE, 1/0.
  bool boolean(index_t row, int col) const {
    const std::string& s = cell(row, col);
    if (s == "true" || s == "True" || s == "TRUE" || s == "1" || s == "1.0") return true;
    if (s == "false" || s == "False" || s == "FALSE" || s == "0" || s == "0.0") return false;
    fail<IoError>(source, ": line ", row + 2, ", column '", header[static_cast<std::size_t>(col)], "': '", s,
                  "' is not a boolean (true/false, True/False or 1/0)");
  }
};

/// Parses CSV text; all rows must have as many fields as the header. Blank lines are skipped.
inline CsvTable parse_csv(std::string_view text, const std::string& name = "<memory>") {
  CsvTable t;
  t.source = name;
  std::vector<std::string> fields;
  std::string field;
  std::size_t i = 0, line = 1;
  bool have_header = false;
  const std::size_t n = text.size();
  if (n >= 3 && text.substr(0, 3) == "\xEF\xBB\xBF") i = 3;  // UTF-8 BOM
  while (i < n) {
    fields.clear();
    const std::size_t start_line = line;
    const bool blank = text[i] == '\n' || text[i] == '\r';  // a quoted "" is an empty field, not a blank line
    // One record.
    while (true) {
      field.clear();
      if (i < n && text[i] == '"') {
        ++i;
        while (true) {
          MSSPLACE_CHECK(i < n, IoError, name, ": line ", start_line, ": unterminated quoted field");
          if (text[i] == '"') {
            if (i + 1 < n && text[i + 1] == '"') {
              field += '"';
              i += 2;
              continue;
            }
            ++i;
            break;
          }
          if (text[i] == '\n') ++line;
          field += text[i++];
        }
        MSSPLACE_CHECK(i >= n || text[i] == ',' || text[i] == '\n' || text[i] == '\r', IoError, name, ": line ", line,
                       ": characters after a closing quote");
      } else {
        while (i < n && text[i] != ',' && text[i] != '\n' && text[i] != '\r') field += text[i++];
      }
      fields.push_back(field);
      if (i < n && text[i] == ',') {
        ++i;
        continue;
      }
      if (i < n && text[i] == '\r') ++i;
      if (i < n && text[i] == '\n') {
        ++i;
        ++line;
      }
      break;
    }
    if (blank) continue;
    if (!have_header) {
      t.header = fields;
      have_header = true;
      continue;
    }
    MSSPLACE_CHECK(fields.size() == t.header.size(), IoError, name, ": line ", start_line, " has ", fields.size(),
                   " fields, the header has ", t.header.size());
    t.rows.push_back(fields);
  }
  MSSPLACE_CHECK(have_header, IoError, name, ": empty CSV file (no header)");
  return t;
}

inline CsvTable read_csv(const std::string& path) { return parse_csv(io::read_file(path), path); }

/// One CSV field, quoted when needed.
inline std::string csv_field(std::string_view s) {
  if (s.find_first_of(",\"\n\r") == std::string_view::npos) return std::string(s);
  std::string out = "\"";
  for (char c : s) {
    if (c == '"') out += '"';
    out += c;
  }
  return out + '"';
}

/// Serialises a table (header + rows) as CSV text with LF line ends.
inline std::string format_csv(const std::vector<std::string>& header, const std::vector<std::vector<std::string>>& rows) {
  std::string out;
  auto line = [&](const std::vector<std::string>& f) {
    for (std::size_t i = 0; i < f.size(); ++i) {
      if (i) out += ',';
      out += csv_field(f[i]);
    }
    if (f.size() == 1 && f[0].empty()) out += "\"\"";  // a lone empty field is not a blank line
    out += '\n';
  };
  line(header);
  for (const auto& r : rows) line(r);
  return out;
}

}  // namespace mssplace::eval
