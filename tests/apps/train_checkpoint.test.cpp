// `mssplace train` checkpoints under crashes and a full disk (issue 16 item 4,
// issue 17 item 4): a run killed with SIGKILL (mid-epoch, at random moments,
// during checkpoint writes) leaves every checkpoint file complete (the previous
// or the next version), `--resume` continues it, and the resumed run ends with
// bitwise the weights of a run never interrupted; a disk that fills up stops
// the run with an error naming the file, and the previous checkpoint is intact.
// The text branch on the `tiny` synthetic world: a run of 4 epochs is ~1 s.
#include <sys/mount.h>

#include <algorithm>
#include <nlohmann/json.hpp>
#include <random>

#include "train_support.hpp"

using namespace train_test;
using mssplace::io::SafeTensors;

namespace {

const std::vector<std::string> kEvery{"--checkpoint-every", "1"};

/// (epoch, step) of a checkpoint file; REQUIREs that it is complete (parses, all tensors readable).
std::pair<long, long> position(const fs::path& p) {
  const SafeTensors s = SafeTensors::load(p.string());
  for (const auto& [k, e] : s.tensors) {
    (void)e;
    (void)s.get<float>(k);
  }
  return {std::stol(s.metadata.at("epoch")), s.metadata.count("step") ? std::stol(s.metadata.at("step")) : 0L};
}

/// The uninterrupted reference run (4 epochs), once per test binary.
const fs::path& reference() {
  static const fs::path out = [] {
    const fs::path o = scratch() / "reference";
    const Exit e = run(train_args(o, 4, kEvery));
    REQUIRE_MESSAGE(e.rc == 0, e.log);
    return o;
  }();
  return out;
}

void check_same_as_reference(const fs::path& out) {
  auto args = train_args(out, 4, kEvery);
  if (fs::exists(out / "last.train.safetensors")) args.insert(args.end(), {"--resume", (out / "last").string()});
  const Exit e = run(args);
  REQUIRE_MESSAGE(e.rc == 0, e.log);
  CHECK(all_values(out / "last.safetensors") == all_values(reference() / "last.safetensors"));  // bitwise
  CHECK(all_values(out / "best.safetensors") == all_values(reference() / "best.safetensors"));
  CHECK(losses(out / "log.jsonl") == losses(reference() / "log.jsonl"));  // one line per epoch, the same values
}

bool has_temporary(const fs::path& dir) {
  for (const auto& f : fs::directory_iterator(dir))
    if (f.path().filename().string().find(".tmp.") != std::string::npos) return true;
  return false;
}

}  // namespace

