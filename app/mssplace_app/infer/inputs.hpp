#pragma once
// Input validation for `mssplace infer` models. Keys follow the
// OpenPlaceRecognition batch dictionary (mssplace-reference.md §1.3):
//   images_<cam> F32 [B,3,H,W], masks_<cam> F32 [B,1,H,W], texts_<cam> F32 [B,D],
//   pointclouds_lidar_coords I32 [N,4], pointclouds_lidar_feats F32 [N,1].
// A model takes what it needs through InferInputs and then calls finish(),
// which rejects every key it did not use (idxs and utms, the batch metadata,
// are allowed and ignored). Every error names the key.
#include <algorithm>
#include <mssplace/io/safetensors.hpp>
#include <set>
#include <string>
#include <vector>

namespace mssplace::cli {

class InferInputs {
 public:
  explicit InferInputs(const io::SafeTensors& in) : in_(in) {}

  /// Keys "<prefix><camera>" (any suffix: Oxford or NCLT names), sorted; throws if there is none.
  std::vector<std::string> cameras(const std::string& prefix, const std::string& what) {
    std::vector<std::string> keys;
    for (const auto& [k, e] : in_.tensors)
      if (k.size() > prefix.size() && k.compare(0, prefix.size(), prefix) == 0) keys.push_back(k);
    MSSPLACE_CHECK(!keys.empty(), ValueError, in_.source, ": missing key ", prefix, "<camera> (", what,
                   "); the input has ", list());
    return keys;
  }

  /// A float32 tensor; dims[i] < 0 accepts any extent. Records the key as used.
  Tensor<float> f32(const std::string& key, const std::vector<index_t>& dims) {
    return get<float>(key, io::DType::F32, dims);
  }
  Tensor<std::int32_t> i32(const std::string& key, const std::vector<index_t>& dims) {
    return get<std::int32_t>(key, io::DType::I32, dims);
  }

  /// Throws naming every key no model part used.
  void finish() const {
    std::vector<std::string> extra;
    for (const auto& [k, e] : in_.tensors)
      if (!used_.count(k) && k != "idxs" && k != "utms") extra.push_back(k);
    if (extra.empty()) return;
    std::string s;
    for (const auto& k : extra) s += (s.empty() ? "" : ", ") + k;
    fail<ValueError>(in_.source, ": unexpected input key", extra.size() > 1 ? "s " : " ", s,
                     " (not used by this model)");
  }

 private:
  template <class U>
  Tensor<U> get(const std::string& key, io::DType want, const std::vector<index_t>& dims) {
    MSSPLACE_CHECK(in_.contains(key), ValueError, in_.source, ": missing key ", key, "; the input has ", list());
    const auto& e = in_.at(key);
    MSSPLACE_CHECK(e.dtype == want, ValueError, in_.source, ": key ", key, " has dtype ", io::dtype_name(e.dtype),
                   ", expected ", io::dtype_name(want));
    bool ok = e.shape.rank() == static_cast<int>(dims.size());
    for (int i = 0; ok && i < e.shape.rank(); ++i) ok = dims[static_cast<std::size_t>(i)] < 0 || e.shape[i] == dims[static_cast<std::size_t>(i)];
    if (!ok) {
      std::string want_s = "[";
      for (std::size_t i = 0; i < dims.size(); ++i)
        want_s += (i ? ", " : "") + (dims[i] < 0 ? std::string("*") : std::to_string(dims[i]));
      fail<ValueError>(in_.source, ": key ", key, " has shape ", e.shape.str(), ", expected ", want_s, "]");
    }
    used_.insert(key);
    return e.template tensor<U>();
  }
  std::string list() const {
    std::string s;
    for (const auto& [k, e] : in_.tensors) s += (s.empty() ? "" : ", ") + k;
    return s.empty() ? "no tensors" : s;
  }

  const io::SafeTensors& in_;
  std::set<std::string> used_;
};

/// Checks that every camera tensor has the same batch size; returns it.
inline index_t common_batch(const io::SafeTensors& in, const std::vector<std::string>& keys, index_t b = -1) {
  for (const auto& k : keys) {
    const index_t kb = in.at(k).shape.rank() ? in.at(k).shape[0] : -1;
    MSSPLACE_CHECK(b < 0 || kb == b, ValueError, in.source, ": key ", k, " has batch size ", kb, ", expected ", b,
                   " like the other inputs");
    b = kb;
  }
  return b;
}

}  // namespace mssplace::cli
