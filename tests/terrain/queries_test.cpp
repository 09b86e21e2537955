#include <catch2/catch.hpp>
#include <cmath>
#include <limits>
#include <vector>

#include <wmloco/terrain/curriculum.hpp>
#include <wmloco/terrain/world.hpp>

using namespace wmloco;
using namespace wmloco::terrain;

namespace {

template <class S>
World<S> test_world(std::uint64_t seed) {
  return make_grid_world(WorldConfig<S>{}, Split::train, seed);
}

template <class S>
core::Aabb<S> box(S x0, S y0, S z0, S x1, S y1, S z1) {
  return {Vec3<S>(x0, y0, z0), Vec3<S>(x1, y1, z1)};
}

// random boxes in a 10 m square, overlapping and at random heights
template <class S>
std::vector<core::Aabb<S>> random_boxes(int n, core::Rng& rng) {
  std::vector<core::Aabb<S>> b;
  for (int i = 0; i < n; ++i) {
    const Vec3<S> lo(rng.uniform<S>(0, 10), rng.uniform<S>(0, 10), rng.uniform<S>(-1, 1));
    const Vec3<S> size(rng.uniform<S>(0.01, 2), rng.uniform<S>(0.01, 2), rng.uniform<S>(0.01, 1));
    b.push_back({lo, lo + size});
  }
  return b;
}

}  // namespace

TEST_CASE("ray cast matches analytic answers on a stair", "[terrain][index]") {
  using S = double;
  // ground [0, 4] × [0, 2] top 0, a step [2, 3] top 0.5
  const std::vector<core::Aabb<S>> boxes = {box<S>(0, 0, -0.2, 4, 2, 0),
                                            box<S>(2, 0, -0.2, 3, 2, 0.5)};
  const BoxIndex<S> idx(boxes, 0.3);
  const S inf = std::numeric_limits<S>::infinity();
  // straight down onto the ground and onto the step
  CHECK(idx.raycast({Vec3<S>(1, 1, 2), Vec3<S>(0, 0, -1)}, 10) == Approx(2.0));
  CHECK(idx.raycast({Vec3<S>(2.5, 1, 2), Vec3<S>(0, 0, -1)}, 10) == Approx(1.5));
  // horizontally into the riser face at x = 2
  CHECK(idx.raycast({Vec3<S>(0.5, 1, 0.25), Vec3<S>(1, 0, 0)}, 10) == Approx(1.5));
  // a non-unit direction: t is in its units
  CHECK(idx.raycast({Vec3<S>(0.5, 1, 0.25), Vec3<S>(2, 0, 0)}, 10) == Approx(0.75));
  // t_max cuts the ray short; pointing up or away hits nothing
  CHECK(idx.raycast({Vec3<S>(1, 1, 2), Vec3<S>(0, 0, -1)}, 1.5) == inf);
  CHECK(idx.raycast({Vec3<S>(1, 1, 2), Vec3<S>(0, 0, 1)}, 10) == inf);
  CHECK(idx.raycast({Vec3<S>(-1, 1, 2), Vec3<S>(-1, 0, 0)}, 10) == inf);
  // 45° down-forward from (0, 1, 1): meets the riser plane x = 2 at z = −1 < 0, so the ground
  // at t with 1 − t/√2 = 0 → t = √2
  const Vec3<S> d = Vec3<S>(1, 0, -1).normalized();
  CHECK(idx.raycast({Vec3<S>(0, 1, 1), d}, 10) == Approx(std::sqrt(2.0)));
  // starting inside a solid: t = 0
  CHECK(idx.raycast({Vec3<S>(2.5, 1, 0.2), d}, 10) == 0.0);
  // height, inside, signed distance
  CHECK(idx.height_at(2.5, 1) == 0.5);
  CHECK(idx.height_at(2.0, 1) == 0.5);  // closed boxes: the riser edge belongs to the step
  CHECK(idx.height_at(1.9, 1) == 0.0);
  CHECK(idx.height_at(5, 1) == -inf);
  CHECK(idx.inside(Vec3<S>(2.5, 1, 0.4)));
  CHECK_FALSE(idx.inside(Vec3<S>(1.5, 1, 0.1)));
  CHECK(idx.signed_distance(Vec3<S>(1.5, 1, 0.1)) == Approx(0.1));
  CHECK(idx.signed_distance(Vec3<S>(1.7, 1, 0.4)) == Approx(0.3));
  CHECK(idx.signed_distance(Vec3<S>(2.5, 1, 0.4)) == Approx(-0.1));
  CHECK(idx.signed_distance(Vec3<S>(3.3, 1, 0.6)) == Approx(std::hypot(0.3, 0.1)));
}

