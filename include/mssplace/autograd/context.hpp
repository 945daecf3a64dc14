#pragma once
// Context<T>: the define-by-run tape plus the run mode (train/eval), the
// grad-enabled flag and the random generator. Ops record one node per
// coarse operation (conv2d, batch_norm, GeM...); the node list is already in
// topological order, so backward() is a reverse loop. Layers never write
// backward: only ops do, through Context::record.
//
// Gradient contract: a node's backward ADDS into its inputs' gradients, never
// overwrites, so a value used twice gets both terms. Three ways in, cheapest last:
//   grad_sink(v)   a zero-filled tensor to add into;
//   grad_slot(v)   {tensor, fresh}: when fresh (the first term) the tensor is
//                  uninitialised and the op assigns every element, else it adds;
//                  this saves the zero fill and a read of every gradient element;
//   grad_add(v, g) adds a finished tensor; the first term is shared, not copied
//                  (add's backward passes its gradient on for free), and a later
//                  term copies it first (copy-on-write), so g is never modified.
// Like PyTorch, only leaves (inputs, params) keep their gradient after backward:
// a node's gradient is released once its backward has run, so a training step
// peaks at the activations plus the gradients still in flight, not all of them.
//
// Memory: only values that need a gradient go on the tape. Any other value
// (everything under NoGradGuard, inputs without requires_grad, frozen params,
// ops on such values) is held by its Vars alone, with no node and no closure,
// so each activation is freed when its last Var dies. An eval forward then
// peaks at its live set, not at the sum of all its activations.
#include <algorithm>
#include <cstdint>
#include <deque>
#include <memory>
#include <type_traits>
#include <utility>

#include "mssplace/autograd/param.hpp"
#include "mssplace/core/dispatch.hpp"
#include "mssplace/core/parallel.hpp"
#include "mssplace/core/rng.hpp"
#include "mssplace/core/tensor.hpp"

namespace mssplace {

enum class Mode { train, eval };

template <class T>
class Context;

/// Handle to a value recorded on a Context's tape. Cheap to copy.
template <class T = float>
class Var {
 public:
  using scalar_type = T;
  Var() = default;
  /// A value on the tape (node id of generation gen).
  Var(Context<T>* ctx, std::int32_t id, std::uint32_t gen) : ctx_(ctx), id_(id), gen_(gen) {}
  /// A value off the tape: it needs no gradient, so this handle owns it.
  Var(Context<T>* ctx, Tensor<T> held) : ctx_(ctx), held_(std::move(held)) {}

  bool defined() const { return ctx_ != nullptr; }
  Context<T>& context() const { return *ctx_; }
  /// Node id on the tape, or -1 for a value held off the tape.
  std::int32_t id() const { return id_; }
  std::uint32_t generation() const { return gen_; }
  bool on_tape() const { return id_ >= 0; }

  const Tensor<T>& value() const;
  const Shape& shape() const { return value().shape(); }
  index_t dim(int i) const { return value().dim(i); }
  /// Gradient after backward(): kept for leaves (inputs with requires_grad, params);
  /// undefined for values computed by ops (released once used) or that no gradient reached.
  const Tensor<T>& grad() const;
  bool requires_grad() const;
  /// The single value of a one-element tensor.
  T item() const {
    MSSPLACE_CHECK(value().numel() == 1, ShapeError, "Var::item: tensor has shape ", shape().str());
    return value()[0];
  }

 private:
  Context<T>* ctx_ = nullptr;
  std::int32_t id_ = -1;
  std::uint32_t gen_ = 0;
  Tensor<T> held_;  // the value when off the tape (shared storage, like torch)

  friend class Context<T>;
};

namespace detail {
template <class T>
struct BackwardBase {
  virtual ~BackwardBase() = default;
  virtual void run(Context<T>& ctx, const Tensor<T>& grad_out) = 0;
};
template <class T, class F>
struct Backward final : BackwardBase<T> {
  F f;
  explicit Backward(F fn) : f(std::move(fn)) {}
  void run(Context<T>& ctx, const Tensor<T>& grad_out) override { f(ctx, grad_out); }
};
template <class T>
struct Node {
  Tensor<T> value;
  Tensor<T> grad;
  bool requires_grad = false;
  bool leaf = false;         // input or param: keeps its gradient after backward
  bool grad_shared = false;  // grad's storage is another tensor's (grad_add): copy before adding
  const char* op = "input";
  std::unique_ptr<BackwardBase<T>> backward;
};
}  // namespace detail

/// Where an op writes a gradient term it computes in full (Context::grad_slot).
template <class T>
struct GradSlot {
  Tensor<T>* t = nullptr;  ///< null: the value needs no gradient
  bool fresh = false;      ///< first term: *t is uninitialised, assign every element; else add
  explicit operator bool() const { return t != nullptr; }
  Tensor<T>* operator->() const { return t; }
  Tensor<T>& operator*() const { return *t; }
};

template <class T = float>
class Context {
 public:
  using scalar_type = T;

