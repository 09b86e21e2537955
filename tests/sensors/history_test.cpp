#include <cstdint>
#include <vector>

#include <catch2/catch.hpp>

#include <wmloco/sensors/history.hpp>

using namespace wmloco;
using sensors::FrameHistory;

namespace {

// frame of step t for env e: every value is 100·e + t, with the row index as the fraction
MatX<double> frame_at(int t, Index d, Index n) {
  MatX<double> f(d, n);
  for (Index e = 0; e < n; ++e)
    for (Index i = 0; i < d; ++i) f(i, e) = 100.0 * double(e) + t + 0.01 * double(i);
  return f;
}

}  // namespace

TEST_CASE("history keeps the last frames newest first", "[sensors][history]") {
  FrameHistory<double> h(3, 5, 2);
  h.push(frame_at(0, 3, 2));
  // the first push fills every frame with the first observation
  for (int age = 0; age < 5; ++age) CHECK(h.frame(age) == frame_at(0, 3, 2));
  for (int t = 1; t <= 7; ++t) h.push(frame_at(t, 3, 2));
  for (int age = 0; age < 5; ++age) CHECK(h.frame(age) == frame_at(7 - age, 3, 2));
  CHECK(h.oldest() == frame_at(3, 3, 2));
  // the flattened column: rows [f·D, (f+1)·D) hold the frame f steps old
  CHECK(h.data().rows() == 15);
  CHECK(h.data()(0, 1) == 107.0);
  CHECK(h.data()(3, 1) == 106.0);
  CHECK(h.data()(14, 0) == Approx(3.02));
}

TEST_CASE("a reset env restarts from its first observation; the others keep going",
          "[sensors][history]") {
  FrameHistory<double> h(2, 5, 3);
  for (int t = 0; t < 6; ++t) h.push(frame_at(t, 2, 3));
  const std::vector<std::uint8_t> reset{0, 1, 0};
  h.push(frame_at(6, 2, 3), reset);
  for (int age = 0; age < 5; ++age) {
    CHECK(h.frame(age).col(1) == frame_at(6, 2, 3).col(1));
    CHECK(h.frame(age).col(0) == frame_at(6 - age, 2, 3).col(0));
    CHECK(h.frame(age).col(2) == frame_at(6 - age, 2, 3).col(2));
  }
  h.push(frame_at(7, 2, 3));
  CHECK(h.frame(0).col(1) == frame_at(7, 2, 3).col(1));
  for (int age = 1; age < 5; ++age) CHECK(h.frame(age).col(1) == frame_at(6, 2, 3).col(1));
  // reset(e) defers the fill to the next push
  h.reset(2);
  h.push(frame_at(8, 2, 3));
  for (int age = 0; age < 5; ++age) CHECK(h.frame(age).col(2) == frame_at(8, 2, 3).col(2));
  CHECK(h.frame(1).col(0) == frame_at(7, 2, 3).col(0));
}

TEST_CASE("a one-frame-delay line returns the previous step", "[sensors][history]") {
  FrameHistory<float> delay(4, 2, 1);  // latency 1 = 2 frames, read the oldest
  MatX<float> a = MatX<float>::Constant(4, 1, 1.f), b = MatX<float>::Constant(4, 1, 2.f);
  delay.push(a);
  CHECK(delay.oldest() == a);
  delay.push(b);
  CHECK(delay.oldest() == a);
  CHECK(delay.frame(0) == b);
}

TEST_CASE("history refuses bad shapes naming them", "[sensors][history]") {
  using Catch::Matchers::Contains;
  CHECK_THROWS_WITH(FrameHistory<double>(0, 5, 2), Contains("frame_size must be > 0, got 0"));
  CHECK_THROWS_WITH(FrameHistory<double>(3, 0, 2), Contains("frames must be > 0, got 0"));
  FrameHistory<double> h(3, 5, 2);
  CHECK_THROWS_WITH(h.push(MatX<double>::Zero(4, 2)), Contains("frame must be 3 × 2, got 4 × 2"));
  const std::vector<std::uint8_t> short_reset{1};
  CHECK_THROWS_AS(h.push(MatX<double>::Zero(3, 2), short_reset), Error);
  CHECK_THROWS_AS(h.reset(2), Error);
}
