#pragma once
/// \file What sensors and simulators ask of a terrain: ray casts and height queries. The
/// terrain module's world type satisfies both; tests may use any small type that does.

#include <concepts>

#include <wmloco/core/geometry.hpp>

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

}  // namespace wmloco::terrain
