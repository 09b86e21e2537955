#pragma once
/// \file The parameter arena: every weight of a model in one flat value vector and one flat
/// gradient vector, so the optimiser, gradient clipping and serialisation see a single buffer.
///
/// Layers register named tensors (`add`) and keep the returned `Param` handle (an offset and a
/// shape, independent of the scalar type). One arena serves one optimiser: the RSSM, the
/// actor-critic, the AMP discriminator (or a whole agent) each register their layers into the
/// arena of the optimiser that updates them. Tensors are column-major rows × cols.
///
/// \invariant the entries tile [0, size()) in registration order with no gap
/// \note registering a tensor may reallocate the buffers: register everything first, then take
/// maps and pointers (`value`, `grad`, `param`).

#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include <wmloco/autodiff/tape.hpp>
#include <wmloco/core/check.hpp>
#include <wmloco/core/eigen.hpp>

namespace wmloco::nn {

/// A handle to one tensor of an arena: where it lives and its shape.
struct Param {
  Index index = -1;  ///< entry number in the arena
  Index offset = 0;  ///< first scalar in the flat buffers
  Index rows = 0, cols = 0;
  Index size() const { return rows * cols; }
  bool valid() const { return index >= 0; }
};

template <Scalar S>
class ParamArena {
 public:
  /// One registered tensor.
  struct Entry {
    std::string name;  ///< unique, hierarchical by convention ("rssm.gru.w")
    Index rows = 0, cols = 0;
    Index offset = 0;
  };

  /// Registers a zero-initialised rows × cols tensor and returns its handle.
  /// Throws `wmloco::Error` on an empty or duplicate name or a non-positive shape.
  Param add(std::string name, Index rows, Index cols) {
    WMLOCO_REQUIRE(!name.empty(), "ParamArena::add: empty tensor name");
    WMLOCO_REQUIRE(rows > 0 && cols > 0, "ParamArena::add: tensor '", name, "' has shape ", rows,
                   "x", cols);
    WMLOCO_REQUIRE(!find(name).valid(), "ParamArena::add: tensor '", name, "' already exists");
    const Index offset = size();
    entries_.push_back({std::move(name), rows, cols, offset});
    values_.conservativeResize(offset + rows * cols);
    grads_.conservativeResize(offset + rows * cols);
    values_.tail(rows * cols).setZero();
    grads_.tail(rows * cols).setZero();
    return {static_cast<Index>(entries_.size() - 1), offset, rows, cols};
  }

  /// The handle of a tensor by name; invalid when absent.
  Param find(std::string_view name) const {
    for (std::size_t i = 0; i < entries_.size(); ++i)
      if (entries_[i].name == name) {
        const auto& e = entries_[i];
        return {static_cast<Index>(i), e.offset, e.rows, e.cols};
      }
    return {};
  }

  /// Total number of scalars.
  Index size() const { return values_.size(); }
  const std::vector<Entry>& entries() const { return entries_; }
  Param param(Index index) const {
    const auto& e = entries_.at(static_cast<std::size_t>(index));
    return {index, e.offset, e.rows, e.cols};
  }

  /// All values / gradients, flat [size()].
  VecX<S>& values() { return values_; }
  const VecX<S>& values() const { return values_; }
  VecX<S>& grads() { return grads_; }
  const VecX<S>& grads() const { return grads_; }

  MatMap<S> value(Param p) { return MatMap<S>(values_.data() + p.offset, p.rows, p.cols); }
  ConstMatMap<S> value(Param p) const {
    return ConstMatMap<S>(values_.data() + p.offset, p.rows, p.cols);
  }
  MatMap<S> grad(Param p) { return MatMap<S>(grads_.data() + p.offset, p.rows, p.cols); }
  ConstMatMap<S> grad(Param p) const {
    return ConstMatMap<S>(grads_.data() + p.offset, p.rows, p.cols);
  }

  /// Zeroes every gradient (between optimiser steps; the tape accumulates).
  void zero_grad() { grads_.setZero(); }

 private:
  std::vector<Entry> entries_;
  VecX<S> values_;
  VecX<S> grads_;
};

/// The tape node of a tensor: its value is the arena's storage and its gradient accumulates
/// into the arena's gradient buffer.
template <Scalar S>
autodiff::Var param(autodiff::Tape<S>& t, ParamArena<S>& arena, Param p) {
  WMLOCO_CHECK(p.valid() && p.offset + p.size() <= arena.size(), "param: stale handle ", p.index);
  return t.param(arena.values().data() + p.offset, arena.grads().data() + p.offset, p.rows,
                 p.cols);
}

}  // namespace wmloco::nn
