#pragma once
/// \file Random test matrices shared by the test files.

#include <wmloco/core/eigen.hpp>
#include <wmloco/core/rng.hpp>

namespace wmloco::test {

/// An r × c matrix of independent N(0, scale²) draws from `rng`.
inline MatX<double> normal_matrix(Index r, Index c, core::Rng& rng, double scale = 1) {
  MatX<double> m(r, c);
  rng.fill_normal(m, scale);
  return m;
}

}  // namespace wmloco::test
