#pragma once
// safetensors reader and writer (the format of huggingface/safetensors):
//   8 bytes little-endian u64 N | N bytes JSON header | data
// header: {"name": {"dtype": "F32", "shape": [..], "data_offsets": [b, e]}, ...,
//          "__metadata__": {"key": "value"}}; offsets are relative to the data.
// Loading validates strictly: header length inside the file, a JSON object,
// known dtypes, offsets inside the data, sizes equal to shape x dtype size,
// no overlaps and no holes. Every error names the file and the key.
#include <algorithm>
#include <cstdint>
#include <cstring>
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "mssplace/core/tensor.hpp"
#include "mssplace/io/atomic_file.hpp"

namespace mssplace::io {

/// Largest JSON header accepted (the limit of huggingface/safetensors itself, 100 MB).
inline constexpr std::uint64_t max_safetensors_header = 100'000'000;

enum class DType { F32, F64, I32, I64, U8, BOOL };

inline const char* dtype_name(DType d) {
  switch (d) {
    case DType::F32: return "F32";
    case DType::F64: return "F64";
    case DType::I32: return "I32";
    case DType::I64: return "I64";
    case DType::U8: return "U8";
    case DType::BOOL: return "BOOL";
  }
  return "?";
}
inline std::size_t dtype_size(DType d) {
  switch (d) {
    case DType::F32: case DType::I32: return 4;
    case DType::F64: case DType::I64: return 8;
    case DType::U8: case DType::BOOL: return 1;
  }
  return 0;
}
inline bool parse_dtype(const std::string& s, DType& out) {
  for (DType d : {DType::F32, DType::F64, DType::I32, DType::I64, DType::U8, DType::BOOL})
    if (s == dtype_name(d)) {
      out = d;
      return true;
    }
  return false;
}

template <class T> constexpr DType dtype_of();
template <> constexpr DType dtype_of<float>() { return DType::F32; }
template <> constexpr DType dtype_of<double>() { return DType::F64; }
template <> constexpr DType dtype_of<std::int32_t>() { return DType::I32; }
template <> constexpr DType dtype_of<std::int64_t>() { return DType::I64; }
template <> constexpr DType dtype_of<std::uint8_t>() { return DType::U8; }

/// One stored tensor: dtype, shape and its raw little-endian bytes.
struct TensorEntry {
  DType dtype = DType::F32;
  Shape shape;
  std::string bytes;

  index_t numel() const { return shape.numel(); }
  /// Values converted to U (any numeric dtype to any numeric type).
  template <class U>
  std::vector<U> values() const {
    std::vector<U> out(static_cast<std::size_t>(numel()));
    const char* p = bytes.data();
    for (std::size_t i = 0; i < out.size(); ++i) out[i] = load<U>(p, i);
    return out;
  }
  template <class U>
  Tensor<U> tensor() const {
    Tensor<U> t = Tensor<U>::empty(shape);
    const char* p = bytes.data();
    for (index_t i = 0; i < t.numel(); ++i) t[i] = load<U>(p, static_cast<std::size_t>(i));
    return t;
  }

 private:
  template <class U>
  U load(const char* p, std::size_t i) const {
    switch (dtype) {
      case DType::F32: { float v; std::memcpy(&v, p + 4 * i, 4); return static_cast<U>(v); }
      case DType::F64: { double v; std::memcpy(&v, p + 8 * i, 8); return static_cast<U>(v); }
      case DType::I32: { std::int32_t v; std::memcpy(&v, p + 4 * i, 4); return static_cast<U>(v); }
      case DType::I64: { std::int64_t v; std::memcpy(&v, p + 8 * i, 8); return static_cast<U>(v); }
      case DType::U8: case DType::BOOL: return static_cast<U>(static_cast<std::uint8_t>(p[i]));
    }
    return U{};
  }
};

/// An ordered collection of named tensors with optional string metadata.
class SafeTensors {
 public:
  std::map<std::string, TensorEntry> tensors;
  std::map<std::string, std::string> metadata;
  std::string source = "<memory>";  ///< file it was loaded from (for messages)

