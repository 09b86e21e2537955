#pragma once
/// \file The activation choice of the MLPs and conv stages, on the tape and in place on plain
/// Eigen (inference), with the same formulas as autodiff/elementwise.hpp.

#include <string_view>

#include <wmloco/autodiff/elementwise.hpp>
#include <wmloco/core/eigen.hpp>

namespace wmloco::nn {

enum class Activation { none, elu, relu, silu, tanh };

/// Name as in configs and logs ("elu", "relu", "silu", "tanh", "none").
inline std::string_view name_of(Activation a) {
  switch (a) {
    case Activation::none: return "none";
    case Activation::elu: return "elu";
    case Activation::relu: return "relu";
    case Activation::silu: return "silu";
    case Activation::tanh: return "tanh";
  }
  return "?";
}

/// act(x) on the tape (ELU with alpha 1, PyTorch's default).
template <Scalar S>
autodiff::Var activate(autodiff::Tape<S>& t, Activation a, autodiff::Var x) {
  switch (a) {
    case Activation::none: return x;
    case Activation::elu: return autodiff::elu(t, x, S(1));
    case Activation::relu: return autodiff::relu(t, x);
    case Activation::silu: return autodiff::silu(t, x);
    case Activation::tanh: return autodiff::tanh(t, x);
  }
  return x;
}

/// x ← act(x) in place (inference).
template <class M>
void activate_inplace(Activation a, M&& x) {
  auto v = x.array();
  switch (a) {
    case Activation::none: break;
    case Activation::elu: v = (v > 0).select(v, v.exp() - 1); break;
    case Activation::relu: v = v.max(0); break;
    case Activation::silu: v = v * v.logistic(); break;
    case Activation::tanh: v = v.tanh(); break;
  }
}

}  // namespace wmloco::nn