TEST_CASE("spatial index equals brute force on random rays and points", "[terrain][index]") {
  core::Rng rng(42);
  SECTION("random boxes, double") {
    using S = double;
    for (const double cell : {0.13, 0.5, 3.0}) {
      const auto boxes = random_boxes<S>(150, rng);
      const BoxIndex<S> idx(boxes, cell);
      for (int i = 0; i < 3000; ++i) {
        const Vec3<S> o(rng.uniform<S>(-2, 12), rng.uniform<S>(-2, 12), rng.uniform<S>(-2, 3));
        Vec3<S> d(rng.normal<S>(), rng.normal<S>(), rng.normal<S>());
        if (i % 5 == 0) d.x() = 0;  // axis-parallel components
        if (i % 7 == 0) d.y() = 0;
        const S inf = std::numeric_limits<S>::infinity();
        const S t_max = i % 11 == 0 ? inf : rng.uniform<S>(0.5, 20);
        const S a = idx.raycast({o, d}, t_max), b = brute_raycast(boxes, {o, d}, t_max);
        INFO("cell " << cell << " ray " << i);
        if (std::isinf(b)) CHECK(std::isinf(a));
        else CHECK(a == Approx(b).margin(1e-12));
        CHECK(idx.height_at(o.x(), o.y()) == brute_height_at(boxes, o.x(), o.y()));
        CHECK(idx.inside(o) == brute_inside(boxes, o));
        CHECK(idx.signed_distance(o) == Approx(brute_signed_distance(boxes, o)).margin(1e-12));
      }
    }
  }
  SECTION("the generated grid, float, depth-camera-like rays") {
    using S = float;
    const World<S> w = test_world<S>(3);
    for (int i = 0; i < 20000; ++i) {
      const Vec3<S> o(rng.uniform<S>(0, 80), rng.uniform<S>(0, 32), rng.uniform<S>(0.3f, 1.6f));
      const Vec3<S> d(rng.normal<S>(), rng.normal<S>(), -std::abs(rng.normal<S>()));
      const S a = w.raycast({o, d}, 2.5f), b = brute_raycast(w.boxes(), {o, d}, 2.5f);
      if (std::isinf(b)) CHECK(std::isinf(a));
      else CHECK(a == Approx(b).margin(1e-5));
      CHECK(w.height_at(o.x(), o.y()) == brute_height_at(w.boxes(), o.x(), o.y()));
    }
  }
}

TEMPLATE_TEST_CASE("heights of a point batch equal brute force, point by point", "[terrain][index]",
                   float, double) {
  using S = TestType;
  core::Rng rng(17);
  const World<S> w = test_world<S>(5);
  const auto boxes = random_boxes<S>(150, rng);
  const BoxIndex<S> random_index(boxes, S(0.5));
  const S nan = std::numeric_limits<S>::quiet_NaN();
  // clusters the size of a sole and of a height scan, and points spread over the whole world
  // (off it too), with counts that leave partial groups of eight
  for (const S spread : {S(0.1), S(1.5), S(100)}) {
    for (const int n : {1, 7, 8, 100, 187}) {
      MatX<S> pts(3, n);
      const S cx = rng.uniform<S>(0, 80), cy = rng.uniform<S>(0, 32);
      for (int i = 0; i < n; ++i)
        pts.col(i) << cx + spread * rng.uniform<S>(-1, 1), cy + spread * rng.uniform<S>(-1, 1),
            rng.uniform<S>(-1, 1);
      if (n > 2) pts(1, 2) = nan;  // reads −∞, like height_at
      std::vector<S> got(static_cast<std::size_t>(n), S(7));
      w.heights_at(pts, got.data());
      for (int i = 0; i < n; ++i) {
        INFO("spread " << spread << ", " << n << " points, point " << i);
        CHECK(got[std::size_t(i)] == brute_height_at(w.boxes(), pts(0, i), pts(1, i)));
      }
      // overlapping random boxes: the highest of several covering boxes wins
      pts.row(0) = pts.row(0) / S(8);
      pts.row(1) = (pts.row(1).array() - cy).matrix() / S(3) + RowVecX<S>::Constant(n, S(5));
      random_index.heights_at(pts.topRows(2), got.data());
      for (int i = 0; i < n; ++i) {
        INFO("random boxes, spread " << spread << ", " << n << " points, point " << i);
        CHECK(got[std::size_t(i)] == brute_height_at(boxes, pts(0, i), pts(1, i)));
      }
    }
  }
  MatX<S> none(2, 0);
  w.heights_at(none, nullptr);  // nothing to do, nothing read
}

