#include <catch2/catch.hpp>

#include <cmath>
#include <set>
#include <vector>

#include <wmloco/core/rng.hpp>

using wmloco::core::Rng;

TEST_CASE("Philox-4x32-10 matches the Random123 known-answer vectors", "[core][rng]") {
  // kat_vectors from Random123: philox4x32 10 rounds
  CHECK(Rng::philox({0, 0, 0, 0}, {0, 0}) ==
        std::array<std::uint32_t, 4>{0x6627e8d5u, 0xe169c58du, 0xbc57ac4cu, 0x9b00dbd8u});
  CHECK(Rng::philox({0xffffffffu, 0xffffffffu, 0xffffffffu, 0xffffffffu},
                    {0xffffffffu, 0xffffffffu}) ==
        std::array<std::uint32_t, 4>{0x408f276du, 0x41c83b0eu, 0xa20bc7c6u, 0x6d5451fdu});
  CHECK(Rng::philox({0x243f6a88u, 0x85a308d3u, 0x13198a2eu, 0x03707344u},
                    {0xa4093822u, 0x299f31d0u}) ==
        std::array<std::uint32_t, 4>{0xd16cfe09u, 0x94fdccebu, 0x5001e420u, 0x24126ea1u});
}

TEST_CASE("the same seed and stream reproduce the same numbers; others differ", "[core][rng]") {
  Rng a(42), b(42), c(43), d(42, 1);
  for (int i = 0; i < 100; ++i) {
    const auto x = a.next_u64();
    CHECK(x == b.next_u64());
    CHECK(x != c.next_u64());
    CHECK(x != d.next_u64());
  }
}

TEST_CASE("split streams are independent of the order they are used in", "[core][rng]") {
  const Rng root(7);
  Rng e0 = root.split(0), e1 = root.split(1);
  std::vector<double> first;
  for (int i = 0; i < 10; ++i) first.push_back(e1.uniform());
  Rng e1_again = root.split(1);
  for (int i = 0; i < 10; ++i) CHECK(e1_again.uniform() == first[static_cast<std::size_t>(i)]);
  CHECK(e0.next_u64() != root.split(1).next_u64());
}

TEST_CASE("the saved state resumes the exact sequence", "[core][rng]") {
  Rng a(5);
  for (int i = 0; i < 7; ++i) a.next_u32();  // mid-block
  const auto saved = a.state();
  std::vector<std::uint32_t> expect;
  for (int i = 0; i < 9; ++i) expect.push_back(a.next_u32());
  Rng b(999);
  b.set_state(saved);
  for (auto e : expect) CHECK(b.next_u32() == e);
  Rng::State bad = saved;
  bad.used = 5;
  CHECK_THROWS_AS(b.set_state(bad), wmloco::Error);
}

TEST_CASE("uniform and normal draws have the right moments", "[core][rng]") {
  Rng r(1);
  const int n = 200000;
  double su = 0, su2 = 0, sn = 0, sn2 = 0, sn4 = 0;
  float umin = 1, umax = 0;
  for (int i = 0; i < n; ++i) {
    const float u = r.uniform<float>();
    umin = std::min(umin, u);
    umax = std::max(umax, u);
    su += u;
    su2 += double(u) * u;
    const double z = r.normal();
    sn += z;
    sn2 += z * z;
    sn4 += z * z * z * z;
  }
  CHECK(umin >= 0.0f);
  CHECK(umax < 1.0f);
  CHECK(su / n == Approx(0.5).margin(0.005));
  CHECK(su2 / n - (su / n) * (su / n) == Approx(1.0 / 12).margin(0.002));
  CHECK(sn / n == Approx(0.0).margin(0.01));
  CHECK(sn2 / n == Approx(1.0).margin(0.01));
  CHECK(sn4 / n == Approx(3.0).margin(0.06));
}

TEST_CASE("below(n) covers [0, n) evenly", "[core][rng]") {
  Rng r(3);
  std::vector<int> counts(7, 0);
  for (int i = 0; i < 70000; ++i) ++counts[r.below(7)];
  for (int c : counts) CHECK(c == Approx(10000).margin(400));
}

TEST_CASE("skip(n) lands where n draws would, from any position in a block", "[core][rng]") {
  for (int start = 0; start < 6; ++start)
    for (std::uint64_t n : {0, 1, 2, 3, 4, 5, 7, 8, 13, 1000}) {
      Rng drawn(11, 2), skipped(11, 2);
      for (int i = 0; i < start; ++i) {
        drawn.next_u32();
        skipped.next_u32();
      }
      for (std::uint64_t i = 0; i < n; ++i) drawn.next_u32();
      skipped.skip(n);
      for (int i = 0; i < 9; ++i) CHECK(skipped.next_u32() == drawn.next_u32());
    }
  Rng a(3), b(3);  // a normal is 4 outputs: skipping 4·k is drawing k normals
  for (int i = 0; i < 5; ++i) a.normal<float>();
  b.skip(20);
  CHECK(a.normal<double>() == b.normal<double>());
}
