#pragma once
// Progress: the command-line tool's terminal progress bar for long work
// (epochs, batches), and TerminalProgress, the ProgressSink (util/progress.hpp)
// through which the trainer reports to it. On a terminal it redraws one line ("\r"); when the output is
// not a terminal (CI, a log file) it prints a plain line at most every
// `plain_interval` seconds and at the end, so logs stay readable.
//   [train e3] 120/400 [#####.....] 30%  loss 0.41  nz 0.62  bs 22  lr 1e-3  ETA 1:52
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "mssplace/util/progress.hpp"

namespace mssplace {

class Progress {
 public:
  Progress(std::string label, long long total, std::FILE* out = stderr, double plain_interval = 10.0)
      : label_(std::move(label)), total_(total), out_(out), tty_(::isatty(::fileno(out)) != 0),
        interval_(plain_interval), start_(clock::now()), last_(start_ - std::chrono::hours(1)) {}
  Progress(const Progress&) = delete;
  Progress& operator=(const Progress&) = delete;
  ~Progress() {
    if (!finished_) finish();
  }

  /// Sets the number of completed units and the fields shown after the bar.
  void update(long long done, std::vector<std::pair<std::string, std::string>> fields = {}) {
    done_ = done;
    fields_ = std::move(fields);
    const auto now = clock::now();
    const double since = std::chrono::duration<double>(now - last_).count();
    if (tty_ ? since >= 0.1 : since >= interval_) {
      last_ = now;
      draw(false);
    }
  }
  void finish() {
    finished_ = true;
    draw(true);
  }
  double elapsed() const { return std::chrono::duration<double>(clock::now() - start_).count(); }
  static std::string fmt(double v, const char* f = "%.4g") { return format_number(v, f); }
  static std::string duration(double s) {
    if (!(s >= 0) || s > 1e7) return "?";
    const long t = static_cast<long>(s + 0.5);
    char b[32];
    if (t >= 3600) std::snprintf(b, sizeof b, "%ld:%02ld:%02ld", t / 3600, (t / 60) % 60, t % 60);
    else std::snprintf(b, sizeof b, "%ld:%02ld", t / 60, t % 60);
    return b;
  }

 private:
  using clock = std::chrono::steady_clock;
  void draw(bool final) {
    const double el = elapsed();
    const double frac = total_ > 0 ? static_cast<double>(done_) / static_cast<double>(total_) : 1.0;
    std::string line = "[" + label_ + "] " + std::to_string(done_) + "/" + std::to_string(total_) + " ";
    if (tty_) {
      const int w = 20, filled = static_cast<int>(frac * w + 1e-9);
      line += "[" + std::string(static_cast<std::size_t>(filled), '#') + std::string(static_cast<std::size_t>(w - filled), '.') + "] ";
    }
    line += std::to_string(static_cast<int>(frac * 100)) + "%";
    for (const auto& [k, v] : fields_) line += "  " + k + " " + v;
    if (final) line += "  done in " + duration(el);
    else if (done_ > 0) line += "  ETA " + duration(el / static_cast<double>(done_) * static_cast<double>(total_ - done_));
    if (tty_) std::fprintf(out_, "\r\033[K%s%s", line.c_str(), final ? "\n" : "");
    else std::fprintf(out_, "%s\n", line.c_str());
    std::fflush(out_);
  }

  std::string label_;
  long long total_, done_ = 0;
  std::FILE* out_;
  bool tty_;
  double interval_;
  clock::time_point start_, last_;
  std::vector<std::pair<std::string, std::string>> fields_;
  bool finished_ = false;
};

/// The trainer's progress on a terminal bar (stderr by default): one bar per task.
class TerminalProgress final : public ProgressSink {
 public:
  explicit TerminalProgress(std::FILE* out = stderr, double plain_interval = 10.0) : out_(out), interval_(plain_interval) {}
  void begin(const std::string& label, long long total) override {
    bar_.reset();
    bar_.emplace(label, total, out_, interval_);
  }
  void update(long long done, const ProgressFields& fields) override {
    if (bar_) bar_->update(done, fields);
  }
  void end() override { bar_.reset(); }  // the bar's destructor draws its final line

 private:
  std::FILE* out_;
  double interval_;
  std::optional<Progress> bar_;
};

}  // namespace mssplace
