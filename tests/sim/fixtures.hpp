#pragma once
// Shared test fixtures for the sim tests: the G1 model path and random configurations.
#include <string>

#include <wmloco/core/file.hpp>
#include <wmloco/core/rng.hpp>
#include <wmloco/sim/model.hpp>

namespace wmloco::sim::test {

inline std::string g1_path() { return core::data_file("models/unitree_g1/g1_12dof.xml"); }

/// A random configuration: base anywhere in a 1 m cube with a random orientation, hinges
/// uniform within their limits (or ±π).
inline VecX<double> random_q(const Model& m, core::Rng& rng) {
  VecX<double> q = m.q0;
  for (const auto& b : m.bodies) {
    if (b.joint == JointType::free) {
      for (int k = 0; k < 3; ++k) q[b.q_index + k] = rng.uniform(-0.5, 0.5);
      Vec4<double> quat;
      for (int k = 0; k < 4; ++k) quat[k] = rng.normal<double>();
      q.segment<4>(b.q_index + 3) = quat.normalized();
    } else if (b.joint == JointType::hinge) {
      const double lo = b.limited ? b.lower : -3.14, hi = b.limited ? b.upper : 3.14;
      q[b.q_index] = rng.uniform(lo, hi);
    }
  }
  return q;
}

inline VecX<double> random_vec(Index n, core::Rng& rng, double scale = 1) {
  VecX<double> v(n);
  for (Index i = 0; i < n; ++i) v[i] = scale * rng.normal<double>();
  return v;
}

}  // namespace wmloco::sim::test
