#pragma once
// ProgressSink: how long work (the trainer's epochs) reports progress to its
// host. The library never prints on behalf of its host: it reports to the sink
// the host passes (TrainerOptions::progress_sink) and to nothing without one.
// The terminal bar of the command-line tool is one such sink, in the
// application layer (mssplace_app/progress/terminal.hpp).
#include <cstdio>
#include <string>
#include <utility>
#include <vector>

namespace mssplace {

/// (name, value) pairs shown after the bar, e.g. {"loss", "0.4100"}.
using ProgressFields = std::vector<std::pair<std::string, std::string>>;

class ProgressSink {
 public:
  virtual ~ProgressSink() = default;
  /// A task of `total` units begins (e.g. "train e3", 400 batches).
  virtual void begin(const std::string& label, long long total) = 0;
  /// `done` units of the task are complete.
  virtual void update(long long done, const ProgressFields& fields) = 0;
  /// The task ended (also when it stopped early on an exception).
  virtual void end() = 0;
};

/// printf-style formatting of one field value.
inline std::string format_number(double v, const char* f = "%.4g") {
  char b[64];
  std::snprintf(b, sizeof b, f, v);
  return b;
}

/// One task on a sink (or on nothing when the sink is null): begin on
/// construction, end on end() or destruction, whichever comes first.
class ProgressTask {
 public:
  ProgressTask(ProgressSink* sink, const std::string& label, long long total) : sink_(sink) {
    if (sink_) sink_->begin(label, total);
  }
  ProgressTask(const ProgressTask&) = delete;
  ProgressTask& operator=(const ProgressTask&) = delete;
  ~ProgressTask() { end(); }
  explicit operator bool() const { return sink_ != nullptr; }
  void update(long long done, const ProgressFields& fields = {}) {
    if (sink_) sink_->update(done, fields);
  }
  void end() {
    if (sink_) sink_->end();
    sink_ = nullptr;
  }

 private:
  ProgressSink* sink_;
};

}  // namespace mssplace
