// A full disk while `describe`, `eval --json` and `synth` write their outputs: the child
// runs under a small RLIMIT_FSIZE with SIGXFSZ ignored, so a write past the limit fails
// with EFBIG exactly where a full file system fails with ENOSPC. Each command must stop
// non-zero with an error naming the file, leave the previous output byte-identical and
// leave no temporary or half-written file under a final name (docs/reliability.md).
// The describe / eval cases read KITTI 06 from ../shared/data and skip without it.
#include <doctest/doctest.h>

#include <mssplace/data/kitti_bev.hpp>
#include <mssplace/io/safetensors.hpp>
#include <mssplace/io/state_dict.hpp>
#include <mssplace_app/recipes/bev.hpp>

#include "support/testing.hpp"
#include "train_support.hpp"

using namespace mssplace;
using namespace train_test;

namespace {

void write_text(const fs::path& p, const std::string& s) { std::ofstream(p, std::ios::binary) << s; }

/// Runs the CLI with RLIMIT_FSIZE = limit bytes (SIGXFSZ ignored: a write past it fails with
/// EFBIG). Its output goes through a pipe, which the limit does not cut, so the error is read whole.
Exit run_with_file_limit(const std::vector<std::string>& argv, long long limit) {
  int fds[2];
  REQUIRE(::pipe(fds) == 0);
  const pid_t pid = ::fork();
  REQUIRE(pid >= 0);
  if (pid == 0) {
    ::close(fds[0]);
    ::dup2(fds[1], 1), ::dup2(fds[1], 2);
    ::signal(SIGXFSZ, SIG_IGN);
    const rlimit rl{static_cast<rlim_t>(limit), static_cast<rlim_t>(limit)};
    ::setrlimit(RLIMIT_FSIZE, &rl);
    std::vector<char*> a;
    for (const auto& x : argv) a.push_back(const_cast<char*>(x.c_str()));
    a.push_back(nullptr);
    ::execv(a[0], a.data());
    ::_exit(127);
  }
  ::close(fds[1]);
  Exit e;
  char buf[4096];
  for (ssize_t n; (n = ::read(fds[0], buf, sizeof buf)) > 0;) e.log.append(buf, static_cast<std::size_t>(n));
  ::close(fds[0]);
  int st = 0;
  ::waitpid(pid, &st, 0);
  e.rc = WIFEXITED(st) ? WEXITSTATUS(st) : -WTERMSIG(st);
  return e;
}

bool has_temporaries(const fs::path& dir) {
  for (const auto& e : fs::recursive_directory_iterator(dir))
    if (e.path().filename().string().find(".tmp.") != std::string::npos) return true;
  return false;
}

}  // namespace

TEST_CASE("outputs: a full disk stops describe and eval --json, the previous output intact") {
  const std::string root = ::testing::shared_data("bevplace_kitti_bev/KITTI");
  if (root.empty()) {
    MESSAGE("skipped: ../shared/data/bevplace_kitti_bev/KITTI is absent");
    return;
  }
  const fs::path dir = scratch() / "full_outputs";
  fs::create_directories(dir);
  // eval --json: the JSON (a few hundred bytes) does not fit in 32 bytes
  const fs::path json = dir / "r.json";
  write_text(json, "previous");
  Exit e = run_with_file_limit({MSSPLACE_CLI, "eval", "--dataset", "kitti-bev", "--data", root, "--sequence", "06",
                                "--raw-pixels", "--json", json.string()},
                               32);
  CHECK(e.rc != 0);
  CHECK_MESSAGE(e.log.find(json.string()) != std::string::npos, e.log);
  CHECK_MESSAGE(e.log.find("File too large") != std::string::npos, e.log);
  CHECK(slurp(json) == "previous");
  CHECK(!has_temporaries(dir));

  // describe: three BEV images with untrained bev weights (3 x 256 floats: > 1 KiB)
  const auto seq = data::open_kitti_bev(root, "06");
  const fs::path imgs = dir / "imgs";
  fs::create_directories(imgs);
  for (index_t i : {0, 1, 2}) fs::copy_file(seq.image_path(i), imgs / fs::path(seq.image_path(i)).filename());
  Rng rng(5);
  BevModel<float> m(rng);
  io::SafeTensors st = io::state_dict(m);
  BevTrainConfig c;
  c.input = {.pool = 8};
  bev_run_config(c).write(st);
  const fs::path w = dir / "bev.safetensors", out = dir / "d.safetensors";
  st.save(w.string());
  write_text(out, "previous");
  e = run_with_file_limit(
      {MSSPLACE_CLI, "describe", "--images", imgs.string(), "--weights", w.string(), "--output", out.string()}, 1024);
  CHECK(e.rc != 0);
  CHECK_MESSAGE(e.log.find(out.string()) != std::string::npos, e.log);
  CHECK(slurp(out) == "previous");
  CHECK(!has_temporaries(dir));
  // and with room it writes the descriptors
  e = run({MSSPLACE_CLI, "describe", "--images", imgs.string(), "--weights", w.string(), "--output", out.string()});
  REQUIRE_MESSAGE(e.rc == 0, e.log);
  CHECK(io::SafeTensors::load(out.string()).get<float>("descriptors").shape() == Shape{3, 256});
}

TEST_CASE("outputs: a full disk stops synth at its first write, nothing left under a final name") {
  const fs::path out = scratch() / "full_synth";
  const Exit e = run_with_file_limit({MSSPLACE_CLI, "synth", "--preset", "tiny", "--out", out.string()}, 4096);
  CHECK(e.rc != 0);
  CHECK_MESSAGE(e.log.find("File too large") != std::string::npos, e.log);
  REQUIRE(fs::exists(out));
  CHECK(!fs::exists(out / "synth_meta.json"));  // written last: its absence marks the world incomplete
  CHECK(!has_temporaries(out));
  // the clouds (96 KiB each) are the first files written and the largest: the first one fails
  CHECK_MESSAGE(e.log.find(".bin: write failed") != std::string::npos, e.log);
  for (const auto& f : fs::recursive_directory_iterator(out)) CHECK_MESSAGE(!f.is_regular_file(), f.path().string());
}
