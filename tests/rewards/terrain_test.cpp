#include <catch2/catch.hpp>

#include <cstring>
#include <filesystem>

#include <wmloco/core/file.hpp>
#include <wmloco/core/state_file.hpp>
#include <wmloco/rewards/terms/terrain.hpp>

#include "rewards/make_inputs.hpp"
#include "support/bytes.hpp"

using namespace wmloco;
using namespace wmloco::rewards;
using test::eval;
using test::make_inputs;

namespace {

// ℓ = 0.3 m, v̄ = 0.5 m/s, Δt = 0.02 s: τ = 0.3 / (2·0.5·0.02) = 15, so 0.3·τ = 4.5 frames
struct TreadFixture {
  StepInputs<double> in = make_inputs(2);
  StairTreadSequence<double> tread;
  TreadFixture() {
    in.command.row(0).setConstant(0.5);
    tread.resize(2);
  }
  void set(Index region, double left, double right, Index env = 0) {
    in.tread_ratio.col(env).setZero();
    in.tread_ratio(2 * region, env) = left;
    in.tread_ratio(2 * region + 1, env) = right;
  }
  double step(Index env = 0) { return eval(tread, in)[env]; }
  const auto& st(Index env = 0) const { return tread.state[static_cast<std::size_t>(env)]; }
};

}  // namespace

TEST_CASE("tread window length is clip(l / (2 v dt), 5, 50)", "[rewards][tread]") {
  const StairTreadSequence<double> t;
  CHECK(t.window_length(0.3, 0.5, 0.02) == Approx(15.0));
  CHECK(t.window_length(0.3, 5.0, 0.02) == Approx(5.0));
  CHECK(t.window_length(0.3, 0.1, 0.02) == Approx(50.0));
  CHECK(t.window_length(0.3, 0.0, 0.02) == Approx(50.0));
  CHECK(t.window_length(0.3, -1.0, 0.02) == Approx(50.0));
}

TEST_CASE("tread: the window opens at c_min and k advances after 0.3 tau held frames",
          "[rewards][tread]") {
  TreadFixture f;
  f.set(0, 0.4, 0.0);
  CHECK(f.step() == 0.0);  // below c_min: no window
  CHECK_FALSE(f.st().open);
  f.set(0, 0.8, 0.0);
  for (int n = 1; n <= 4; ++n) {
    CHECK(f.step() == Approx(0.8));  // first region: either foot, full credit
    CHECK(f.st().k == 0);
    CHECK(f.st().open);
  }
  CHECK(f.step() == Approx(0.8));  // frame 5 ≥ 4.5: completed
  CHECK(f.st().k == 1);
  CHECK_FALSE(f.st().open);
  CHECK(f.step(1) == 0.0);  // the other env never touched a tread
  // the left foot still on R_1 earns nothing now that R_2 is current
  CHECK(f.step() == 0.0);
  // alternation requires the right foot on R_2
  f.set(1, 0.0, 0.9);
  CHECK(f.step() == Approx(0.9));
  CHECK(f.st().foot == 1);
}

TEST_CASE("tread: a wrong-foot landing earns 0.3 credit and the other foot is penalised",
          "[rewards][tread]") {
  TreadFixture f;
  f.set(0, 0.8, 0.0);
  for (int n = 0; n < 5; ++n) f.step();
  REQUIRE(f.st().k == 1);
  f.set(1, 0.8, 0.25);  // the left foot again, the right overlapping 25 %
  CHECK(f.step() == Approx(0.3 * 0.8 - 0.7 * (0.25 - 0.05)));
  CHECK(f.st().credit == Approx(0.3));
  f.set(1, 0.8, 0.04);  // within the 5 % tolerance
  CHECK(f.step() == Approx(0.3 * 0.8));
}

TEST_CASE("tread: a later region earns nothing before the current one is completed",
          "[rewards][tread]") {
  TreadFixture f;
  f.set(1, 1.0, 0.0);
  CHECK(f.step() == 0.0);
  f.set(2, 0.0, 1.0);
  CHECK(f.step() == 0.0);
  CHECK(f.st().k == 0);
  CHECK_FALSE(f.st().open);
}

