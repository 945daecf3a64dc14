#pragma once
// The training checkpoint: ONE file, PREFIX.train.safetensors, holds everything
// resume needs (weights and buffers under "model.", optimiser state under
// "optimizer.", the run position as an F64 tensor and readable metadata), and
// it is written atomically (io/atomic_file.hpp). So a kill at any moment
// leaves either the previous or the next complete checkpoint and resume always
// continues. PREFIX.safetensors (weights only, PyTorch names, for `mssplace
// infer`) is written afterwards as a convenience; resume never reads it,
// except from checkpoints of the older two-file format.
//
// The run position is (epoch, step): `epoch` epochs are complete and `step`
// batches of epoch+1 are done (0 between epochs). The sampler's batches of an
// epoch depend only on (seed, epoch, batch size), so this and the partial sums
// of the epoch's log line are the whole sampler state.
#include <signal.h>

#include <cerrno>
#include <cstdint>
#include <algorithm>
#include <filesystem>
#include <map>
#include <string>
#include <string_view>
#include <type_traits>
#include <vector>

#include "mssplace/io/state_dict.hpp"
#include "mssplace/train/optimizer_concept.hpp"

namespace mssplace {

struct RunPosition {
  int epoch = 0;           ///< completed epochs
  index_t step = 0;        ///< batches done in epoch + 1 (0: between epochs)
  index_t batch_size = 16;
  double best_val = -1, base_lr = 0;
  double sum_loss = 0, sum_rate = 0, sum_pos = 0, sum_neg = 0, seconds = 0;  ///< the epoch so far