TEST_CASE("a rectangle query visits each overlapping box exactly once", "[terrain][index]") {
  using S = double;
  core::Rng rng(8);
  const auto boxes = random_boxes<S>(150, rng);
  for (const double cell : {0.13, 0.5, 3.0}) {
    const BoxIndex<S> idx(boxes, cell);
    for (int i = 0; i < 200; ++i) {
      const S x0 = rng.uniform<S>(-3, 12), y0 = rng.uniform<S>(-3, 12);
      const S x1 = x0 + rng.uniform<S>(0, 6), y1 = y0 + rng.uniform<S>(0, 6);
      std::vector<int> visits(boxes.size(), 0), listed(boxes.size(), 0);
      idx.visit_rect_unique(x0, x1, y0, y1, [&](int id, const auto&) { ++visits[std::size_t(id)]; });
      idx.visit_rect_ids(x0, x1, y0, y1, [&](int id, const auto&) { listed[std::size_t(id)] = 1; });
      INFO("cell " << cell << " rect " << i);
      for (std::size_t k = 0; k < boxes.size(); ++k) {
        CHECK(visits[k] == listed[k]);
        // every box that overlaps the rectangle is among them
        const auto& b = boxes[k];
        if (b.lo.x() <= x1 && b.hi.x() >= x0 && b.lo.y() <= y1 && b.hi.y() >= y0)
          CHECK(visits[k] == 1);
      }
    }
  }
}

TEST_CASE("ray hits lie on the surface and nothing is crossed before", "[terrain][index]") {
  using S = double;
  const World<S> w = test_world<S>(8);
  core::Rng rng(5);
  int hits = 0;
  for (int i = 0; i < 2000; ++i) {
    const Vec3<S> o(rng.uniform<S>(0, 80), rng.uniform<S>(0, 32), rng.uniform<S>(0.5, 2));
    const Vec3<S> d = Vec3<S>(rng.normal<S>(), rng.normal<S>(), -1.5).normalized();
    const S t = w.raycast({o, d}, 5);
    if (w.inside(o)) {
      CHECK(t == 0.0);  // starting inside a solid (under the hard stairs' landing)
      continue;
    }
    if (std::isinf(t)) continue;
    ++hits;
    const Vec3<S> p = o + t * d;
    CHECK(std::abs(w.signed_distance(p)) < 1e-9);  // on a surface
    CHECK_FALSE(w.inside(o + 0.999 * t * d));         // free space just before
  }
  CHECK(hits > 1000);
}

TEST_CASE("flat-patch sampler returns only flat points", "[terrain][flat_patch]") {
  using S = double;
  const World<S> w = test_world<S>(1);
  core::Rng rng(3);
  FlatPatchConfig<S> cfg;
  cfg.radius = 0.25;
  for (const auto& t : w.tiles()) {
    std::vector<Vec3<S>> pts;
    sample_flat_patches(cfg, w, t.rect(), 20, pts, rng);
    REQUIRE(pts.size() == 20);
    for (const auto& p : pts) {
      CHECK(w.height_at(p.x(), p.y()) == p.z());
      // an independent dense check of the disc: all heights within the tolerance of the centre
      for (int k = 0; k < 200; ++k) {
        const S r = cfg.radius * std::sqrt(rng.uniform<S>()), a = rng.uniform<S>(0, 6.2832);
        const S h = brute_height_at(w.boxes(), p.x() + r * std::cos(a), p.y() + r * std::sin(a));
        CHECK(std::abs(h - p.z()) <= cfg.max_height_diff);
      }
    }
  }
  // a stair flight's tread is narrower than a 0.4 m patch: no flat patch exists there
  const Tile<S>& stairs = w.tile(9, 1);
  const auto& tr = stairs.zones.treads.front().rect;
  FlatPatchConfig<S> wide = cfg;
  wide.radius = 0.4;
  wide.max_attempts = 200;
  std::vector<Vec3<S>> none;
  CHECK_THROWS_WITH(sample_flat_patches(wide, w, tr, 1, none, rng),
                    Catch::Contains("no flat patch of radius 0.4"));
  CHECK(none.empty());
  CHECK_FALSE(is_flat_patch(wide, w, tr.center().x(), tr.center().y()));
  wide.radius = -1;
  CHECK_THROWS_WITH(sample_flat_patches(wide, w, tr, 1, none, rng),
                    Catch::Contains("FlatPatchConfig.radius must be >= 0, got -1"));
}

