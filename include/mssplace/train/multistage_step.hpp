#pragma once
// The multi-stage training step (MinkLoc3Dv2, training/trainer.py::
// multistaged_training_step), which bounds memory by the chunk instead of the
// batch and is also the data-parallel step (each rank's slice is its chunks):
//   1. descriptors of this rank's slice, chunk by chunk, in train mode with no
//      tape (only [chunk, D] descriptors are kept);
//   2. all ranks' descriptors gathered (MPI_Allgatherv; a copy in one
//      process), then mining, the loss and dL/dE on the WHOLE global batch,
//      exactly as the single-pass step does;
//   3. every chunk forwarded again with the tape and back-propagated from its
//      rows of dL/dE; parameter gradients accumulate over the chunks, then are
//      summed over the ranks in fixed buckets (MPI_Allreduce).
// Stages 1 and 3 see the same chunks in the same order, each chunk's Context
// seeded by (step seed, first row of the chunk in the global batch), so
// dropout masks agree; batch norm normalises each chunk with that chunk's own
// statistics in both stages. The descriptors of stage 3 are checked against
// stage 1's (a model whose forward is not reproducible would silently get the
// wrong gradient). Stage 1's running-statistics updates are undone, so the
// buffers see each chunk once, as in stage 3. Across ranks the buffers are
// averaged after each step (docs/distributed.md: batch-norm semantics).
//
// With BN, a chunked step therefore equals the single-pass step only when a
// chunk is the whole batch; without BN (or in eval-mode BN) they are equal for
// any chunk size up to floating-point summation order.
#include <cmath>
#include <functional>
#include <type_traits>
#include <vector>

#include "mssplace/autograd/context.hpp"
#include "mssplace/loss/distance.hpp"
#include "mssplace/mining/batch_hard.hpp"
#include "mssplace/mining/masks.hpp"
#include "mssplace/optim/param_list.hpp"
#include "mssplace/train/collective.hpp"
#include "mssplace/train/policies.hpp"

namespace mssplace {

/// What one step reports (the loss's stats on the global batch).
struct StepStats {
  double loss = 0, non_zero_rate = 0, mean_pos_dist = 0, mean_neg_dist = 0;
  index_t num_non_zero = 0, num_triplets = 0;
};

/// How the step runs: the chunk size (0 = the rank's whole slice in one chunk) and the communicator.
struct StepPlan {
  index_t chunk = 0;
  Collective* comm = nullptr;  ///< nullptr: one process
  index_t bucket = 1 << 20;    ///< gradient elements per all-reduce
};

namespace detail {

template <class T, class Model>
std::vector<Param<T>*> buffers_of(Model& model) {
  std::vector<Param<T>*> out;
  visit_parameters(model, [&](std::string_view, Param<T>& p) {
    if (!p.trainable) out.push_back(&p);
  });
  return out;
}

/// Sums the buffers' values over the ranks (for their mean), in buckets of fixed order.
template <class T>
void allreduce_values(Collective& c, const std::vector<Param<T>*>& ps, index_t bucket) {
  std::vector<T> buf;
  std::vector<Param<T>*> pending;  // packed in buf, in order
  auto flush = [&] {
    if (buf.empty()) return;
    c.allreduce_sum(buf.data(), buf.size());
    const T* src = buf.data();
    for (Param<T>* p : pending) {
      std::copy_n(src, p->value.numel(), p->value.data());
      src += p->value.numel();
    }
    buf.clear();
    pending.clear();
  };
  for (Param<T>* p : ps) {
    buf.insert(buf.end(), p->value.data(), p->value.data() + p->value.numel());
    pending.push_back(p);
    if (static_cast<index_t>(buf.size()) >= bucket) flush();
  }
  flush();
}

/// The parameter gradients of a step, summed over the chunks and then over the
/// ranks in double (for float models). Every chunk's gradient is computed from
/// zero and added to the accumulator in chunk order, the accumulators of the
/// ranks are summed (MPI_Allreduce, fixed buckets), and the total is rounded to
/// T once. A sum of a few floats in double is exact unless their exponents are
/// more than 29 apart (then off by 2^-53 of the largest), so N ranks of one chunk
/// each and one process of the same N chunks round to the same float gradient
/// (two terms: always), whatever order MPI adds the ranks in;
/// accumulating chunk k straight onto chunks 0..k-1 (what the tape does) rounds
/// differently and Adam's 1/sqrt(v) enlarges that on near-zero gradients
/// (docs/distributed.md: equivalence).
template <class T>
class GradientSum {
 public:
  using Acc = std::conditional_t<std::is_same_v<T, float>, double, T>;
  explicit GradientSum(std::vector<Param<T>*> ps) : ps_(std::move(ps)) {
    std::size_t n = 0;
    for (Param<T>* p : ps_) n += static_cast<std::size_t>(p->value.numel());
    acc_.assign(n, Acc(0));
  }
  /// Adds the parameters' gradients (one chunk's backward) and zeroes them for the next chunk.
  void add_chunk() {
    Acc* a = acc_.data();
    for (Param<T>* p : ps_) {
      const index_t n = p->value.numel();
      if (p->grad.defined()) {
        const T* g = p->grad.data();
        for (index_t i = 0; i < n; ++i) a[i] += static_cast<Acc>(g[i]);
        p->grad.zero();
      }
      a += n;
    }
  }
  /// Sums over the ranks and writes the rounded totals back as the parameters' gradients.
  void finish(Collective& c, index_t bucket) {
    if (c.size() > 1)
      for (std::size_t off = 0; off < acc_.size(); off += static_cast<std::size_t>(bucket))
        c.allreduce_sum(acc_.data() + off, std::min(acc_.size() - off, static_cast<std::size_t>(bucket)));
    const Acc* a = acc_.data();
    for (Param<T>* p : ps_) {
      if (!p->grad.defined() || !(p->grad.shape() == p->value.shape())) p->grad = Tensor<T>(p->value.shape());
      T* g = p->grad.data();
      for (index_t i = 0, n = p->value.numel(); i < n; ++i) g[i] = static_cast<T>(a[i]);
      a += p->value.numel();
    }
  }

