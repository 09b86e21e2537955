#pragma once
/// \file The reverse-mode tape: a flat, index-addressed arena of matrix-valued nodes.
///
/// Every node holds a column-major value (rows × cols; features × batch for batched data), a
/// gradient buffer of the same shape when it depends on something that requires a gradient, the
/// indices of up to three input nodes, a few op attributes, and a pointer to the op's backward
/// function. Ops are free functions (see ops.hpp and the files it includes) that compute their
/// value on push and register how to send gradients back to their inputs.
///
/// Memory comes from blocks that never move, so node pointers stay valid until `rewind`. A
/// training step does `auto m = tape.mark(); …build, backward…; tape.rewind(m);` and, once the
/// blocks have grown to the step's size, allocates nothing more.
///
/// Parameters are *views*: `tape.param(w, d_w)` makes a node whose value is the weight matrix
/// itself and whose gradient accumulates straight into `d_w`, so no copy is made either way.

#include <algorithm>
#include <array>
#include <cstdint>
#include <cstring>
#include <initializer_list>
#include <memory>
#include <new>
#include <span>
#include <vector>

#include <wmloco/core/check.hpp>
#include <wmloco/core/eigen.hpp>

namespace wmloco::autodiff {

/// A handle to a tape node (its index). Cheap to copy; meaningful only for the tape that made it
/// and only until that tape rewinds past it.
struct Var {
  std::int32_t id = -1;
  bool valid() const { return id >= 0; }
};

template <Scalar S>
class Tape;

/// Sends the gradient of node `self` to its inputs. Called once per node, in reverse order,
/// only for nodes that require a gradient.
template <Scalar S>
using BackwardFn = void (*)(Tape<S>& tape, std::int32_t self);

/// What an op stores about one node.
template <Scalar S>
struct Node {
  BackwardFn<S> backward = nullptr;  ///< null for leaves
  S* value = nullptr;                ///< rows × cols, column-major
  S* grad = nullptr;                 ///< same shape; null when no input requires a gradient
  Index rows = 0, cols = 0;
  std::array<std::int32_t, 3> in{-1, -1, -1};  ///< input nodes (-1: unused)
  std::array<S, 4> attr{};                     ///< op scalars (e.g. a clamp bound)
  std::array<Index, 8> iattr{};                ///< op integers (e.g. slice offset, conv shape)
  S* aux = nullptr;                            ///< op-saved buffer (e.g. LayerNorm statistics)
  Index aux_size = 0;
  /// every input id, in order, for nodes made by `push_n` (any count); null otherwise
  const std::int32_t* in_list = nullptr;
  std::int32_t in_count = 0;  ///< number of inputs (≤ 3 unless made by `push_n`)
  bool external_grad = false;  ///< a parameter: `grad` is the caller's matrix

  /// The id of input k (k < in_count), whichever way the node was made.
  std::int32_t input(std::int32_t k) const {
    return in_list != nullptr ? in_list[k] : in[static_cast<std::size_t>(k)];
  }
};

template <Scalar S>
class Tape {
 public:
  using value_type = S;  ///< the scalar type, for generic code given a tape

  /// Where the tape stood; `rewind` returns to it, dropping every node made after.
  struct Mark {
    std::size_t nodes = 0;
    std::size_t block = 0;
    Index offset = 0;
  };

  /// \param block_scalars size of one arena block; requests larger than it get their own block
  explicit Tape(Index block_scalars = Index(1) << 22) : block_scalars_(block_scalars) {
    WMLOCO_REQUIRE(block_scalars > 0, "Tape: block_scalars must be > 0, got ", block_scalars);
    nodes_.reserve(1024);
  }
  Tape(const Tape&) = delete;
  Tape& operator=(const Tape&) = delete;
  Tape(Tape&&) = default;
  Tape& operator=(Tape&&) = default;

  Mark mark() const { return {nodes_.size(), block_, offset_}; }
  void rewind(const Mark& m) {
    WMLOCO_CHECK(m.nodes <= nodes_.size(), "rewind to a mark made after the current position");
    nodes_.resize(m.nodes);
    block_ = m.block;
    offset_ = m.offset;
  }
  /// Drops every node; keeps the memory.
  void clear() { rewind(Mark{}); }

