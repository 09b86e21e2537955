#pragma once
/// \file Counter-based, splittable random numbers (Philox-4x32-10, Salmon et al. 2011).
///
/// A stream is a key derived from (seed, stream id); numbers are the Philox bijection of an
/// incrementing counter under that key. Every env gets `Rng(seed).split(env_index)`, so what an
/// env draws does not depend on how envs are spread over threads. The whole state is two 64-bit
/// words and a buffer index, so checkpoints save and restore it exactly.

#include <array>
#include <cmath>
#include <cstdint>
#include <numbers>
#include <type_traits>

#include <wmloco/core/check.hpp>
#include <wmloco/core/eigen.hpp>

namespace wmloco::core {

/// SplitMix64 finaliser: a bijective 64-bit mix, used to derive keys.
constexpr std::uint64_t mix64(std::uint64_t x) {
  x += 0x9E3779B97F4A7C15ull;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}

__extension__ using u128 = unsigned __int128;  // for the 64×64→128 multiply of below()

class Rng {
 public:
  /// What a checkpoint saves: the key, the next counter and the position in the output block.
  struct State {
    std::uint64_t key = 0;
    std::uint64_t counter = 0;
    std::uint32_t used = 4;  ///< outputs of the current block already consumed (4 = none left)
    std::array<std::uint32_t, 4> block{};
    std::uint32_t unused = 0;  ///< what would be padding: state files copy these bytes
    bool operator==(const State&) const = default;
  };
  static_assert(std::has_unique_object_representations_v<State>, "State must hold no padding");

  /// \param seed  experiment seed
  /// \param stream independent stream id (e.g. a purpose tag); distinct ids give distinct keys
  explicit Rng(std::uint64_t seed = 0, std::uint64_t stream = 0)
      : state_{mix64(mix64(seed) ^ mix64(stream + 0x632BE59BD9B4E019ull)), 0, 4, {}} {}

  /// An independent child stream (e.g. one per env); does not advance this generator.
  Rng split(std::uint64_t child) const {
    Rng r;
    r.state_.key = mix64(state_.key ^ mix64(child ^ 0xD1B54A32D192ED03ull));
    return r;
  }

  const State& state() const { return state_; }
  void set_state(const State& s) {
    WMLOCO_REQUIRE(s.used <= 4, "Rng state: used must be <= 4, got ", s.used);
    state_ = s;
  }

  /// The Philox-4x32-10 bijection of one 128-bit counter under a 64-bit key.
  static std::array<std::uint32_t, 4> philox(std::array<std::uint32_t, 4> c,
                                             std::array<std::uint32_t, 2> k) {
    for (int round = 0; round < 10; ++round) {
      std::uint32_t hi0, lo0, hi1, lo1;
      mulhilo(0xD2511F53u, c[0], hi0, lo0);
      mulhilo(0xCD9E8D57u, c[2], hi1, lo1);
      c = {hi1 ^ c[1] ^ k[0], lo1, hi0 ^ c[3] ^ k[1], lo0};
      k[0] += 0x9E3779B9u;
      k[1] += 0xBB67AE85u;
    }
    return c;
  }

  /// Advances past `outputs` 32-bit outputs as if they were drawn (a counter-based stream jumps
  /// there directly). Every `normal` uses 4 outputs, `uniform<float>` 1 and `uniform<double>` 2,
  /// so a rank of a data-parallel run skips the draws of the other ranks' envs.
  void skip(std::uint64_t outputs) {
    if (outputs == 0) return;
    // position of the next output: block `counter` (used == 4), else block counter − 1
    const std::uint64_t next =
        state_.used == 4 ? state_.counter * 4 : (state_.counter - 1) * 4 + state_.used;
    const std::uint64_t target = next + outputs;
    state_.counter = target / 4;
    state_.used = 4;
    if (target % 4 != 0) {
      refill();
      state_.used = static_cast<std::uint32_t>(target % 4);
    }
  }

  std::uint32_t next_u32() {
    if (state_.used == 4) refill();
    return state_.block[state_.used++];
  }
  std::uint64_t next_u64() {
    const std::uint64_t hi = next_u32();
    return (hi << 32) | next_u32();
  }

  /// Uniform in [0, 1).
  template <Scalar S = double>
  S uniform() {
    if constexpr (sizeof(S) <= 4) {
      return static_cast<S>(next_u32() >> 8) * static_cast<S>(0x1.0p-24);
    } else {
      return static_cast<S>(next_u64() >> 11) * static_cast<S>(0x1.0p-53);
    }
  }
  /// Uniform in [lo, hi).
  template <Scalar S>
  S uniform(S lo, S hi) {
    return lo + (hi - lo) * uniform<S>();
  }
  /// Standard normal (Box–Muller; one draw per call keeps the state simple to save).
  template <Scalar S = double>
  S normal() {
    const double u1 = 1.0 - uniform<double>();  // (0, 1]
    const double u2 = uniform<double>();
    return static_cast<S>(std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * std::numbers::pi * u2));
  }
  template <Scalar S>
  S normal(S mean, S stddev) {
    return mean + stddev * normal<S>();
  }
  /// Uniform integer in [0, n), n > 0 (Lemire's multiply-shift with rejection: unbiased).
  std::uint64_t below(std::uint64_t n) {
    WMLOCO_CHECK(n > 0, "below(n) needs n > 0");
    const std::uint64_t threshold = (0 - n) % n;
    while (true) {
      const std::uint64_t x = next_u64();
      const u128 m = static_cast<u128>(x) * n;
      if (static_cast<std::uint64_t>(m) >= threshold) return static_cast<std::uint64_t>(m >> 64);
    }
  }
  /// Fills a matrix with N(0, stddev²).
  template <class Derived>
  void fill_normal(Eigen::MatrixBase<Derived>& m, typename Derived::Scalar stddev = 1) {
    for (Index j = 0; j < m.cols(); ++j)
      for (Index i = 0; i < m.rows(); ++i) m(i, j) = stddev * normal<typename Derived::Scalar>();
  }
  /// Fills a matrix with U[lo, hi).
  template <class Derived>
  void fill_uniform(Eigen::MatrixBase<Derived>& m, typename Derived::Scalar lo,
                    typename Derived::Scalar hi) {
    for (Index j = 0; j < m.cols(); ++j)
      for (Index i = 0; i < m.rows(); ++i) m(i, j) = uniform(lo, hi);
  }

 private:
  static void mulhilo(std::uint32_t a, std::uint32_t b, std::uint32_t& hi, std::uint32_t& lo) {
    const std::uint64_t p = static_cast<std::uint64_t>(a) * b;
    hi = static_cast<std::uint32_t>(p >> 32);
    lo = static_cast<std::uint32_t>(p);
  }
  void refill() {
    state_.block = philox({static_cast<std::uint32_t>(state_.counter),
                           static_cast<std::uint32_t>(state_.counter >> 32), 0, 0},
                          {static_cast<std::uint32_t>(state_.key),
                           static_cast<std::uint32_t>(state_.key >> 32)});
    state_.used = 0;
    ++state_.counter;
  }

  State state_;
};

}  // namespace wmloco::core