TEST_SUITE("apps") {
  TEST_CASE("train --checkpoint-every: SIGKILL mid-epoch, --resume continues from that step with bitwise the same weights") {
    const fs::path out = scratch() / "killed";
    const Child c = spawn(train_args(out, 4, kEvery), scratch() / "killed.log");
    const fs::path state = out / "last.train.safetensors";
    std::pair<long, long> at{-1, -1};
    const auto t0 = std::chrono::steady_clock::now();
    while (std::chrono::steady_clock::now() - t0 < std::chrono::seconds(60)) {  // first mid-epoch checkpoint of epoch 2
      if (fs::exists(state)) {
        try {
          at = position(state);
        } catch (const mssplace::Error&) {
        }
        if (at.first == 1 && at.second >= 2) break;
      }
      std::this_thread::sleep_for(std::chrono::microseconds(200));
    }
    ::kill(c.pid, SIGKILL);
    const Exit e = wait(c);
    REQUIRE_MESSAGE(e.rc == -SIGKILL, "the run ended before it could be killed: " << e.log);
    at = position(state);
    MESSAGE("killed with the checkpoint at epoch " << at.first << " + " << at.second << " batches");
    CHECK(at.first < 4);
    check_same_as_reference(out);
  }

  TEST_CASE("train: 10 SIGKILLs at random moments leave complete checkpoints, and --resume finishes the same run") {
    const fs::path out = scratch() / "random_kills";
    std::mt19937 gen(20261218);
    std::uniform_int_distribution<int> delay_us(20'000, 450'000);  // start-up ~0.1-0.3 s, an epoch ~0.15 s
    std::pair<long, long> last{-1, -1};
    int during_write = 0, finished = 0;
    for (int k = 0; k < 10; ++k) {
      CAPTURE(k);
      auto args = train_args(out, 4, kEvery);
      if (fs::exists(out / "last.train.safetensors")) args.insert(args.end(), {"--resume", (out / "last").string()});
      const Child c = spawn(args, scratch() / "random.log");
      std::this_thread::sleep_for(std::chrono::microseconds(delay_us(gen)));
      ::kill(c.pid, SIGKILL);
      const Exit e = wait(c);
      if (e.rc == 0) ++finished;  // it finished first: start again from scratch so every kill hits a live run
      CHECK_MESSAGE((e.rc == 0 || e.rc == -SIGKILL), e.log);
      if (!fs::exists(out / "last.train.safetensors")) continue;  // killed before the first checkpoint
      if (has_temporary(out)) ++during_write;
      const auto st = position(out / "last.train.safetensors");
      CHECK(st >= last);  // the previous or a later complete version, never an older or a torn one
      if (fs::exists(out / "last.safetensors"))  // written after the state (absent after a kill between the first two)
        CHECK(position(out / "last.safetensors") <= st);
      if (fs::exists(out / "best.safetensors")) (void)position(out / "best.safetensors");
      (void)SafeTensors::load((out / "tfidf.safetensors").string());
      if (fs::exists(out / "log.jsonl")) {
        std::ifstream f(out / "log.jsonl");
        for (std::string line; std::getline(f, line);) CHECK_FALSE(nlohmann::json::parse(line, nullptr, false).is_discarded());
      }
      last = st;
      if (e.rc == 0) {
        fs::remove_all(out);
        last = {-1, -1};
      }
    }
    MESSAGE(during_write << " of 10 kills left a temporary file (killed during a write); " << finished
                         << " runs finished before their kill");
    check_same_as_reference(out);
    CHECK_FALSE(has_temporary(out));  // the resumed run removed the temporaries of the killed writers
  }

  TEST_CASE("train: a full disk stops the run with an error naming the file, and the previous checkpoint is intact") {
    const fs::path prev = scratch() / "disk_prev";
    Exit e = run(train_args(prev, 1));
    REQUIRE_MESSAGE(e.rc == 0, e.log);
    const auto state_size = static_cast<long long>(fs::file_size(prev / "last.train.safetensors"));
    // A tmpfs just too small for a second copy of the training state (needs root); otherwise
    // RLIMIT_FSIZE below the state's size, which fails the same write with EFBIG.
    const fs::path out = scratch() / "disk_full";
    fs::create_directories(out);
    long long used = 0;
    for (const auto& f : fs::directory_iterator(prev)) used += (static_cast<long long>(f.file_size()) + 4095) / 4096 * 4096;
    const std::string opts = "size=" + std::to_string(used + state_size / 2);
    const bool mounted = ::geteuid() == 0 && ::mount("tmpfs", out.c_str(), "tmpfs", 0, opts.c_str()) == 0;
    for (const auto& f : fs::directory_iterator(prev)) fs::copy_file(f.path(), out / f.path().filename());
    const std::string how = mounted ? "tmpfs of " + opts : std::string("no tmpfs (not root or mount refused): RLIMIT_FSIZE");
    MESSAGE(how);
    e = run(train_args(out, 3, {"--resume", (out / "last").string()}), 120, mounted ? 0 : state_size - 1);
    const auto before = position(out / "last.train.safetensors");
    const bool tmp_left = has_temporary(out);
    if (mounted) ::umount2(out.c_str(), MNT_DETACH);
    CHECK(e.rc == 1);
    INFO(e.log);
    CHECK((e.log.find("No space left on device") != std::string::npos || e.log.find("File too large") != std::string::npos));
    CHECK(e.log.find((out / "last.train.safetensors").string()) != std::string::npos);
    CHECK(before == std::make_pair(1L, 0L));  // the epoch-1 checkpoint, complete
    CHECK_FALSE(tmp_left);                     // the failed write removed its temporary file
  }

  TEST_CASE("train --dataset kitti-bev --resume: one epoch, resumed for a second, is bitwise the two-epoch run") {
    const std::string root = testing::shared_data("bevplace_kitti_bev/KITTI");
    if (root.empty()) {
      MESSAGE("skipped: ../shared/data/bevplace_kitti_bev/KITTI is absent");
      return;
    }
    const fs::path full = scratch() / "bev_full", cut = scratch() / "bev_cut";
    Exit e = run(bev_train_args(full, root, 2));
    REQUIRE_MESSAGE(e.rc == 0, e.log);
    e = run(bev_train_args(cut, root, 1));
    REQUIRE_MESSAGE(e.rc == 0, e.log);
    e = run(bev_train_args(cut, root, 2, {"--resume", (cut / "last").string()}));
    REQUIRE_MESSAGE(e.rc == 0, e.log);
    CHECK(all_values(cut / "last.safetensors") == all_values(full / "last.safetensors"));
    CHECK(losses(cut / "log.jsonl") == losses(full / "log.jsonl"));
  }
}
