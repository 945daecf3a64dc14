#pragma once
// NumPy .npy reader and writer (format versions 1.0, 2.0 and 3.0):
//   "\x93NUMPY" | major | minor | header length (u16 LE for 1.0, u32 LE for 2.0/3.0)
//   | ASCII/UTF-8 dict {'descr': '<f4', 'fortran_order': False, 'shape': (3, 4), } | data
// Supported: little-endian (or byte-order-free) f4, f8, i4, i8, u1, b1 in C order;
// the values come back as an io::TensorEntry (same conversions as safetensors).
// Errors (IoError naming the file): bad magic, unknown version, truncated header
// or data, big-endian or other dtypes, fortran_order True, malformed shape.
#include <cstdint>
#include <cstring>
#include <string>
#include <string_view>

#include "mssplace/core/tensor.hpp"
#include "mssplace/io/atomic_file.hpp"
#include "mssplace/io/safetensors.hpp"

namespace mssplace::io {

namespace detail {
inline std::string_view npy_trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t' || s.front() == '\n')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\n')) s.remove_suffix(1);
  return s;
}
// Value text of key in a Python dict literal: up to the matching ',' at depth 0 or '}'.
inline std::string_view npy_value(std::string_view h, std::string_view key, const std::string& name) {
  std::size_t k = std::string_view::npos;
  for (char q : {'\'', '"'}) {
    const std::string pat = std::string(1, q) + std::string(key) + std::string(1, q);
    k = h.find(pat);
    if (k != std::string_view::npos) {
      k += pat.size();
      break;
    }
  }
  MSSPLACE_CHECK(k != std::string_view::npos, IoError, name, ": .npy header has no '", key, "': ", h);
  const std::size_t colon = h.find(':', k);
  MSSPLACE_CHECK(colon != std::string_view::npos, IoError, name, ": malformed .npy header: ", h);
  int depth = 0;
  std::size_t e = colon + 1;
  for (; e < h.size(); ++e) {
    const char c = h[e];
    if (c == '(' || c == '[') ++depth;
    else if (c == ')' || c == ']') --depth;
    else if ((c == ',' || c == '}') && depth == 0) break;
  }
  return npy_trim(h.substr(colon + 1, e - colon - 1));
}
}  // namespace detail

