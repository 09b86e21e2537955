#pragma once
// A tiny terrain for the sensor tests: a few boxes, brute-force ray casts and height queries.
#include <limits>
#include <vector>

#include <wmloco/core/geometry.hpp>

namespace wmloco::test {

template <class S>
struct BoxWorld {
  std::vector<core::Aabb<S>> boxes;

  S raycast(const core::Ray<S>& ray, S t_max) const {
    S best = std::numeric_limits<S>::infinity();
    for (const auto& b : boxes)
      if (auto t = b.intersect(ray, S(0), t_max); t && *t < best) best = *t;
    return best;
  }
  S height_at(S x, S y) const {
    S best = -std::numeric_limits<S>::infinity();
    for (const auto& b : boxes)
      if (x >= b.lo.x() && x <= b.hi.x() && y >= b.lo.y() && y <= b.hi.y() && b.hi.z() > best)
        best = b.hi.z();
    return best;
  }
};

}  // namespace wmloco::test
