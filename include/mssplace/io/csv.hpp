#pragma once
// Minimal RFC-4180 CSV, the one reader/writer of the library: the pandas-written
// split files (train.csv, ...), the per-camera description files, evaluation
// tables and PointNetVLAD location files. Fields may be quoted ("a, b" and ""
// escapes), LF or CRLF line ends, a UTF-8 byte-order mark; a pandas index column
// appears as a header named "" (or "Unnamed: 0"). Every error names the file,
// the line and the problem.
#include <charconv>
#include <cmath>
#include <string>
#include <string_view>
#include <vector>

#include "mssplace/core/error.hpp"
#include "mssplace/io/atomic_file.hpp"

namespace mssplace::io {

class CsvTable {
 public:
  CsvTable() = default;
  CsvTable(std::string path, std::vector<std::string> header, std::vector<std::vector<std::string>> rows)
      : path_(std::move(path)), header_(std::move(header)), rows_(std::move(rows)) {}

  const std::string& path() const { return path_; }
  const std::vector<std::string>& header() const { return header_; }
  std::size_t size() const { return rows_.size(); }
  const std::vector<std::string>& row(std::size_t r) const { return rows_[r]; }

  /// Column index of name, or -1.
  int find(std::string_view name) const {
    for (std::size_t i = 0; i < header_.size(); ++i)
      if (header_[i] == name) return static_cast<int>(i);
    return -1;
  }
  bool has(std::string_view name) const { return find(name) >= 0; }
  /// Column index of name; IoError naming the file and the columns present when missing.
  int column(std::string_view name) const {
    const int c = find(name);
    if (c < 0) {
      std::string have;
      for (const auto& h : header_) have += (have.empty() ? "" : ", ") + ("'" + h + "'");
      fail<IoError>(path_, ": missing column '", name, "' (columns: ", have, ")");
    }
    return c;
  }
  const std::string& at(std::size_t r, int c) const { return rows_[r][static_cast<std::size_t>(c)]; }
  const std::string& at(std::size_t r, std::string_view name) const { return at(r, column(name)); }

  /// Field parsed as a finite double; IoError naming file, line and column otherwise.
  double number(std::size_t r, int c) const {
    const std::string& s = at(r, c);
    double v = 0;
    const char* b = s.data();
    const char* e = b + s.size();
    while (b < e && *b == ' ') ++b;
    auto [p, ec] = std::from_chars(b, e, v);
    MSSPLACE_CHECK(ec == std::errc() && p == e && std::isfinite(v), IoError, path_, ": line ", r + 2, ", column '",
                   header_[static_cast<std::size_t>(c)], "': '", s, "' is not a finite number");
    return v;
  }
  /// Field parsed as a boolean (True/False/true/false/1/0 as pandas writes, or 1.0/0.0).
  bool boolean(std::size_t r, int c) const {
    const std::string& s = at(r, c);
    if (s == "True" || s == "true" || s == "1" || s == "TRUE" || s == "1.0") return true;
    if (s == "False" || s == "false" || s == "0" || s == "FALSE" || s == "0.0") return false;
    fail<IoError>(path_, ": line ", r + 2, ", column '", header_[static_cast<std::size_t>(c)], "': '", s,
                  "' is not a boolean");
  }

 private:
  std::string path_;
  std::vector<std::string> header_;
  std::vector<std::vector<std::string>> rows_;
};

namespace detail {
inline std::vector<std::vector<std::string>> parse_csv_records(std::string_view text, const std::string& path) {
  std::vector<std::vector<std::string>> out;
  std::vector<std::string> rec;
  std::string field;
  bool quoted = false, any = false;
  std::size_t line = 1;
  for (std::size_t i = 0; i < text.size(); ++i) {
    const char ch = text[i];
    if (quoted) {
      if (ch == '"') {
        if (i + 1 < text.size() && text[i + 1] == '"') {
          field += '"';
          ++i;
        } else {
          quoted = false;
        }
      } else {
        if (ch == '\n') ++line;
        field += ch;
      }
      continue;
    }
    if (ch == '"') {
      quoted = true;
      any = true;
    } else if (ch == ',') {
      rec.push_back(std::move(field));
      field.clear();
      any = true;
    } else if (ch == '\n' || ch == '\r') {
      if (ch == '\r' && i + 1 < text.size() && text[i + 1] == '\n') ++i;
      if (any || !field.empty()) {
        rec.push_back(std::move(field));
        out.push_back(std::move(rec));
      }
      rec.clear();
      field.clear();
      any = false;
      ++line;
    } else {
      field += ch;
      any = true;
    }
  }
  MSSPLACE_CHECK(!quoted, IoError, path, ": unterminated quoted field (line ", line, ")");
  if (any || !field.empty()) {
    rec.push_back(std::move(field));
    out.push_back(std::move(rec));
  }
  return out;
}
}  // namespace detail

/// Parses CSV text; the first record is the header, every row must have as many fields.
inline CsvTable parse_csv(std::string_view text, const std::string& path = "<csv>") {
  auto recs = detail::parse_csv_records(text, path);
  MSSPLACE_CHECK(!recs.empty(), IoError, path, ": empty CSV (no header line)");
  std::vector<std::string> header = std::move(recs.front());
  if (!header.empty() && header[0].size() >= 3 && header[0].compare(0, 3, "\xEF\xBB\xBF") == 0)
    header[0].erase(0, 3);  // UTF-8 byte-order mark
  std::vector<std::vector<std::string>> rows(std::make_move_iterator(recs.begin() + 1),
                                             std::make_move_iterator(recs.end()));
  for (std::size_t r = 0; r < rows.size(); ++r)
    MSSPLACE_CHECK(rows[r].size() == header.size(), IoError, path, ": line ", r + 2, " has ", rows[r].size(),
                   " fields, the header has ", header.size());
  return CsvTable(path, std::move(header), std::move(rows));
}

/// Reads and parses a CSV file (IoError naming the path when missing or malformed).
inline CsvTable read_csv(const std::string& path) { return parse_csv(io::read_file(path), path); }

/// One field, quoted when it contains a comma, quote or newline.
inline std::string csv_field(std::string_view s) {
  if (s.find_first_of(",\"\n\r") == std::string_view::npos) return std::string(s);
  std::string q = "\"";
  for (char c : s) {
    if (c == '"') q += '"';
    q += c;
  }
  return q + '"';
}

/// CSV text (LF line ends) for a header and rows.
inline std::string format_csv(const std::vector<std::string>& header, const std::vector<std::vector<std::string>>& rows) {
  std::string out;
  auto line = [&](const std::vector<std::string>& rec) {
    for (std::size_t i = 0; i < rec.size(); ++i) {
      if (i) out += ',';
      out += csv_field(rec[i]);
    }
    if (rec.size() == 1 && rec[0].empty()) out += "\"\"";  // a lone empty field is not a blank line
    out += '\n';
  };
  line(header);
  for (const auto& r : rows) {
    MSSPLACE_CHECK(r.size() == header.size(), ValueError, "format_csv: a row has ", r.size(), " fields, header has ",
                   header.size());
    line(r);
  }
  return out;
}

}  // namespace mssplace::io