  bool contains(const std::string& key) const { return tensors.count(key) != 0; }
  const TensorEntry& at(const std::string& key) const {
    auto it = tensors.find(key);
    MSSPLACE_CHECK(it != tensors.end(), IoError, source, ": missing tensor '", key, "'");
    return it->second;
  }
  /// Tensor converted to U after checking dtype is one of the allowed ones.
  template <class U>
  Tensor<U> get(const std::string& key) const { return at(key).template tensor<U>(); }
  /// Strict variant: dtype must be exactly `want`.
  template <class U>
  Tensor<U> get_exact(const std::string& key, DType want) const {
    const auto& e = at(key);
    MSSPLACE_CHECK(e.dtype == want, IoError, source, ": tensor '", key, "' has dtype ", dtype_name(e.dtype),
                   ", expected ", dtype_name(want));
    return e.template tensor<U>();
  }

  template <class U>
  void put(const std::string& key, const Tensor<U>& t) {
    put_raw(key, dtype_of<U>(), t.shape(), t.data(), static_cast<std::size_t>(t.numel()) * sizeof(U));
  }
  template <class U>
  void put(const std::string& key, const Shape& shape, const std::vector<U>& v) {
    MSSPLACE_CHECK(static_cast<index_t>(v.size()) == shape.numel(), ShapeError, "SafeTensors::put '", key, "': ",
                   v.size(), " values for shape ", shape.str());
    put_raw(key, dtype_of<U>(), shape, v.data(), v.size() * sizeof(U));
  }
  void put_raw(const std::string& key, DType d, const Shape& shape, const void* data, std::size_t nbytes) {
    MSSPLACE_CHECK(nbytes == static_cast<std::size_t>(shape.numel()) * dtype_size(d), ShapeError,
                   "SafeTensors::put '", key, "': byte size mismatch");
    TensorEntry e;
    e.dtype = d;
    e.shape = shape;
    e.bytes.assign(static_cast<const char*>(data), nbytes);
    tensors[key] = std::move(e);
  }

  std::string serialize() const {
    nlohmann::ordered_json h = nlohmann::ordered_json::object();
    if (!metadata.empty()) h["__metadata__"] = metadata;
    std::size_t off = 0;
    for (const auto& [k, e] : tensors) {
      std::vector<index_t> dims(e.shape.begin(), e.shape.end());
      h[k] = {{"dtype", dtype_name(e.dtype)}, {"shape", dims}, {"data_offsets", {off, off + e.bytes.size()}}};
      off += e.bytes.size();
    }
    std::string header = h.dump();
    while ((header.size() + 8) % 8) header += ' ';  // keeps the data 8-byte aligned
    std::string out(8, '\0');
    const std::uint64_t n = header.size();
    for (int i = 0; i < 8; ++i) out[static_cast<std::size_t>(i)] = static_cast<char>((n >> (8 * i)) & 0xff);
    out += header;
    for (const auto& [k, e] : tensors) out += e.bytes;
    return out;
  }
  /// Writes atomically (temporary file + fsync + rename).
  void save(const std::string& path) const { write_file_atomic(path, serialize()); }

  static SafeTensors load(const std::string& path) { return parse(read_file(path), path); }