  /// Gradient tracking for op nodes pushed from now on (default on). Off is PyTorch's
  /// `no_grad`: ops get no gradient buffer even over parameters or inputs, so a forward-only
  /// pass (old log-probabilities, targets) neither allocates nor zeroes gradients.
  void set_grad_enabled(bool enabled) { grad_enabled_ = enabled; }
  bool grad_enabled() const { return grad_enabled_; }

  std::size_t size() const { return nodes_.size(); }
  /// Scalars held by the arena's blocks (memory in use at the high-water mark).
  Index capacity_scalars() const {
    Index n = 0;
    for (const auto& b : blocks_) n += b.capacity;
    return n;
  }

  // ---- leaves ------------------------------------------------------------------------------

  /// A value that needs no gradient, copied into the arena.
  Var constant(ConstMatRef<S> value) { return leaf(value, false); }
  /// A value whose gradient `grad(v)` is wanted (e.g. for a finite-difference check).
  Var input(ConstMatRef<S> value) { return leaf(value, true); }
  /// A read-only view of caller memory that needs no gradient (no copy). The matrix must outlive
  /// the node; ops never write the values of their inputs.
  Var view(const MatX<S>& value) {
    const Var v = make(nullptr, value.rows(), value.cols(), {}, false, false);
    nodes_[idx(v)].value = const_cast<S*>(value.data());
    return v;
  }
  /// A read-only view of `rows × cols` column-major scalars at `data` (no copy, no gradient).
  Var view(const S* data, Index rows, Index cols) {
    const Var v = make(nullptr, rows, cols, {}, false, false);
    nodes_[idx(v)].value = const_cast<S*>(data);
    return v;
  }
  /// A node that *shares* the storage of a contiguous part of `x`: its value and gradient are
  /// `rows × cols` scalars starting `offset` scalars into x's. Gradients sent to it land in x's
  /// gradient directly, so it needs no backward function (free reshapes and column slices).
  Var alias(Var x, Index offset, Index rows, Index cols) {
    const Node<S>& src = node(x);
    WMLOCO_CHECK(offset >= 0 && offset + rows * cols <= src.rows * src.cols, "alias: ", rows, "x",
                 cols, " at offset ", offset, " does not fit in a ", src.rows, "x", src.cols,
                 " node");
    const Var v = make(nullptr, rows, cols, {}, false, false);
    Node<S>& n = nodes_[idx(v)];
    const Node<S>& from = nodes_[idx(x)];
    n.value = from.value + offset;
    n.grad = from.grad != nullptr ? from.grad + offset : nullptr;
    n.external_grad = from.external_grad;
    return v;
  }
  /// A parameter: the node's value *is* `value` and its gradient accumulates into `grad`.
  Var param(MatX<S>& value, MatX<S>& grad) {
    WMLOCO_CHECK(value.rows() == grad.rows() && value.cols() == grad.cols(),
                 "param: gradient ", grad.rows(), "x", grad.cols(), " for a ", value.rows(), "x",
                 value.cols(), " value");
    const Var v = make(nullptr, value.rows(), value.cols(), {}, false, false);
    nodes_[idx(v)].value = value.data();
    nodes_[idx(v)].grad = grad.data();
    nodes_[idx(v)].external_grad = true;
    return v;
  }
  /// A parameter in caller-owned flat storage (e.g. one tensor of a parameter arena):
  /// `value` and `grad` each point at rows × cols column-major scalars.
  Var param(S* value, S* grad, Index rows, Index cols) {
    const Var v = make(nullptr, rows, cols, {}, false, false);
    nodes_[idx(v)].value = value;
    nodes_[idx(v)].grad = grad;
    nodes_[idx(v)].external_grad = true;
    return v;
  }
  /// A parameter stored as a vector (a bias), seen as a column.
  Var param(VecX<S>& value, VecX<S>& grad) {
    WMLOCO_CHECK_SIZE(grad.size(), value.size(), "param: bias gradient size");
    const Var v = make(nullptr, value.size(), 1, {}, false, false);
    nodes_[idx(v)].value = value.data();
    nodes_[idx(v)].grad = grad.data();
    nodes_[idx(v)].external_grad = true;
    return v;
  }

