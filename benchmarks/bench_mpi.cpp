// The collectives of a data-parallel step (train/mpi_collective.hpp) on their
// own: the sum of the parameter gradients (in double, as the multi-stage step
// sends them; the LiDAR branch has ~1.1 M parameters) and the all-gather of
// [B, 256] descriptors. Their time against a step's (BM_ChunkedStep) says how
// much overlapping the all-reduce with the backward pass could save
// (docs/distributed.md). Run under mpirun, e.g.
//   mpirun -np 2 --bind-to none build/benchmarks/bench_mpi
// Without mpirun (or without MPI) the collectives are the one-process copies.
// Fixed iteration counts: every rank must run the same number of collectives.
// smoke-filter: ^BM_Allreduce/1024/
#include <benchmark/benchmark.h>

#include "bench_main.hpp"

#include <cstdlib>
#include <memory>
#include <mssplace/train/mpi_collective.hpp>
#include <vector>

namespace ms = mssplace;

namespace {

ms::Collective& comm() {
#ifdef MSSPLACE_HAS_MPI
  static std::unique_ptr<ms::MpiSession> session;
  static std::unique_ptr<ms::MpiCollective> c;
  if (!c && (std::getenv("OMPI_COMM_WORLD_SIZE") || std::getenv("PMIX_RANK"))) {
    static int argc = 0;
    static char** argv = nullptr;
    session = std::make_unique<ms::MpiSession>(&argc, &argv);
    c = std::make_unique<ms::MpiCollective>();
  }
  if (c) return *c;
#endif
  return ms::local_collective();
}

void BM_Allreduce(benchmark::State& state) {
  std::vector<double> g(static_cast<std::size_t>(state.range(0)), 1.0);
  for (auto _ : state) comm().allreduce_sum(g.data(), g.size());
  state.SetBytesProcessed(state.iterations() * state.range(0) * 8);
  state.counters["ranks"] = comm().size();
}

void BM_AllgatherRows(benchmark::State& state) {
  const ms::index_t B = state.range(0), D = 256;
  std::vector<ms::index_t> counts;
  for (int r = 0; r < comm().size(); ++r) counts.push_back(ms::rank_slice(B, comm().size(), r).size());
  std::vector<float> local(static_cast<std::size_t>(counts[static_cast<std::size_t>(comm().rank())] * D), 1.f);
  std::vector<float> all(static_cast<std::size_t>(B * D));
  for (auto _ : state) comm().allgather_rows(local.data(), all.data(), counts, D);
  state.counters["ranks"] = comm().size();
}

}  // namespace

BENCHMARK(BM_Allreduce)->Arg(1024)->Arg(1 << 20)->Arg(1100000)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(50);
BENCHMARK(BM_AllgatherRows)->Arg(16)->Arg(128)->Arg(2048)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(50);

MSSPLACE_BENCHMARK_MAIN();