TEST_CASE("tread: an expired window closes after tau frames and re-arms only after leaving",
          "[rewards][tread]") {
  TreadFixture f;
  f.set(0, 0.8, 0.0);
  CHECK(f.step() == Approx(0.8));
  // the left foot slips to 0.2 while the right parks at 0.6: contact is not held
  f.set(0, 0.2, 0.6);
  for (int n = 2; n <= 15; ++n) {
    CHECK(f.step() == Approx(0.2 - 0.7 * (0.6 - 0.05)));
    CHECK(f.st().open == (n < 15));
  }
  CHECK(f.st().k == 0);
  // the parked right foot cannot open a new window
  CHECK(f.step() == 0.0);
  CHECK_FALSE(f.st().open);
  f.set(0, 0.1, 0.1);  // both feet leave: re-armed
  CHECK(f.step() == 0.0);
  f.set(0, 0.0, 0.7);  // a fresh landing opens a new window
  CHECK(f.step() == Approx(0.7));
  CHECK(f.st().open);
  CHECK(f.st().foot == 1);
}

TEST_CASE("tread: a short window completes sooner, and contact must be consecutive",
          "[rewards][tread]") {
  TreadFixture f;
  f.in.command(0, 0) = 5.0;  // τ = 5, 0.3·τ = 1.5: two held frames
  f.set(0, 0.0, 0.9);
  f.step();
  CHECK(f.st().k == 0);
  f.set(0, 0.0, 0.3);  // contact broken: the count restarts
  f.step();
  f.set(0, 0.0, 0.9);
  f.step();
  CHECK(f.st().k == 0);
  f.step();
  CHECK(f.st().k == 1);
  CHECK(f.st().required == 0);
}

TEST_CASE("tread: the sequence ends at padding, and reset restarts it", "[rewards][tread]") {
  TreadFixture f;
  f.in.tread_depth(2, 0) = 0.0;  // env 0 has two treads
  f.set(0, 0.8, 0.0);
  for (int n = 0; n < 5; ++n) f.step();
  f.set(1, 0.0, 0.8);
  for (int n = 0; n < 5; ++n) f.step();
  REQUIRE(f.st().k == 2);
  f.set(2, 0.8, 0.0);
  CHECK(f.step() == 0.0);
  EnvMask mask = EnvMask::Constant(2, false);
  mask[0] = true;
  f.tread.reset(mask);
  CHECK(f.st().k == 0);
  f.set(0, 0.0, 0.6);
  CHECK(f.step() == Approx(0.6));  // first region again: either foot, full credit
}

TEST_CASE("stones: each top is consumed once, in any order, with plateau shaping",
          "[rewards][stones]") {
  auto in = make_inputs(2, 12, 3, 4);
  in.stone_lane.col(0) << 0, 1, -1, -2;  // left lane, right lane, untagged, padding
  in.stone_lane.col(1) = in.stone_lane.col(0);
  StoneTopContact<double> stones;
  stones.resize(2);
  // the untagged stone first (no ordering), both feet: the better foothold pays, once
  in.stone_ratio(4, 0) = 0.9;
  in.stone_plateau_ratio(4, 0) = 0.2;
  in.stone_ratio(5, 0) = 0.6;
  in.stone_plateau_ratio(5, 0) = 1.0;
  auto r = eval(stones, in);
  CHECK(r[0] == Approx(1.0));
  CHECK(r[1] == 0.0);
  CHECK(stones.is_consumed(0, 2));
  CHECK_FALSE(stones.is_consumed(1, 2));
  CHECK(eval(stones, in)[0] == 0.0);  // consumed
  in.stone_ratio.col(0).setZero();
  // the left foot on its own lane's stone, off-centre
  in.stone_ratio(0, 0) = 0.8;
  in.stone_plateau_ratio(0, 0) = 0.6;
  CHECK(eval(stones, in)[0] == Approx(0.5 + 0.5 * 0.6));
  // below c_min nothing is consumed
  in.stone_ratio.col(0).setZero();
  in.stone_ratio(3, 0) = 0.4;
  CHECK(eval(stones, in)[0] == 0.0);
  CHECK_FALSE(stones.is_consumed(0, 1));
  // padding never pays
  in.stone_ratio.col(0).setZero();
  in.stone_ratio(6, 0) = 1.0;
  CHECK(eval(stones, in)[0] == 0.0);
}