  // ---- op interface ------------------------------------------------------------------------

  /// Pushes an op node of shape rows × cols over `inputs`. Its value is uninitialised (the op
  /// writes it right after); its gradient is allocated and zeroed iff an input requires one.
  Var push(BackwardFn<S> backward, Index rows, Index cols,
           std::initializer_list<Var> inputs) {
    bool needs_grad = false;
    for (Var in : inputs) needs_grad = needs_grad || requires_grad(in);
    return make(backward, rows, cols, inputs, true, needs_grad && grad_enabled_);
  }
  /// As `push`, over any number of inputs (e.g. a concatenation of many parts). All ids are kept
  /// in the node's `in_list` (read them with `Node::input(k)`); the first three also in `in`.
  Var push_n(BackwardFn<S> backward, Index rows, Index cols, std::span<const Var> inputs) {
    bool needs_grad = false;
    for (Var in : inputs) needs_grad = needs_grad || requires_grad(in);
    std::int32_t* ids = alloc_ids(static_cast<Index>(inputs.size()));
    for (std::size_t k = 0; k < inputs.size(); ++k) {
      WMLOCO_CHECK(inputs[k].id >= 0 && static_cast<std::size_t>(inputs[k].id) < nodes_.size(),
                   "op input is not a live node of this tape: ", inputs[k].id);
      ids[k] = inputs[k].id;
    }
    const std::size_t first = std::min<std::size_t>(inputs.size(), 3);
    const Var v =
        make(backward, rows, cols, std::initializer_list<Var>{}, true, needs_grad && grad_enabled_);
    Node<S>& n = nodes_[idx(v)];
    for (std::size_t k = 0; k < first; ++k) n.in[k] = ids[k];
    n.in_list = ids;
    n.in_count = static_cast<std::int32_t>(inputs.size());
    return v;
  }
  /// Scratch that lives until the tape rewinds past the current position, 64-byte aligned.
  S* alloc(Index n) { return allocate(n); }

  Node<S>& node(Var v) { return nodes_[idx(v)]; }
  const Node<S>& node(Var v) const { return nodes_[idx(v)]; }
  Node<S>& node(std::int32_t id) { return nodes_[static_cast<std::size_t>(id)]; }

  Index rows(Var v) const { return node(v).rows; }
  Index cols(Var v) const { return node(v).cols; }
  bool requires_grad(Var v) const { return node(v).grad != nullptr; }

  MatMap<S> value(Var v) {
    auto& n = node(v);
    return MatMap<S>(n.value, n.rows, n.cols);
  }
  ConstMatMap<S> value(Var v) const {
    const auto& n = node(v);
    return ConstMatMap<S>(n.value, n.rows, n.cols);
  }
  /// ∂(backward root)/∂v; only for nodes that require a gradient.
  MatMap<S> grad(Var v) {
    auto& n = node(v);
    WMLOCO_CHECK(n.grad != nullptr, "grad of node ", v.id, " which requires no gradient");
    return MatMap<S>(n.grad, n.rows, n.cols);
  }
  /// The value of a 1 × 1 node.
  S scalar(Var v) const {
    WMLOCO_CHECK(rows(v) == 1 && cols(v) == 1, "scalar() of a ", rows(v), "x", cols(v), " node");
    return node(v).value[0];
  }

  // ---- the backward sweep ------------------------------------------------------------------

  /// Back-propagates from a 1 × 1 root with seed 1. Gradients accumulate: parameters' gradient
  /// matrices must be zeroed by the caller between steps (the optimiser does it).
  void backward(Var root) {
    WMLOCO_CHECK(rows(root) == 1 && cols(root) == 1, "backward() needs a 1x1 root, got ",
                 rows(root), "x", cols(root));
    WMLOCO_CHECK(requires_grad(root), "backward from a node that depends on no parameter");
    node(root).grad[0] += S(1);  // the seed, without a heap-allocated 1x1 matrix
    sweep(root);
  }
  /// Back-propagates from any node with a given seed (a vector–Jacobian product).
  void backward(Var root, ConstMatRef<S> seed) {
    WMLOCO_CHECK(requires_grad(root), "backward from a node that depends on no parameter");
    WMLOCO_CHECK_SIZE(seed.rows(), rows(root), "backward seed rows");
    WMLOCO_CHECK_SIZE(seed.cols(), cols(root), "backward seed cols");
    grad(root) += seed;
    sweep(root);
  }
  /// Zeroes the gradients of every op node and input leaf (not of parameters, which the caller
  /// owns), so a second backward on the same graph starts clean.
  void zero_grad() {
    for (auto& n : nodes_)
      if (n.grad != nullptr && !n.external_grad) std::fill_n(n.grad, n.rows * n.cols, S(0));
  }

