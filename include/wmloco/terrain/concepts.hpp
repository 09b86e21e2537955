#pragma once
/// \file What sensors and simulators ask of a terrain: ray casts and height queries, and
/// optionally the box index behind them (sensors take faster paths through it). The terrain
/// module's world type satisfies all three; tests may use any small type that satisfies the
/// first two.

#include <concepts>

#include <wmloco/core/geometry.hpp>
#include <wmloco/terrain/index.hpp>

namespace wmloco::terrain {

/// `w.raycast(ray, t_max)`: the parameter t ∈ [0, t_max] of the first surface the ray hits, or
/// +infinity when it hits nothing within t_max.
template <class W, class S>
concept RayCastable = Scalar<S> && requires(const W& w, const core::Ray<S>& ray, S t_max) {
  { w.raycast(ray, t_max) } -> std::convertible_to<S>;
};

/// `w.height_at(x, y)`: the height (m) of the highest solid surface at (x, y).
template <class W, class S>
concept HeightQueryable = Scalar<S> && requires(const W& w, S x, S y) {
  { w.height_at(x, y) } -> std::convertible_to<S>;
};

/// `w.index()`: the `BoxIndex` over every solid of the world, for queries that gather boxes
/// (the depth camera renders box by box through it); `raycast` must agree with it.
template <class W, class S>
concept BoxIndexed = Scalar<S> && requires(const W& w) {
  { w.index() } -> std::same_as<const BoxIndex<S>&>;
};

}  // namespace wmloco::terrain