/// Parses .npy bytes; `name` is used in messages.
inline TensorEntry parse_npy(const std::string& file, const std::string& name = "<npy>") {
  MSSPLACE_CHECK(file.size() >= 10 && file.compare(0, 6, "\x93NUMPY") == 0, IoError, name,
                 ": not a .npy file (missing \\x93NUMPY magic)");
  const int major = static_cast<unsigned char>(file[6]);
  MSSPLACE_CHECK(major >= 1 && major <= 3, IoError, name, ": unsupported .npy format version ", major, ".",
                 static_cast<int>(static_cast<unsigned char>(file[7])));
  std::size_t hlen = 0, hstart = 0;
  if (major == 1) {
    hlen = static_cast<unsigned char>(file[8]) | (std::size_t(static_cast<unsigned char>(file[9])) << 8);
    hstart = 10;
  } else {
    MSSPLACE_CHECK(file.size() >= 12, IoError, name, ": truncated .npy header");
    for (int i = 0; i < 4; ++i) hlen |= std::size_t(static_cast<unsigned char>(file[8 + static_cast<std::size_t>(i)])) << (8 * i);
    hstart = 12;
  }
  MSSPLACE_CHECK(hlen <= file.size() - hstart, IoError, name, ": .npy header length ", hlen,
                 " runs beyond the end of the file (", file.size(), " bytes)");
  const std::string_view h(file.data() + hstart, hlen);

  TensorEntry e;
  std::string_view descr = detail::npy_value(h, "descr", name);
  MSSPLACE_CHECK(descr.size() >= 3 && (descr.front() == '\'' || descr.front() == '"'), IoError, name,
                 ": unsupported .npy descr ", descr, " (structured dtypes are not supported)");
  descr = descr.substr(1, descr.size() - 2);
  const char order = descr.empty() ? '?' : descr[0];
  const std::string_view code = descr.substr(1);
  MSSPLACE_CHECK(order != '>', IoError, name, ": big-endian .npy data (", descr,
                 ") is not supported; save it little-endian (arr.astype('<f4'))");
  MSSPLACE_CHECK(order == '<' || order == '|' || order == '=', IoError, name, ": unsupported .npy descr '", descr, "'");
  if (code == "f4") e.dtype = DType::F32;
  else if (code == "f8") e.dtype = DType::F64;
  else if (code == "i4") e.dtype = DType::I32;
  else if (code == "i8") e.dtype = DType::I64;
  else if (code == "u1") e.dtype = DType::U8;
  else if (code == "b1") e.dtype = DType::BOOL;
  else fail<IoError>(name, ": unsupported .npy dtype '", descr, "' (supported: f4, f8, i4, i8, u1, b1)");

  const std::string_view fo = detail::npy_value(h, "fortran_order", name);
  MSSPLACE_CHECK(fo == "False", IoError, name, ": .npy array is in Fortran order (fortran_order ", fo,
                 "); save it C-contiguous (np.ascontiguousarray)");

  std::string_view sh = detail::npy_value(h, "shape", name);
  MSSPLACE_CHECK(sh.size() >= 2 && sh.front() == '(' && sh.back() == ')', IoError, name,
                 ": malformed .npy shape ", sh);
  sh = sh.substr(1, sh.size() - 2);
  index_t numel = 1;
  while (true) {
    sh = detail::npy_trim(sh);
    if (sh.empty()) break;
    std::size_t i = 0;
    std::int64_t d = 0;
    while (i < sh.size() && sh[i] >= '0' && sh[i] <= '9') {
      d = d * 10 + (sh[i] - '0');
      MSSPLACE_CHECK(d < (std::int64_t{1} << 40), IoError, name, ": .npy shape extent too large");
      ++i;
    }
    MSSPLACE_CHECK(i > 0, IoError, name, ": malformed .npy shape entry '", sh, "'");
    MSSPLACE_CHECK(e.shape.rank() < Shape::max_rank, IoError, name, ": .npy rank above ", Shape::max_rank);
    e.shape.push_back(d);
    MSSPLACE_CHECK(d == 0 || numel <= (std::int64_t{1} << 40) / d, IoError, name, ": .npy shape too large");
    numel *= d;
    sh = detail::npy_trim(sh.substr(i));
    if (!sh.empty()) {
      MSSPLACE_CHECK(sh.front() == ',', IoError, name, ": malformed .npy shape near '", sh, "'");
      sh.remove_prefix(1);
    }
  }
  const std::size_t need = static_cast<std::size_t>(numel) * dtype_size(e.dtype);
  const std::size_t data_begin = hstart + hlen;
  MSSPLACE_CHECK(file.size() - data_begin == need, IoError, name, ": .npy data holds ", file.size() - data_begin,
                 " bytes but shape ", e.shape.str(), " of ", dtype_name(e.dtype), " needs ", need);
  e.bytes.assign(file.data() + data_begin, need);
  return e;
}

inline TensorEntry load_npy(const std::string& path) { return parse_npy(read_file(path), path); }

/// .npy (version 1.0) bytes of a tensor; the header is padded so data starts at a multiple of 64.
template <class U>
std::string serialize_npy(const Tensor<U>& t) {
  const char* code = nullptr;
  switch (dtype_of<U>()) {
    case DType::F32: code = "<f4"; break;
    case DType::F64: code = "<f8"; break;
    case DType::I32: code = "<i4"; break;
    case DType::I64: code = "<i8"; break;
    case DType::U8: code = "|u1"; break;
    case DType::BOOL: code = "|b1"; break;
  }
  std::string shape = "(";
  for (int i = 0; i < t.rank(); ++i) shape += std::to_string(t.dim(i)) + (t.rank() == 1 ? "," : (i + 1 < t.rank() ? ", " : ""));
  shape += ")";
  std::string h = std::string("{'descr': '") + code + "', 'fortran_order': False, 'shape': " + shape + ", }";
  while ((10 + h.size() + 1) % 64) h += ' ';
  h += '\n';
  std::string out = "\x93NUMPY";
  out += '\x01';
  out += '\x00';
  out += static_cast<char>(h.size() & 0xff);
  out += static_cast<char>((h.size() >> 8) & 0xff);
  out += h;
  out.append(reinterpret_cast<const char*>(t.data()), static_cast<std::size_t>(t.numel()) * sizeof(U));
  return out;
}
/// Writes a tensor as .npy atomically.
template <class U>
void save_npy(const std::string& path, const Tensor<U>& t) {
  write_file_atomic(path, serialize_npy(t));
}

}  // namespace mssplace::io
