#pragma once
/// \file Eigen aliases used everywhere. Batched data is column-major features × batch: one
/// sample per column, so a layer is a GEMM `Y = W·X` and one sample is contiguous.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <concepts>
#include <cstdint>
#include <type_traits>

namespace wmloco {

/// Floating-point scalar of every templated module (`float` for training and inference,
/// `double` for gradient checks and physics tests).
template <class S>
concept Scalar = std::floating_point<S>;

using Index = Eigen::Index;

template <class S> using MatX = Eigen::Matrix<S, Eigen::Dynamic, Eigen::Dynamic>;
template <class S> using VecX = Eigen::Matrix<S, Eigen::Dynamic, 1>;
template <class S> using RowVecX = Eigen::Matrix<S, 1, Eigen::Dynamic>;
template <class S> using Vec2 = Eigen::Matrix<S, 2, 1>;
template <class S> using Vec3 = Eigen::Matrix<S, 3, 1>;
template <class S> using Vec4 = Eigen::Matrix<S, 4, 1>;
template <class S> using Mat3 = Eigen::Matrix<S, 3, 3>;
template <class S> using Quat = Eigen::Quaternion<S>;

template <class S> using MatRef = Eigen::Ref<MatX<S>>;
template <class S> using ConstMatRef = Eigen::Ref<const MatX<S>>;
template <class S> using VecRef = Eigen::Ref<VecX<S>>;
template <class S> using ConstVecRef = Eigen::Ref<const VecX<S>>;
/// The same Refs as parameters of function templates whose scalar is deduced from another
/// argument: they do not take part in deduction, so a MatX, a block or a Map binds to them.
template <class S> using MatArg = std::type_identity_t<Eigen::Ref<MatX<S>>>;
template <class S> using ConstMatArg = std::type_identity_t<Eigen::Ref<const MatX<S>>>;
template <class S> using MatMap = Eigen::Map<MatX<S>>;
template <class S> using ConstMatMap = Eigen::Map<const MatX<S>>;

}  // namespace wmloco
