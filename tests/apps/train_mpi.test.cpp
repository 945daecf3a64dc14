// `mpirun -np 2 mssplace train`: data-parallel training against one process
// (issue 16 item 3). Two ranks with a batch of 16 (8 each, different samples
// per rank) and one process with --chunk 8 run the same multi-stage step on the
// same global batch, so after three steps the learnable parameters agree
// (text: no batch norm; lidar and image: batch norm per chunk, running
// statistics averaged over ranks) and the logged losses are the same; a resume may change the number
// of ranks; a rank that fails ends every rank with an error naming it, within
// a time limit; ranks started with different arguments stop before any step.
// Compiled only when CMake found MPI (MSSPLACE_MPIEXEC is mpiexec's path).
#ifdef MSSPLACE_MPIEXEC
#include <nlohmann/json.hpp>

#include "train_support.hpp"

using namespace train_test;

namespace {

std::vector<std::string> mpirun(int np) {
  std::vector<std::string> a{MSSPLACE_MPIEXEC, "-np", std::to_string(np), "--oversubscribe"};
  if (::geteuid() == 0) a.push_back("--allow-run-as-root");  // CI runs as root
  return a;
}

std::vector<std::string> operator+(std::vector<std::string> a, const std::vector<std::string>& b) {
  a.insert(a.end(), b.begin(), b.end());
  return a;
}

// train_args without the program name (mpirun takes it first).
std::vector<std::string> batch16(const fs::path& out, int epochs, const std::vector<std::string>& extra = {},
                                 const std::string& modality = "text") {
  auto a = train_args(out, epochs, std::vector<std::string>{"--max-batches", "3"} + extra);
  *(std::find(a.begin(), a.end(), std::string("--batch-size")) + 1) = "16";
  *(std::find(a.begin(), a.end(), std::string("-m")) + 1) = modality;
  return a;
}

// The "relative difference" of the learnable parameters: max over tensors of ||a - b|| / ||b||, buffers
// (batch-norm running statistics and counts, which differ by the documented choice) left out; a tensor of zeros compares absolutely.
double max_param_rel_diff(const fs::path& a, const fs::path& b) {
  const auto sa = mssplace::io::SafeTensors::load(a.string()), sb = mssplace::io::SafeTensors::load(b.string());
  REQUIRE(sa.tensors.size() == sb.tensors.size());
  double worst = 0;
  for (const auto& [k, e] : sa.tensors) {
    (void)e;
    if (k.find("running_") != std::string::npos || k.find("num_batches_tracked") != std::string::npos) continue;
    const auto x = sa.get<float>(k).to_vector(), y = sb.get<float>(k).to_vector();
    REQUIRE_MESSAGE(x.size() == y.size(), k);
    double d = 0, n = 0;
    for (std::size_t i = 0; i < x.size(); ++i) d += (double(x[i]) - y[i]) * (double(x[i]) - y[i]), n += double(y[i]) * y[i];
    worst = std::max(worst, std::sqrt(d / std::max(n, 1.0)));
  }
  return worst;
}

// 2 ranks (batch 16, 8 per rank, different samples on each) against one process with --chunk 8, three steps.
void check_two_ranks_match_chunks(const std::string& modality, const std::string& tag) {
  const fs::path two = scratch() / ("mpi2_" + tag), one = scratch() / ("mpi1_" + tag);
  Exit e = run(mpirun(2) + batch16(two, 1, {}, modality), 180);
  REQUIRE_MESSAGE(e.rc == 0, e.log);
  e = run(batch16(one, 1, {"--chunk", "8"}, modality), 180);
  REQUIRE_MESSAGE(e.rc == 0, e.log);
  const double d = max_param_rel_diff(two / "last.safetensors", one / "last.safetensors");
  MESSAGE(modality << ": max relative difference of the learnable parameters: " << d);
  CHECK(d <= 1e-5);
  const auto l2 = losses(two / "log.jsonl"), l1 = losses(one / "log.jsonl");
  REQUIRE(l2.size() == 1);
  CHECK(l2[0] == doctest::Approx(l1[0]).epsilon(1e-6));
}

}  // namespace