  explicit Context(Mode mode = Mode::eval, std::uint64_t seed = 0) : mode_(mode), rng_(seed) {}
  Context(const Context&) = delete;
  Context& operator=(const Context&) = delete;

  Mode mode() const { return mode_; }
  void set_mode(Mode m) { mode_ = m; }
  bool training() const { return mode_ == Mode::train; }
  Rng& rng() { return rng_; }
  bool grad_enabled() const { return grad_enabled_; }
  void set_grad_enabled(bool on) { grad_enabled_ = on; }
  /// Whether layers run their taped (training-mode or differentiable) path; false only in eval
  /// without gradients, where inference-only fusions (BatchNorm folded into the conv) apply.
  bool keeps_tape() const { return training() || grad_enabled_; }

  /// A leaf value; requires_grad asks for its gradient after backward().
  Var<T> input(Tensor<T> value, bool requires_grad = false) {
    if (!(requires_grad && grad_enabled_)) return off_tape(std::move(value), "input");
    auto& n = push(std::move(value), "input");
    n.requires_grad = true;
    n.leaf = true;
    return last();
  }
  /// A leaf bound to a Param: gradients accumulate straight into p.grad.
  Var<T> param(Param<T>& p) {
    if (!(p.trainable && grad_enabled_)) return off_tape(p.value, "param");
    auto& n = push(p.value, "param");
    n.requires_grad = true;
    n.leaf = true;
    if (!p.grad.defined() || !(p.grad.shape() == p.value.shape())) p.grad = Tensor<T>(p.value.shape());
    n.grad = p.grad;  // shared storage
    return last();
  }

  /// Records an op's output. backward(ctx, grad_out) is called once during
  /// Context::backward if any input needs a gradient; it must add into
  /// grad_sink(input) for each input that returns non-null.
  template <class F>
  Var<T> record(const char* op, Tensor<T> value, std::initializer_list<Var<T>> inputs, F&& backward) {
    return record_any(op, std::move(value), inputs, std::forward<F>(backward));
  }
  /// Like record, for ops whose inputs are a run-time list (sum, concat, stack).
  template <class F>
  Var<T> record_n(const char* op, Tensor<T> value, const std::vector<Var<T>>& inputs, F&& backward) {
    return record_any(op, std::move(value), inputs, std::forward<F>(backward));
  }

  /// Gradient tensor of v to accumulate into (zero-filled if nothing reached v yet),
  /// or nullptr when v needs none.
  Tensor<T>* grad_sink(const Var<T>& v) {
    auto* n = grad_node(v);
    if (!n) return nullptr;
    if (!n->grad.defined()) n->grad = Tensor<T>(n->value.shape());
    own_grad(*n);
    return &n->grad;
  }
  /// Gradient tensor of v for a term the op writes in full: fresh (uninitialised, to
  /// assign) when it is the first term, else the accumulated gradient (to add into).
  GradSlot<T> grad_slot(const Var<T>& v) {
    auto* n = grad_node(v);
    if (!n) return {};
    if (!n->grad.defined()) {
      n->grad = Tensor<T>::empty(n->value.shape());
      return {&n->grad, true};
    }
    own_grad(*n);
    return {&n->grad, false};
  }
  /// Adds the finished term g to v's gradient. The first term is shared with g, so
  /// the caller must not modify g afterwards (a gradient passed on never is).
  void grad_add(const Var<T>& v, const Tensor<T>& g) {
    auto* n = grad_node(v);
    if (!n) return;
    check_shape("backward", "gradient term", g.shape(), n->value.shape());
    if (!n->grad.defined()) {
      n->grad = g;
      n->grad_shared = true;
      return;
    }
    own_grad(*n);
    T* d = n->grad.data();
    const T* s = g.data();
    const index_t count = g.numel();
    constexpr index_t chunk = 1 << 16;
    parallel_for_isa(0, (count + chunk - 1) / chunk, [&](index_t c) {
      for (index_t i = c * chunk, e = std::min(count, i + chunk); i < e; ++i) d[i] += s[i];
    });
  }

  /// Reverse pass from root. seed defaults to ones (d root / d root).
  void backward(const Var<T>& root, Tensor<T> seed = {}) {
    MSSPLACE_CHECK(root.on_tape() && node(root).requires_grad, Error,
                   "backward: the root does not depend on any value that requires a gradient "
                   "(was it computed under NoGrad, or from inputs without requires_grad?)");
    auto& r = node(root);
    if (!seed.defined()) seed = Tensor<T>::full(r.value.shape(), T(1));
    check_shape("backward", "seed gradient", seed.shape(), r.value.shape());
    if (!r.grad.defined()) r.grad = Tensor<T>(r.value.shape());
    r.grad.array() += seed.array();
    for (std::int32_t i = root.id(); i >= 0; --i) {
      auto& n = nodes_[static_cast<std::size_t>(i)];
      if (n.backward && n.grad.defined()) {
        n.backward->run(*this, n.grad);
        n.backward.reset();  // frees cached tensors early; a second backward needs a new forward
      }
      if (!n.leaf) {  // every consumer of n ran before it: n's gradient is spent
        n.grad = Tensor<T>();
        n.grad_shared = false;
      }
    }
  }