TEST_CASE("stones: a wrong-foot overlap is penalised and does not consume", "[rewards][stones]") {
  auto in = make_inputs(1, 12, 3, 2);
  in.stone_lane.col(0) << 0, 1;
  StoneTopContact<double> stones;
  stones.resize(1);
  in.stone_ratio(1, 0) = 0.7;  // the right foot on the left lane's stone
  CHECK(eval(stones, in)[0] == Approx(-0.1 * 0.7));
  CHECK_FALSE(stones.is_consumed(0, 0));
  in.stone_ratio(0, 0) = 0.9;  // now the left foot joins: it consumes, the right still pays
  in.stone_plateau_ratio(0, 0) = 1.0;
  CHECK(eval(stones, in)[0] == Approx(1.0 - 0.07));
  CHECK(stones.is_consumed(0, 0));
  EnvMask all = EnvMask::Constant(1, true);
  stones.reset(all);  // every valid top is active again
  CHECK_FALSE(stones.is_consumed(0, 0));
  CHECK(eval(stones, in)[0] == Approx(1.0 - 0.07));
}

TEST_CASE("stones: the stone count is fixed for a run", "[rewards][stones]") {
  auto in = make_inputs(1, 12, 3, 2);
  StoneTopContact<double> stones;
  stones.resize(1);
  eval(stones, in);
  const auto more = make_inputs(1, 12, 3, 3);
  CHECK_THROWS_WITH(eval(stones, more), Catch::Contains("stone count changed from 2 to 3"));
}

TEST_CASE("tread state saves and restores; a version-1 file (bool flags, padded) still loads",
          "[rewards][tread][state]") {
  const auto path = (std::filesystem::temp_directory_path() / "wmloco_tread_state.bin").string();
  StairTreadSequence<double> a, b;
  a.resize(2);
  b.resize(2);
  a.state[1] = {3, 1, 0, 1, 1, 0.5, 12.0, 4, 2};
  core::StateWriter w;
  a.state_fields(w);
  w.save(path);
  core::StateReader r(path);
  b.state_fields(r);
  r.finish();
  CHECK(std::memcmp(b.state.data(), a.state.data(), sizeof(a.state[0]) * 2) == 0);

  // version 1, by hand: per env {i64 k, bool open, bool armed, 2 pad, i32 required, i32 foot,
  // 4 pad, f64 credit, f64 tau, i32 elapsed, i32 held} = 48 bytes
  using test::put;
  std::string v1 = test::v1_state_file("state", 48, 2);
  for (int e = 0; e < 2; ++e) {
    put(v1, std::int64_t{e + 1});
    v1 += std::string{char(e), char(1 - e), '\x7f', '\x7f'};  // flags, then padding garbage
    put(v1, std::int32_t{e - 1});
    put(v1, std::int32_t{e});
    v1 += std::string(4, '\x55');
    put(v1, 0.25 * (e + 1));
    put(v1, 10.0 + e);
    put(v1, std::int32_t{7 + e});
    put(v1, std::int32_t{e});
  }
  core::write_file_atomic(path, v1);
  core::StateReader old(path);
  StairTreadSequence<double> c;
  c.resize(2);
  c.state_fields(old);
  old.finish();
  CHECK(c.state[1].k == 2);
  CHECK(c.state[1].open == 1);
  CHECK(c.state[1].armed == 0);
  CHECK(c.state[0].required == -1);
  CHECK(c.state[1].foot == 1);
  CHECK(c.state[1].credit == 0.5);
  CHECK(c.state[1].tau == 11.0);
  CHECK(c.state[1].elapsed == 8);
  CHECK(c.state[1].held == 1);

  // a state that would index outside the feet is refused, not used
  a.state[0].foot = 7;
  core::StateWriter bad;
  a.state_fields(bad);
  bad.save(path);
  core::StateReader rb(path);
  CHECK_THROWS_WITH(b.state_fields(rb), Catch::Contains("stair_tread_sequence: a saved env state "
                                                        "is invalid") &&
                                            Catch::Contains("foot 7"));
  std::filesystem::remove(path);
}