 private:
  std::vector<Param<T>*> ps_;
  std::vector<Acc> acc_;
};

template <class T>
void check_same_descriptors(const Tensor<T>& stage1, index_t row0, const Tensor<T>& stage3) {
  double diff = 0, norm = 0;
  const index_t n = stage3.numel();
  for (index_t i = 0; i < n; ++i) {
    const double a = stage1[row0 * stage3.dim(1) + i], b = stage3[i];
    diff = std::max(diff, std::abs(a - b));
    norm = std::max(norm, std::abs(a));
  }
  MSSPLACE_CHECK(diff <= 1e-4 * (1 + norm), Error, "multi-stage step: the chunk at row ", row0,
                 " gave different descriptors when forwarded again (max difference ", diff,
                 "); the model's forward must be reproducible under the same seed (random draws from ctx.rng() only)");
}

}  // namespace detail

/// One multi-stage step over the global batch described by `positions` (B rows;
/// `batch` holds them all). forward(ctx, batch) -> [n, D]; slice(batch, b, e) -> rows [b, e).
/// Gradients are left in the parameters (zeroed first), summed over ranks; the caller steps the optimiser.
/// `dist` gives the miner its distances and `masks` the positive / negative pairs (the Trainer's policies).
template <class T, class Model, class Batch, class ForwardFn, class SliceFn, class MinerT, class Loss,
          class Dist = EuclideanDistance, class Masks = RadiusMasks>
StepStats multistage_step(Model& model, const Batch& batch, const std::vector<Position>& positions, ForwardFn&& forward,
                          SliceFn&& slice, MinerT& miner, const Loss& loss, std::uint64_t step_seed, const StepPlan& plan,
                          const Dist& dist = {}, const Masks& masks = {}) {
  Collective& c = plan.comm ? *plan.comm : local_collective();
  const index_t B = static_cast<index_t>(positions.size());
  MSSPLACE_CHECK(B >= c.size(), ValueError, "multi-stage step: a batch of ", B, " cannot be split over ", c.size(), " ranks");
  if constexpr (requires { static_cast<bool>(slice); })
    MSSPLACE_CHECK(static_cast<bool>(slice), ValueError,
                   "multi-stage step: the training hooks have no `slice` (needed for --chunk and for several ranks)");
  std::vector<index_t> counts;
  for (int r = 0; r < c.size(); ++r) counts.push_back(rank_slice(B, c.size(), r).size());
  const Slice mine = rank_slice(B, c.size(), c.rank());
  const index_t chunk = plan.chunk > 0 ? plan.chunk : mine.size();
  std::vector<Slice> chunks;
  for (index_t s = mine.begin; s < mine.end; s += chunk) chunks.push_back({s, std::min(s + chunk, mine.end)});
  auto chunk_seed = [&](index_t row0) { return row0 == 0 ? step_seed : mix_seed(step_seed, static_cast<std::uint64_t>(row0)); };

  auto params = optim::trainable_parameters<T>(model);
  for (auto& p : params) p.param->zero_grad();
  const auto buffers = detail::buffers_of<T>(model);

  // Stage 1: descriptors without the tape; running statistics restored afterwards.
  std::vector<Tensor<T>> saved;
  for (Param<T>* p : buffers) saved.push_back(p->value.clone());
  Tensor<T> local;
  for (const Slice& ch : chunks) {
    Context<T> ctx(Mode::train, chunk_seed(ch.begin));
    NoGradGuard<T> ng(ctx);
    const Tensor<T> e = forward(ctx, slice(batch, ch.begin, ch.end)).value();  // a copy: the Var is a temporary
    MSSPLACE_CHECK(e.shape().rank() == 2 && e.dim(0) == ch.size(), ShapeError, "multi-stage step: the model returned ",
                   e.shape().str(), " for a chunk of ", ch.size());
    if (!local.defined()) local = Tensor<T>({mine.size(), e.dim(1)});
    std::copy_n(e.data(), e.numel(), local.data() + (ch.begin - mine.begin) * e.dim(1));
  }
  for (std::size_t i = 0; i < buffers.size(); ++i) std::copy_n(saved[i].data(), saved[i].numel(), buffers[i]->value.data());
  const auto dims = c.allgather(static_cast<std::uint64_t>(local.dim(1)));
  for (std::size_t r = 0; r < dims.size(); ++r)
    MSSPLACE_CHECK(dims[r] == dims[0], ShapeError, "multi-stage step: rank ", r, " has descriptors of dimension ", dims[r],
                   ", rank 0 has ", dims[0]);
  const index_t D = local.dim(1);

  // Stage 2: mining, loss and dL/dE on the global batch.
  Tensor<T> all({B, D});
  c.allgather_rows(local.data(), all.data(), counts, D);
  Context<T> lctx(Mode::train);
  Var<T> E = lctx.input(all, true);
  Triplets t;
  {
    NoGradGuard<T> ng(lctx);
    t = miner.mine(dist.matrix(all), masks(positions));
  }
  auto res = loss(E, t);
  StepStats st{res.stats.loss, res.stats.non_zero_rate, res.stats.mean_pos_dist, res.stats.mean_neg_dist,
               res.stats.num_non_zero, res.stats.num_triplets};
  if (!std::isfinite(st.loss) || !res.loss.requires_grad()) return st;  // the caller reports a NaN loss
  lctx.backward(res.loss);
  const Tensor<T>& G = E.grad();

  // Stage 3: the same chunks again, with the tape, seeded by their slice of dL/dE.
  std::vector<Param<T>*> ps;
  for (auto& p : params) ps.push_back(p.param);
  detail::GradientSum<T> sum(ps);
  for (const Slice& ch : chunks) {
    Context<T> ctx(Mode::train, chunk_seed(ch.begin));
    Var<T> e = forward(ctx, slice(batch, ch.begin, ch.end));
    detail::check_same_descriptors(local, ch.begin - mine.begin, e.value());
    Tensor<T> g({ch.size(), D});
    std::copy_n(G.data() + ch.begin * D, ch.size() * D, g.data());
    if (e.requires_grad()) ctx.backward(e, std::move(g));
    sum.add_chunk();
  }
  sum.finish(c, plan.bucket);
  if (c.size() > 1) {
    detail::allreduce_values(c, buffers, plan.bucket);  // per-rank statistics, then their mean
    for (Param<T>* p : buffers) p->value.array() /= static_cast<T>(c.size());
  }
  return st;
}

}  // namespace mssplace
