#pragma once
// Helpers of the `mssplace train` process tests: start the built CLI as a
// child (optionally under a file-size limit), wait with a time limit, kill it,
// a tiny synthetic world shared by the cases, and weight comparisons.
#include <doctest/doctest.h>
#include <fcntl.h>
#include <signal.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <mssplace/io/safetensors.hpp>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "apps/cli_run.hpp"
#include "support/testing.hpp"

namespace train_test {
namespace fs = std::filesystem;

using apps_testing::scratch;

struct Child {
  pid_t pid = -1;
  fs::path log;
};

/// Starts argv[0] argv[1..] with stdout+stderr to `log`; file_limit > 0 sets RLIMIT_FSIZE (SIGXFSZ ignored, so a write past it fails with EFBIG).
inline Child spawn(const std::vector<std::string>& argv, const fs::path& log, long long file_limit = 0) {
  Child c{-1, log};
  c.pid = ::fork();
  REQUIRE(c.pid >= 0);
  if (c.pid == 0) {
    const int fd = ::open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    if (fd >= 0) ::dup2(fd, 1), ::dup2(fd, 2);
    if (file_limit > 0) {
      ::signal(SIGXFSZ, SIG_IGN);
      rlimit rl{static_cast<rlim_t>(file_limit), static_cast<rlim_t>(file_limit)};
      ::setrlimit(RLIMIT_FSIZE, &rl);
    }
    std::vector<char*> a;
    for (const auto& s : argv) a.push_back(const_cast<char*>(s.c_str()));
    a.push_back(nullptr);
    ::execv(a[0], a.data());
    ::_exit(127);
  }
  return c;
}

inline std::string slurp(const fs::path& p) {
  std::ifstream f(p);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

struct Exit {
  int rc = -1;       ///< exit status, or -signal
  bool timed_out = false;
  std::string log;
};

/// Waits up to `limit` seconds (then SIGKILLs the child and reports timed_out).
inline Exit wait(const Child& c, double limit = 120) {
  const auto t0 = std::chrono::steady_clock::now();
  Exit e;
  int st = 0;
  while (true) {
    const pid_t r = ::waitpid(c.pid, &st, WNOHANG);
    if (r == c.pid) break;
    if (std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() > limit) {
      ::kill(c.pid, SIGKILL);
      ::waitpid(c.pid, &st, 0);
      e.timed_out = true;
      break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  e.rc = WIFEXITED(st) ? WEXITSTATUS(st) : -WTERMSIG(st);
  e.log = slurp(c.log);
  return e;
}

inline Exit run(const std::vector<std::string>& argv, double limit = 120, long long file_limit = 0) {
  return wait(spawn(argv, scratch() / "run.log", file_limit), limit);
}

/// The `tiny` synthetic world, generated once per test binary.
inline const fs::path& tiny_world() {
  static const fs::path w = [] {
    const fs::path p = scratch() / "tiny";
    const Exit e = run({MSSPLACE_CLI, "synth", "--preset", "tiny", "--out", p.string()}, 300);
    REQUIRE_MESSAGE(e.rc == 0, e.log);
    return p;
  }();
  return w;
}

/// `mssplace train` arguments of the small, fast runs: text branch, batch 8, one thread.
inline std::vector<std::string> train_args(const fs::path& out, int epochs, const std::vector<std::string>& extra = {}) {
  std::vector<std::string> a{MSSPLACE_CLI, "train", "-d", tiny_world().string(), "-m", "text", "--fixed-batch",
                             "--batch-size", "8", "--epochs", std::to_string(epochs), "--threads", "1", "-q",
                             "--out", out.string()};
  a.insert(a.end(), extra.begin(), extra.end());
  return a;
}

/// A tiny `train --dataset kitti-bev` run on sequence 06 under `root` (the real KITTI-BEV frames): 12 x 32 polar
/// input, every 4th frame, 3 batches of 16 per epoch.
inline std::vector<std::string> bev_train_args(const fs::path& out, const std::string& root, int epochs,
                                               const std::vector<std::string>& extra = {}) {
  std::vector<std::string> a{MSSPLACE_CLI, "train", "--dataset", "kitti-bev", "-d", root, "--sequences", "06",
                             "--polar-rings", "12", "--polar-sectors", "32", "--frame-stride", "4", "--val-stride", "12",
                             "--epochs", std::to_string(epochs), "--milestones", "1", "--max-batches", "3",
                             "--batch-size", "16", "--fixed-batch", "--threads", "1", "-q", "--out", out.string()};
  a.insert(a.end(), extra.begin(), extra.end());
  return a;
}

/// Every tensor of a weights file, in key order (trainable parameters and buffers).
inline std::vector<float> all_values(const fs::path& p) {
  const auto s = mssplace::io::SafeTensors::load(p.string());
  std::vector<float> v;
  for (const auto& [k, e] : s.tensors) {
    (void)e;
    auto t = s.get<float>(k).to_vector();
    v.insert(v.end(), t.begin(), t.end());
  }
  return v;
}

/// The loss of every line of a log.jsonl.
inline std::vector<double> losses(const fs::path& log) {
  std::vector<double> l;
  std::ifstream f(log);
  for (std::string line; std::getline(f, line);) l.push_back(nlohmann::json::parse(line).at("loss").get<double>());
  return l;
}

inline double rel_diff(const std::vector<float>& a, const std::vector<float>& b) {
  REQUIRE(a.size() == b.size());
  double d = 0, n = 0;
  for (std::size_t i = 0; i < a.size(); ++i) d += (double(a[i]) - b[i]) * (double(a[i]) - b[i]), n += double(a[i]) * a[i];
  return std::sqrt(d / std::max(n, 1e-300));
}

}  // namespace train_test