 private:
  struct Block {
    struct Free {
      void operator()(S* p) const { ::operator delete[](p, std::align_val_t(64)); }
    };
    std::unique_ptr<S[], Free> data;
    Index capacity = 0;
  };

  static std::size_t idx(Var v) { return static_cast<std::size_t>(v.id); }

  // reverse order is a topological order: every op node comes after its inputs
  void sweep(Var root) {
    for (std::int32_t i = root.id; i >= 0; --i) {
      const auto& n = nodes_[static_cast<std::size_t>(i)];
      if (n.backward != nullptr && n.grad != nullptr) n.backward(*this, i);
    }
  }

  Var leaf(ConstMatRef<S> value, bool needs_grad) {
    const Var v = make(nullptr, value.rows(), value.cols(), {}, true, needs_grad);
    value_map(v) = value;
    return v;
  }
  MatMap<S> value_map(Var v) { return value(v); }

  Var make(BackwardFn<S> backward, Index rows, Index cols,
           std::initializer_list<Var> inputs, bool alloc_value, bool needs_grad) {
    WMLOCO_CHECK(inputs.size() <= 3, "a node has at most 3 inputs, got ", inputs.size());
    Node<S> n;
    n.backward = backward;
    n.rows = rows;
    n.cols = cols;
    std::size_t k = 0;
    for (Var in : inputs) {
      WMLOCO_CHECK(in.id >= 0 && static_cast<std::size_t>(in.id) < nodes_.size(),
                   "op input is not a live node of this tape: ", in.id);
      n.in[k++] = in.id;
    }
    n.in_count = static_cast<std::int32_t>(inputs.size());
    const Index count = rows * cols;
    if (alloc_value) n.value = allocate(count);
    if (needs_grad) {
      n.grad = allocate(count);
      std::fill_n(n.grad, count, S(0));
    }
    nodes_.push_back(n);
    return Var{static_cast<std::int32_t>(nodes_.size() - 1)};
  }

  // arena storage for node ids: whole scalars, with the int32 objects created in place
  std::int32_t* alloc_ids(Index n) {
    static_assert(sizeof(S) >= sizeof(std::int32_t));
    auto* ids = reinterpret_cast<std::int32_t*>(allocate(n));
    for (Index k = 0; k < n; ++k) ::new (static_cast<void*>(ids + k)) std::int32_t(-1);
    return ids;
  }

  S* allocate(Index n) {
    const Index padded = (std::max<Index>(n, 1) + 15) / 16 * 16;  // keeps 64-byte alignment
    while (true) {
      if (block_ < blocks_.size()) {
        Block& b = blocks_[block_];
        if (offset_ + padded <= b.capacity) {
          S* p = b.data.get() + offset_;
          offset_ += padded;
          return p;
        }
        if (offset_ == 0) {  // a fresh block too small for this request: replace it
          b = new_block(std::max(padded, block_scalars_));
          continue;
        }
        ++block_;
        offset_ = 0;
        continue;
      }
      blocks_.push_back(new_block(std::max(padded, block_scalars_)));
      offset_ = 0;
    }
  }
  static Block new_block(Index capacity) {
    Block b;
    b.data.reset(static_cast<S*>(::operator new[](static_cast<std::size_t>(capacity) * sizeof(S),
                                                  std::align_val_t(64))));
    b.capacity = capacity;
    return b;
  }

  Index block_scalars_;
  std::vector<Node<S>> nodes_;
  std::vector<Block> blocks_;
  std::size_t block_ = 0;
  Index offset_ = 0;
  bool grad_enabled_ = true;
};

}  // namespace wmloco::autodiff