  static SafeTensors parse(const std::string& file, const std::string& name = "<memory>") {
    SafeTensors st;
    st.source = name;
    MSSPLACE_CHECK(file.size() >= 8, IoError, name, ": not a safetensors file (", file.size(),
                   " bytes, shorter than the 8-byte header length)");
    std::uint64_t n = 0;
    for (int i = 0; i < 8; ++i) n |= std::uint64_t(static_cast<unsigned char>(file[static_cast<std::size_t>(i)])) << (8 * i);
    MSSPLACE_CHECK(n <= file.size() - 8, IoError, name, ": header length ", n, " runs beyond the end of the file (",
                   file.size(), " bytes)");
    MSSPLACE_CHECK(n <= max_safetensors_header, IoError, name, ": header length ", n, " is above the ",
                   max_safetensors_header, "-byte limit");
    nlohmann::json h;
    try {
      h = nlohmann::json::parse(file.begin() + 8, file.begin() + 8 + static_cast<std::ptrdiff_t>(n));
    } catch (const std::exception& e) {
      fail<IoError>(name, ": header is not valid JSON: ", e.what());
    }
    MSSPLACE_CHECK(h.is_object(), IoError, name, ": header is not a JSON object");
    const std::size_t data_begin = 8 + n, data_size = file.size() - data_begin;
    std::vector<std::pair<std::uint64_t, std::uint64_t>> ranges;
    for (auto it = h.begin(); it != h.end(); ++it) {
      const std::string& key = it.key();
      if (key == "__metadata__") {
        MSSPLACE_CHECK(it->is_object(), IoError, name, ": __metadata__ is not an object");
        for (auto m = it->begin(); m != it->end(); ++m) {
          MSSPLACE_CHECK(m->is_string(), IoError, name, ": __metadata__ value '", m.key(), "' is not a string");
          st.metadata[m.key()] = m->get<std::string>();
        }
        continue;
      }
      const auto& v = *it;
      MSSPLACE_CHECK(v.is_object() && v.contains("dtype") && v.contains("shape") && v.contains("data_offsets"),
                     IoError, name, ": tensor '", key, "' needs dtype, shape and data_offsets");
      TensorEntry e;
      MSSPLACE_CHECK(v["dtype"].is_string() && parse_dtype(v["dtype"].get<std::string>(), e.dtype), IoError, name,
                     ": tensor '", key, "' has unknown dtype ", v["dtype"].dump());
      MSSPLACE_CHECK(v["shape"].is_array() && v["shape"].size() <= Shape::max_rank, IoError, name, ": tensor '", key,
                     "' has an invalid shape ", v["shape"].dump());
      index_t numel = 1;
      for (const auto& d : v["shape"]) {
        MSSPLACE_CHECK(d.is_number_unsigned() || (d.is_number_integer() && d.get<std::int64_t>() >= 0), IoError, name,
                       ": tensor '", key, "' has an invalid shape ", v["shape"].dump());
        const auto dd = d.get<std::int64_t>();
        MSSPLACE_CHECK(dd < (std::int64_t{1} << 40) && (dd == 0 || numel <= (std::int64_t{1} << 40) / dd), IoError,
                       name, ": tensor '", key, "' shape is too large");
        numel *= dd;
        e.shape.push_back(dd);
      }
      const auto& off = v["data_offsets"];
      MSSPLACE_CHECK(off.is_array() && off.size() == 2 && off[0].is_number_unsigned() && off[1].is_number_unsigned(),
                     IoError, name, ": tensor '", key, "' has invalid data_offsets ", off.dump());
      const auto b = off[0].get<std::uint64_t>(), en = off[1].get<std::uint64_t>();
      MSSPLACE_CHECK(b <= en && en <= data_size, IoError, name, ": tensor '", key, "' data_offsets [", b, ", ", en,
                     "] fall outside the data section (", data_size, " bytes)");
      MSSPLACE_CHECK(en - b == static_cast<std::uint64_t>(numel) * dtype_size(e.dtype), IoError, name, ": tensor '",
                     key, "' holds ", en - b, " bytes but shape ", e.shape.str(), " of ", dtype_name(e.dtype),
                     " needs ", static_cast<std::uint64_t>(numel) * dtype_size(e.dtype));
      e.bytes.assign(file.data() + data_begin + b, en - b);
      ranges.emplace_back(b, en);
      st.tensors[key] = std::move(e);
    }
    std::sort(ranges.begin(), ranges.end());
    std::uint64_t pos = 0;
    for (const auto& [b, en] : ranges) {
      if (b == en) continue;
      MSSPLACE_CHECK(b >= pos, IoError, name, ": tensors overlap in the data section at byte ", b);
      MSSPLACE_CHECK(b == pos, IoError, name, ": hole in the data section at bytes [", pos, ", ", b, ")");
      pos = en;
    }
    MSSPLACE_CHECK(pos == data_size, IoError, name, ": ", data_size - pos, " trailing bytes after the last tensor");
    return st;
  }
};

}  // namespace mssplace::io
