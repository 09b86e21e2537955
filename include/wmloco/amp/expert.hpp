#pragma once
/// \file Expert transitions for the discriminator: AMP states of motion clips sampled as pairs
/// (s(τ), s(τ + dt)) at random times, linearly interpolated between frames so the clip's frame
/// rate need not equal the control rate.

#include <type_traits>
#include <vector>

#include <wmloco/amp/motion.hpp>
#include <wmloco/core/rng.hpp>

namespace wmloco::amp {

/// The AMP states of a set of clips, ready to sample.
struct MotionLibrary {
  std::vector<MatX<double>> states;  ///< per clip [state × F]
  std::vector<double> fps;
  Index state_size = 0;
};

inline MotionLibrary make_library(const std::vector<MotionClip>& clips) {
  WMLOCO_REQUIRE(!clips.empty(), "AMP motion library: no clips");
  MotionLibrary lib;
  for (const auto& c : clips) {
    lib.states.push_back(amp_states(c));
    lib.fps.push_back(c.fps);
    const Index n = lib.states.back().rows();
    WMLOCO_REQUIRE(lib.state_size == 0 || lib.state_size == n,
                   "AMP motion library: clips with different joint counts (", lib.state_size,
                   " vs ", n, " state features)");
    lib.state_size = n;
  }
  return lib;
}

/// Fills `pairs` [2·state × count] with (s(τ), s(τ + dt)): a uniformly chosen clip and time τ.
/// \param dt the control period (s); every clip must last longer than dt
template <class Pairs>
void sample_pairs(const MotionLibrary& lib, double dt, Pairs&& pairs, core::Rng& rng) {
  using S = typename std::decay_t<Pairs>::Scalar;
  const Index n = lib.state_size;
  WMLOCO_CHECK_SIZE(pairs.rows(), 2 * n, "AMP expert pairs rows");
  auto at = [&](std::size_t clip, double time, auto&& out) {
    const auto& s = lib.states[clip];
    const double f = time * lib.fps[clip];
    const Index i = std::min<Index>(static_cast<Index>(f), s.cols() - 2);
    const double w = f - double(i);
    out = ((1 - w) * s.col(i) + w * s.col(i + 1)).template cast<S>();
  };
  for (Index b = 0; b < pairs.cols(); ++b) {
    const auto clip = static_cast<std::size_t>(rng.below(lib.states.size()));
    const double duration = double(lib.states[clip].cols() - 1) / lib.fps[clip];
    WMLOCO_REQUIRE(duration > dt, "AMP motion clip ", clip, " lasts ", duration,
                   " s, not longer than the control period ", dt, " s");
    const double time = rng.uniform(0.0, duration - dt);
    at(clip, time, pairs.col(b).head(n));
    at(clip, time + dt, pairs.col(b).tail(n));
  }
}

}  // namespace wmloco::amp