  /// Drops the whole tape (call between steps). Vars on the tape become
  /// invalid; values held off the tape stay readable.
  void clear() {
    nodes_.clear();
    ++generation_;
  }
  /// Number of nodes on the tape (values that need a gradient).
  std::size_t size() const { return nodes_.size(); }

  // -- access used by Var and ops ---------------------------------------
  const Tensor<T>& value(const Var<T>& v) { return v.on_tape() ? node(v).value : held(v); }
  bool requires_grad(const Var<T>& v) {
    if (v.on_tape()) return node(v).requires_grad;
    held(v);  // still checks that v belongs to this Context
    return false;
  }
  const Tensor<T>& grad(const Var<T>& v) {
    static const Tensor<T> none;  // off the tape: never a gradient
    if (v.on_tape()) return node(v).grad;
    held(v);
    return none;
  }

 private:
  detail::Node<T>& push(Tensor<T> value, const char* op) {
    MSSPLACE_CHECK(value.defined(), Error, op, ": recorded an undefined tensor");
    nodes_.emplace_back();
    auto& n = nodes_.back();
    n.value = std::move(value);
    n.op = op;
    return n;
  }
  template <class Inputs, class F>
  Var<T> record_any(const char* op, Tensor<T> value, const Inputs& inputs, F&& backward) {
    bool needs = false;
    if (grad_enabled_)
      for (const Var<T>& v : inputs) needs = needs || requires_grad(v);
    if (!needs) return off_tape(std::move(value), op);  // the closure (and what it captured) dies here
    auto& n = push(std::move(value), op);
    n.requires_grad = true;
    n.backward = std::make_unique<detail::Backward<T, std::decay_t<F>>>(std::forward<F>(backward));
    return last();
  }
  detail::Node<T>* grad_node(const Var<T>& v) {
    if (!v.on_tape()) return nullptr;
    auto& n = node(v);
    return n.requires_grad ? &n : nullptr;
  }
  static void own_grad(detail::Node<T>& n) {  // copy-on-write of a shared first term
    if (!n.grad_shared) return;
    n.grad = n.grad.clone();
    n.grad_shared = false;
  }
  Var<T> off_tape(Tensor<T> value, const char* op) {
    MSSPLACE_CHECK(value.defined(), Error, op, ": recorded an undefined tensor");
    return Var<T>(this, std::move(value));
  }
  const Tensor<T>& held(const Var<T>& v) const {
    MSSPLACE_CHECK(v.defined() && &v.context() == this, Error, "Var used with a different Context");
    return v.held_;
  }
  Var<T> last() { return Var<T>(this, static_cast<std::int32_t>(nodes_.size() - 1), generation_); }
  detail::Node<T>& node(const Var<T>& v) {
    MSSPLACE_CHECK(v.defined() && &v.context() == this, Error, "Var used with a different Context");
    MSSPLACE_CHECK(v.generation() == generation_ && v.id() >= 0 && static_cast<std::size_t>(v.id()) < nodes_.size(),
                   Error, "Var used after Context::clear()");
    return nodes_[static_cast<std::size_t>(v.id())];
  }

  std::deque<detail::Node<T>> nodes_;
  Mode mode_;
  Rng rng_;
  bool grad_enabled_ = true;
  std::uint32_t generation_ = 1;
};

template <class T>
const Tensor<T>& Var<T>::value() const {
  return ctx_->value(*this);
}
template <class T>
const Tensor<T>& Var<T>::grad() const {
  return ctx_->grad(*this);
}
template <class T>
bool Var<T>::requires_grad() const {
  return ctx_->requires_grad(*this);
}

/// Disables recording of backward for its scope (the miner's detached distances, eval).
template <class T>
class NoGradGuard {
 public:
  explicit NoGradGuard(Context<T>& ctx) : ctx_(ctx), prev_(ctx.grad_enabled()) { ctx.set_grad_enabled(false); }
  ~NoGradGuard() { ctx_.set_grad_enabled(prev_); }
  NoGradGuard(const NoGradGuard&) = delete;
  NoGradGuard& operator=(const NoGradGuard&) = delete;

 private:
  Context<T>& ctx_;
  bool prev_;
};

/// Sets the mode for a scope and restores it afterwards.
template <class T>
class ModeGuard {
 public:
  ModeGuard(Context<T>& ctx, Mode m) : ctx_(ctx), prev_(ctx.mode()) { ctx.set_mode(m); }
  ~ModeGuard() { ctx_.set_mode(prev_); }
  ModeGuard(const ModeGuard&) = delete;
  ModeGuard& operator=(const ModeGuard&) = delete;

 private:
  Context<T>& ctx_;
  Mode prev_;
};

}  // namespace mssplace
