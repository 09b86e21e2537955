#pragma once
/// \file A per-env history of the last F observation frames: the proprioception history p_t of
/// WM-LOCO (5 frames of joint positions, joint velocities, base angular velocity, projected
/// gravity, previous action), and, with F = latency + 1, a fixed sensor delay.
///
/// Layout: one column per env holding F frames of D values, **newest first**: rows
/// [f·D, (f+1)·D) of a column are the frame pushed f steps ago. The column is the flattened
/// history observation, so `data()` feeds an encoder (features × batch) without a copy. What a
/// frame contains (and its order) is the caller's vector.

#include <cstdint>
#include <span>
#include <vector>

#include <wmloco/core/check.hpp>
#include <wmloco/core/eigen.hpp>

namespace wmloco::sensors {

template <Scalar S>
class FrameHistory {
 public:
  /// \param frame_size D, values per frame (> 0)
  /// \param frames     F, frames kept per env (> 0; 5 for the paper's proprioception)
  /// \param envs       N (> 0)
  FrameHistory(Index frame_size, int frames, Index envs)
      : frame_size_(frame_size), frames_(frames) {
    WMLOCO_REQUIRE(frame_size > 0, "FrameHistory: frame_size must be > 0, got ", frame_size);
    WMLOCO_REQUIRE(frames > 0, "FrameHistory: frames must be > 0, got ", frames);
    WMLOCO_REQUIRE(envs > 0, "FrameHistory: envs must be > 0, got ", envs);
    data_.setZero(frame_size * frames, envs);
    primed_.assign(static_cast<std::size_t>(envs), 0);
  }

  Index frame_size() const { return frame_size_; }
  int frames() const { return frames_; }
  Index envs() const { return data_.cols(); }

  /// Pushes this step's frame of every env (`frame`: D × N). An env that was reset (nonzero
  /// `reset[e]`) or has never been pushed gets every one of its F frames set to this frame,
  /// so a fresh episode never sees the previous episode's (or zero) history. Otherwise the
  /// env's frames shift one older and the oldest is dropped. `reset` is empty or N long.
  void push(const ConstMatRef<S>& frame, std::span<const std::uint8_t> reset = {}) {
    push(frame, reset, 0, envs());
  }
  /// As `push`, for envs [begin, end) only (`frame` and `reset` still span all N envs): calls
  /// on disjoint ranges may run in parallel.
  void push(const ConstMatRef<S>& frame, std::span<const std::uint8_t> reset, Index begin,
            Index end) {
    WMLOCO_REQUIRE(0 <= begin && begin <= end && end <= envs(), "FrameHistory::push: envs [", begin,
                   ", ", end, ") outside [0, ", envs(), ")");
    WMLOCO_REQUIRE(frame.rows() == frame_size_ && frame.cols() == envs(),
                   "FrameHistory::push: frame must be ", frame_size_, " × ", envs(), ", got ",
                   frame.rows(), " × ", frame.cols());
    WMLOCO_REQUIRE(reset.empty() || static_cast<Index>(reset.size()) == envs(),
                   "FrameHistory::push: reset must be empty or ", envs(), " long, got ",
                   reset.size());
    const Index d = frame_size_;
    for (Index e = begin; e < end; ++e) {
      auto col = data_.col(e);
      auto& primed = primed_[static_cast<std::size_t>(e)];
      if (!primed || (!reset.empty() && reset[static_cast<std::size_t>(e)])) {
        for (int f = 0; f < frames_; ++f) col.segment(f * d, d) = frame.col(e);
        primed = 1;
      } else {
        // shift older: frame f ← frame f − 1, from the oldest down (regions overlap)
        for (int f = frames_ - 1; f > 0; --f) col.segment(f * d, d) = col.segment((f - 1) * d, d);
        col.head(d) = frame.col(e);
      }
    }
  }

  /// Forgets env e's history: its next push fills all its frames.
  void reset(Index e) {
    WMLOCO_REQUIRE(e >= 0 && e < envs(), "FrameHistory::reset: env ", e, " outside [0, ", envs(),
                   ")");
    primed_[static_cast<std::size_t>(e)] = 0;
  }

  /// The frames and the primed flags, for checkpoints (core/state_file.hpp).
  template <class Archive>
  void state_fields(Archive& a) {
    a.field("history/data", data_);
    a.field("history/primed", primed_);
  }

  /// (F·D) × N, newest frame first in each column.
  const MatX<S>& data() const { return data_; }
  /// The frames pushed `age` steps ago (0 = newest) of every env: a D × N view.
  auto frame(int age) const {
    WMLOCO_CHECK(age >= 0 && age < frames_, "frame age ", age, " outside [0, ", frames_, ")");
    return data_.middleRows(Index(age) * frame_size_, frame_size_);
  }
  /// The oldest frame of every env (age F − 1): with F = k + 1, a k-step delayed sensor.
  auto oldest() const { return frame(frames_ - 1); }

 private:
  Index frame_size_;
  int frames_;
  MatX<S> data_;
  std::vector<std::uint8_t> primed_;
};

}  // namespace wmloco::sensors