  std::vector<double> pack() const {
    return {double(epoch), double(step), double(batch_size), best_val, base_lr, sum_loss, sum_rate, sum_pos, sum_neg, seconds};
  }
  static RunPosition unpack(const std::vector<double>& v, const std::string& source) {
    MSSPLACE_CHECK(v.size() == 10, IoError, source, ": run position has ", v.size(), " values, expected 10");
    RunPosition p;
    p.epoch = static_cast<int>(v[0]);
    p.step = static_cast<index_t>(v[1]);
    p.batch_size = static_cast<index_t>(v[2]);
    p.best_val = v[3], p.base_lr = v[4], p.sum_loss = v[5], p.sum_rate = v[6], p.sum_pos = v[7], p.sum_neg = v[8];
    p.seconds = v[9];
    return p;
  }
};

inline constexpr const char* kTrainStateFormat = "mssplace-train-state-v2";

/// A weights file (PyTorch state-dict names, for describe / eval / infer): the model, the run's
/// `metadata` (its configuration, for one) and where in the run it was written. Trainer's
/// best.safetensors and the checkpoint's PREFIX.safetensors are both written by this.
template <class Model>
void save_weights_file(const std::string& path, Model& model, const RunPosition& pos,
                       const std::map<std::string, std::string>& metadata) {
  io::SafeTensors w = io::state_dict(model);
  for (const auto& [k, v] : metadata) w.metadata[k] = v;
  w.metadata["epoch"] = std::to_string(pos.epoch);
  w.metadata["step"] = std::to_string(pos.step);
  w.metadata["format"] = "mssplace-weights";
  w.save(path);
}

/// Writes PREFIX.train.safetensors (atomically) then PREFIX.safetensors; `metadata` (the run's
/// configuration, for one) goes into the weights file, so that it describes itself as best.safetensors does.
template <class Model, class Opt>
void save_training_checkpoint(const std::string& prefix, Model& model, Opt& opt, const RunPosition& pos,
                              std::uint64_t seed, const std::map<std::string, std::string>& metadata = {}) {
  io::SafeTensors s = io::state_dict(model, "model.");
  save_optimizer_state(opt, s);
  const auto packed = pos.pack();
  Tensor<double> p = Tensor<double>::empty({static_cast<index_t>(packed.size())});
  for (std::size_t i = 0; i < packed.size(); ++i) p[static_cast<index_t>(i)] = packed[i];
  s.put("trainer.position", p);
  s.metadata["format"] = kTrainStateFormat;
  s.metadata["epoch"] = std::to_string(pos.epoch);
  s.metadata["step"] = std::to_string(pos.step);
  s.metadata["batch_size"] = std::to_string(pos.batch_size);
  s.metadata["seed"] = std::to_string(seed);
  s.save(prefix + ".train.safetensors");
  save_weights_file(prefix + ".safetensors", model, pos, metadata);
}

/// load_state_dict leaves BatchNorm's num_batches_tracked alone (PyTorch stores it as I64, and mssplace's fixed
/// momentum never reads it); a resumed run continues the count, so that its weights files match the uninterrupted run's.
template <class Model>
void restore_batch_counts(Model& model, const io::SafeTensors& s, const std::string& prefix = "") {
  visit_parameters(model, [&](std::string_view name, auto& p) {
    using T = typename std::decay_t<decltype(p)>::scalar_type;
    if (!io::detail::ignored_key(name)) return;
    const auto it = s.tensors.find(prefix + std::string(name));
    if (it == s.tensors.end()) return;
    const Tensor<T> v = it->second.template tensor<T>();
    if (p.value.defined() && v.numel() == p.value.numel()) std::copy_n(v.data(), v.numel(), p.value.data());
  });
}

/// Restores model and optimiser from PREFIX.train.safetensors; returns the run position.
template <class Model, class Opt>
RunPosition load_training_checkpoint(const std::string& prefix, Model& model, Opt& opt) {
  const auto s = io::SafeTensors::load(prefix + ".train.safetensors");
  auto meta = [&](const io::SafeTensors& f, const char* k) {
    auto it = f.metadata.find(k);
    MSSPLACE_CHECK(it != f.metadata.end(), IoError, f.source, ": not a mssplace checkpoint (no '", k, "' metadata)");
    return it->second;
  };
  RunPosition pos;
  if (s.tensors.count("trainer.position")) {
    io::load_state_dict(model, s, {.prefix = "model."});  // strict: another model is a clear IoError
    restore_batch_counts(model, s, "model.");
    const Tensor<double> p = s.get<double>("trainer.position");
    pos = RunPosition::unpack(p.to_vector(), s.source);
  } else {  // the older two-file format: weights beside, written second
    const auto w = io::SafeTensors::load(prefix + ".safetensors");
    MSSPLACE_CHECK(meta(w, "epoch") == meta(s, "epoch"), IoError, prefix,
                   ": weights and training state are from different epochs (", meta(w, "epoch"), " vs ",
                   meta(s, "epoch"), "); the run was interrupted while saving — resume from the other checkpoint");
    io::load_state_dict(model, w);
    restore_batch_counts(model, w);
    pos.epoch = std::stoi(meta(s, "epoch"));
    pos.batch_size = std::stol(meta(s, "batch_size"));
    pos.best_val = std::stod(meta(s, "best_val"));
    pos.base_lr = std::stod(meta(s, "base_lr"));
  }
  load_optimizer_state(opt, s);
  return pos;
}

/// Removes the temporary files (NAME.tmp.PID.SEQ, io/atomic_file.hpp) that a
/// killed writer left in `dir`, when process PID no longer exists: a kill in
/// the middle of a write leaves one, never under a final name. Files of a live
/// process (another run writing there) are kept. Returns how many were removed.
inline int remove_stale_temporaries(const std::string& dir) {
  namespace fs = std::filesystem;
  std::error_code ec;
  int removed = 0;
  for (const auto& f : fs::directory_iterator(dir, ec)) {
    const std::string name = f.path().filename().string();
    const auto at = name.rfind(".tmp.");
    if (at == std::string::npos || !f.is_regular_file(ec)) continue;
    const std::string rest = name.substr(at + 5);  // PID.SEQ
    const auto dot = rest.find('.');
    const std::string pid = rest.substr(0, dot), seq = dot == std::string::npos ? "" : rest.substr(dot + 1);
    auto digits = [](const std::string& x) { return !x.empty() && x.size() < 10 && x.find_first_not_of("0123456789") == std::string::npos; };
    if (!digits(pid) || !digits(seq)) continue;
    if (::kill(static_cast<pid_t>(std::stol(pid)), 0) == 0 || errno != ESRCH) continue;  // alive (or not ours to ask)
    if (fs::remove(f.path(), ec)) ++removed;
  }
  return removed;
}

}  // namespace mssplace
