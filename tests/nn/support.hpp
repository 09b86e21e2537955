#pragma once
// Test helpers of the nn module: central-difference checks over an arena's weights and inputs.
#include <span>
#include <vector>

#include <wmloco/autodiff/finite_diff.hpp>
#include <wmloco/nn/arena.hpp>

namespace wmloco::test {

namespace detail {
// routes the arena's accumulated gradient into the flat leaf that stands for its values; made
// before the layer's param nodes, so its backward runs after all of theirs
inline void bridge_backward(autodiff::Tape<double>& t, std::int32_t self) {
  auto& n = t.node(self);
  const autodiff::Var leaf{n.in[0]};
  t.grad(leaf).col(0) += ConstMatMap<double>(n.aux, n.aux_size, 1).col(0);
}
}  // namespace detail

/// check_gradients over every weight of `arena` (as one flat input) and the given inputs.
/// `build(tape, inputs)` sees only the non-weight inputs and returns a 1 × 1 loss.
template <class Build>
autodiff::GradCheck check_layer(nn::ParamArena<double>& arena, std::vector<MatX<double>> inputs,
                                Build&& build) {
  inputs.insert(inputs.begin(), MatX<double>(arena.values()));
  return autodiff::check_gradients(inputs, [&](autodiff::Tape<double>& t, auto v) {
    arena.values() = t.value(v[0]).col(0);
    arena.zero_grad();
    const auto bridge = t.push(&detail::bridge_backward, 1, 1, {v[0]});
    t.node(bridge).aux = arena.grads().data();
    t.node(bridge).aux_size = arena.size();
    t.value(bridge)(0, 0) = 0;
    return build(t, v.subspan(1));
  });
}

}  // namespace wmloco::test