TEST_CASE("curriculum moves envs up, down, clamps and re-spreads", "[terrain][curriculum]") {
  using S = float;
  const CurriculumConfig<S> cfg;
  core::Rng rng(1);
  CurriculumState st = init_curriculum(cfg, 6, 4, rng);
  for (const int l : st.level) CHECK((l >= 0 && l <= cfg.max_init_level));
  CHECK(st.column == std::vector<int>{0, 1, 2, 3, 0, 1});
  st.level = {3, 3, 3, 0, 9, 5};
  const std::vector<int> ids = {0, 1, 2, 3, 4, 5};
  const std::vector<S> xy = {0.8f, 0.8f, 0.4f, 0.1f, 0.9f, 0.6f};
  const std::vector<S> yaw = {0.6f, 0.4f, 0.9f, 0.9f, 0.9f, 0.9f};
  const CurriculumStats s = update_curriculum<S>(cfg, st, ids, xy, yaw, rng);
  CHECK(st.level[0] == 4);  // both scores high: up
  CHECK(st.level[1] == 3);  // yaw too low, xy not low: stay
  CHECK(st.level[2] == 2);  // xy low: down
  CHECK(st.level[3] == 0);  // down from 0: clamped
  CHECK((st.level[4] >= 0 && st.level[4] < 10));  // finished the top level: re-spread
  CHECK(st.level[5] == 5);  // in between: stay
  CHECK(s.moved_up == 2);
  CHECK(s.moved_down == 2);
  CHECK(s.respread == 1);
  // thresholds are strict
  st.level = {3, 3, 3, 3, 3, 3};
  update_curriculum<S>(cfg, st, std::vector<int>{0, 1}, std::vector<S>{0.75f, 0.5f},
                       std::vector<S>{0.9f, 0.9f}, rng);
  CHECK(st.level[0] == 3);
  CHECK(st.level[1] == 3);
  // re-spread covers the levels
  std::vector<int> seen(10, 0);
  for (int i = 0; i < 500; ++i) {
    st.level[0] = 9;
    update_curriculum<S>(cfg, st, std::vector<int>{0}, std::vector<S>{1}, std::vector<S>{1}, rng);
    ++seen[std::size_t(st.level[0])];
  }
  for (const int n : seen) CHECK(n > 20);
  CHECK_THROWS_WITH(update_curriculum<S>(cfg, st, std::vector<int>{7}, std::vector<S>{1},
                                         std::vector<S>{1}, rng),
                    Catch::Contains("env id 7 outside [0, 6)"));
  CHECK_THROWS_WITH(update_curriculum<S>(cfg, st, std::vector<int>{0}, std::vector<S>{},
                                         std::vector<S>{1}, rng),
                    Catch::Contains("curriculum scores must match env_ids"));
  CurriculumConfig<S> bad;
  bad.down_xy = 0.9f;
  CHECK_THROWS_WITH(init_curriculum(bad, 2, 1, rng), Catch::Contains("down_xy must be <= up_xy"));
}

TEST_CASE("index rejects bad boxes and cell sizes", "[terrain][errors]") {
  using S = double;
  std::vector<core::Aabb<S>> boxes = {box<S>(0, 0, 0, 1, 1, 1)};
  CHECK_THROWS_WITH(BoxIndex<S>(boxes, 0), Catch::Contains("cell_size must be > 0, got 0"));
  boxes.push_back(box<S>(1, 0, 0, 0, 1, 1));
  CHECK_THROWS_WITH(BoxIndex<S>(boxes, 0.5), Catch::Contains("box 1 must be finite with lo <= hi"));
  const BoxIndex<S> empty(std::vector<core::Aabb<S>>{}, 0.5);
  CHECK(std::isinf(empty.raycast({Vec3<S>::Zero(), Vec3<S>(0, 0, -1)}, 3)));
  CHECK(empty.height_at(0, 0) == -std::numeric_limits<S>::infinity());
  // non-finite queries neither crash nor hang
  const BoxIndex<S> idx(std::vector<core::Aabb<S>>{box<S>(0, 0, 0, 1, 1, 1)}, 0.5);
  const S nan = std::numeric_limits<S>::quiet_NaN(), inf = std::numeric_limits<S>::infinity();
  CHECK(idx.height_at(nan, 0.5) == -inf);
  CHECK(idx.height_at(1e30, -1e30) == -inf);
  CHECK_FALSE(idx.inside(Vec3<S>(nan, 0.5, 0.5)));
  CHECK(std::isnan(idx.signed_distance(Vec3<S>(nan, 0, 0))));
  CHECK(idx.signed_distance(Vec3<S>(1e6, 0.5, 0.5)) == Approx(1e6 - 1));
  CHECK(idx.raycast({Vec3<S>(-1e30, 0.5, 0.5), Vec3<S>(1, 0, 0)}, inf) == Approx(1e30));
}