TEST_SUITE("apps") {
  TEST_CASE("mpirun -np 2 train: the parameters and losses of one process with --chunk 8 after three steps (text)") {
    check_two_ranks_match_chunks("text", "text");
  }

  // Both with batch norm in every block (per chunk; the running statistics are left out of the comparison).
  TEST_CASE("mpirun -np 2 train: the parameters and losses of one process with --chunk 8 after three steps (lidar, batch norm)") {
    check_two_ranks_match_chunks("lidar", "lidar");
  }

  TEST_CASE("mpirun -np 2 train: the parameters and losses of one process with --chunk 8 after three steps (image, batch norm)") {
    check_two_ranks_match_chunks("image", "image");
  }

  TEST_CASE("mpirun -np 2 train --dataset kitti-bev: the parameters and losses of one process with --chunk 8 after three steps") {
    const std::string root = testing::shared_data("bevplace_kitti_bev/KITTI");
    if (root.empty()) {
      MESSAGE("skipped: ../shared/data/bevplace_kitti_bev/KITTI is absent");
      return;
    }
    const fs::path two = scratch() / "mpi2_bev", one = scratch() / "mpi1_bev";
    auto args = bev_train_args(two, root, 1);
    args.erase(args.begin());  // mpirun takes the program first
    Exit e = run(mpirun(2) + std::vector<std::string>{MSSPLACE_CLI} + args, 180);
    REQUIRE_MESSAGE(e.rc == 0, e.log);
    e = run(bev_train_args(one, root, 1, {"--chunk", "8"}), 180);
    REQUIRE_MESSAGE(e.rc == 0, e.log);
    const double d = max_param_rel_diff(two / "last.safetensors", one / "last.safetensors");
    MESSAGE("bev: max relative difference of the learnable parameters: " << d);
    CHECK(d <= 1e-5);
    const auto l2 = losses(two / "log.jsonl"), l1 = losses(one / "log.jsonl");
    REQUIRE(l2.size() == 1);
    CHECK(l2[0] == doctest::Approx(l1[0]).epsilon(1e-6));
  }

  TEST_CASE("mpirun: a run saved by one process resumes on two ranks (and the reverse) with the same result") {
    const fs::path ref = scratch() / "mpi_ref", a = scratch() / "mpi_a", b = scratch() / "mpi_b";
    Exit e = run(batch16(ref, 2, {"--chunk", "8"}));
    REQUIRE_MESSAGE(e.rc == 0, e.log);
    e = run(batch16(a, 1, {"--chunk", "8"}));
    REQUIRE_MESSAGE(e.rc == 0, e.log);
    e = run(mpirun(2) + batch16(a, 2, {"--resume", (a / "last").string()}), 120);
    REQUIRE_MESSAGE(e.rc == 0, e.log);
    CHECK(rel_diff(all_values(a / "last.safetensors"), all_values(ref / "last.safetensors")) <= 1e-5);
    e = run(mpirun(2) + batch16(b, 1), 120);
    REQUIRE_MESSAGE(e.rc == 0, e.log);
    e = run(batch16(b, 2, {"--chunk", "8", "--resume", (b / "last").string()}));
    REQUIRE_MESSAGE(e.rc == 0, e.log);
    CHECK(rel_diff(all_values(b / "last.safetensors"), all_values(ref / "last.safetensors")) <= 1e-5);
  }

  TEST_CASE("mpirun: a rank that fails ends every rank non-zero with a message naming it, never a hang") {
    const fs::path out = scratch() / "mpi_fail";
    auto rank0 = batch16(out, 1);
    auto rank1 = batch16(out, 1);
    rank1[std::find(rank1.begin(), rank1.end(), std::string("-d")) - rank1.begin() + 1] = (scratch() / "no_such_dataset").string();
    // MPMD: rank 0 and rank 1 get different arguments
    auto args = std::vector<std::string>{MSSPLACE_MPIEXEC, "-np", "1", "--oversubscribe"};
    if (::geteuid() == 0) args.push_back("--allow-run-as-root");
    args = args + rank0 + std::vector<std::string>{":", "-np", "1"} + rank1;
    const auto t0 = std::chrono::steady_clock::now();
    const Exit e = run(args, 60);
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    INFO(e.log);
    CHECK_FALSE(e.timed_out);
    CHECK(e.rc != 0);
    CHECK(e.log.find("rank 1 of 2 failed") != std::string::npos);
    CHECK(e.log.find("no_such_dataset") != std::string::npos);
    MESSAGE("the failed job ended after " << s << " s");
    CHECK_FALSE(fs::exists(out / "last.train.safetensors"));
  }

  TEST_CASE("mpirun: ranks started with different arguments stop on every rank before any step") {
    const fs::path out = scratch() / "mpi_mismatch";
    auto rank1 = batch16(out, 1, {"--lr", "0.002"});
    auto args = std::vector<std::string>{MSSPLACE_MPIEXEC, "-np", "1", "--oversubscribe"};
    if (::geteuid() == 0) args.push_back("--allow-run-as-root");
    args = args + batch16(out, 1) + std::vector<std::string>{":", "-np", "1"} + rank1;
    const Exit e = run(args, 60);
    INFO(e.log);
    CHECK_FALSE(e.timed_out);
    CHECK(e.rc != 0);
    for (const char* r : {"rank 0 of 2 failed", "rank 1 of 2 failed"}) CHECK(e.log.find(r) != std::string::npos);
    CHECK(e.log.find("different configuration or data") != std::string::npos);
    CHECK_FALSE(fs::exists(out / "last.train.safetensors"));
  }
}
#endif
