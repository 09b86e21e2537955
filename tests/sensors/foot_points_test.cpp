#include <cmath>
#include <numbers>
#include <vector>

#include <catch2/catch.hpp>

#include <wmloco/core/rng.hpp>
#include <wmloco/sensors/foot_points.hpp>
#include <wmloco/sensors/foot_zones.hpp>

using namespace wmloco;
using sensors::FootPoints;
using sensors::FootZoneCounts;
using Pose = core::Pose<double>;
using Rect = core::Rect<double>;

namespace {

MatX<double> world_points(const FootPoints<double>& grid, const std::vector<Pose>& feet,
                          int threads = 1) {
  core::ThreadPool pool(threads);
  MatX<double> out(3, grid.points_per_foot() * Index(feet.size()));
  sensors::foot_points_world(grid, std::span<const Pose>(feet), out, pool);
  return out;
}

// a foot resting flat: the sole bottom (z = −0.035 in the foot frame) on a surface at height z
Pose flat_foot(double x, double y, double z, double yaw = 0) {
  return {{x, y, z + 0.035}, core::quat_from_rpy(0.0, 0.0, yaw)};
}

}  // namespace

TEST_CASE("the default grid fills the G1 sole box at cell centres", "[sensors][foot]") {
  const FootPoints<double> grid;
  REQUIRE(grid.points_per_foot() == 100);
  const auto& p = grid.local();
  // box bounding the four r = 5 mm contact spheres in x and y, their vertical extent in z
  CHECK(grid.config().sole_lo.isApprox(Vec3<double>(-0.055, -0.035, -0.035)));
  CHECK(grid.config().sole_hi.isApprox(Vec3<double>(0.125, 0.035, -0.025)));
  // point ix + 10·(iy + 5·iz): first is half a cell in from the min corner, last from the max
  CHECK(p.col(0).isApprox(Vec3<double>(-0.055 + 0.009, -0.035 + 0.007, -0.0325)));
  CHECK(p.col(99).isApprox(Vec3<double>(0.125 - 0.009, 0.035 - 0.007, -0.0275)));
  CHECK(p(0, 3) == Approx(-0.055 + 3.5 * 0.018));
  CHECK(p(1, 10) == Approx(-0.035 + 1.5 * 0.014));
  CHECK(p(2, 50) == Approx(-0.0275));
  // the grid is symmetric about the sole centre
  CHECK(p.rowwise().mean().isApprox(Vec3<double>(0.035, 0, -0.03)));
  using Catch::Matchers::Contains;
  sensors::FootPointsConfig<double> c;
  c.ny = 0;
  CHECK_THROWS_WITH(FootPoints<double>(c), Contains("FootPointsConfig.ny must be > 0, got 0"));
  c.ny = 5;
  c.sole_lo.x() = 1;
  CHECK_THROWS_WITH(FootPoints<double>(c), Contains("sole_lo must be <= sole_hi"));
}

TEST_CASE("foot points move rigidly with the foot pose; velocities are ω × r + v",
          "[sensors][foot]") {
  const FootPoints<double> grid;
  const Pose yawed{{1, 2, 3}, core::quat_from_rpy(0.0, 0.0, std::numbers::pi / 2)};
  const std::vector<Pose> feet{Pose{}, yawed};
  const auto w = world_points(grid, feet, 2);
  for (Index i = 0; i < 100; ++i) {
    const Vec3<double> l = grid.local().col(i);
    CHECK(w.col(i).isApprox(l));
    // yaw +90°: (x, y, z) → (−y, x, z)
    CHECK((w.col(100 + i) - Vec3<double>(1 - l.y(), 2 + l.x(), 3 + l.z())).norm() < 1e-12);
  }
  // velocities against a finite difference of positions under the rigid motion
  core::Rng rng(3);
  const Pose foot{{0.3, -0.1, 0.2}, core::quat_from_rpy(0.2, -0.3, 1.1)};
  const Vec3<double> v(0.5, -0.2, 0.1), omega(1.5, -0.7, 2.0);
  const double dt = 1e-6;
  const Pose later{
      foot.position + v * dt,
      Quat<double>(Eigen::AngleAxisd(omega.norm() * dt, omega.normalized())) * foot.rotation};
  core::ThreadPool pool(1);
  std::vector<Pose> one{foot};
  std::vector<Vec3<double>> lin{v}, ang{omega};
  MatX<double> pos(3, 100), vel(3, 100);
  sensors::foot_points_world(grid, std::span<const Pose>(one), std::span<const Vec3<double>>(lin),
                             std::span<const Vec3<double>>(ang), pos, vel, pool);
  const auto after = world_points(grid, {later});
  const MatX<double> fd = (after - pos) / dt;
  CHECK((fd - vel).cwiseAbs().maxCoeff() < 1e-5);
  CHECK(pos.isApprox(world_points(grid, one)));
}

TEST_CASE("sole-contact ratio: flat on a tread is 1, half over its edge exactly 0.5",
          "[sensors][foot]") {
  const FootPoints<double> grid;
  const sensors::ZoneQueryConfig<double> cfg;
  const Rect tread{{0.0, -1.0}, {0.3, 1.0}};
  const double top = 0.15;
  auto ratio = [&](const Pose& foot) {
    return sensors::sole_contact_ratio(cfg, world_points(grid, {foot}), tread, top);
  };
  CHECK(ratio(flat_foot(0.1, 0, top)) == 1.0);
  // the sole centre is 0.035 ahead of the ankle; put it on the tread's far edge x = 0.3: the
  // 5 heel-side columns of 10 are on the tread, the 5 toe-side ones beyond it
  CHECK(ratio(flat_foot(0.3 - 0.035, 0, top)) == 0.5);
  // 3 toe columns past the edge: the columns are 1.8 cm apart, shift the sole 2 columns more
  CHECK(ratio(flat_foot(0.3 - 0.035 - 2 * 0.018, 0, top)) == 0.7);
  // lifted 5 cm: no contact; sunk 1 cm into the tread: still contact
  CHECK(ratio(flat_foot(0.1, 0, top + 0.05)) == 0.0);
  CHECK(ratio(flat_foot(0.1, 0, top - 0.01)) == 1.0);
  // lifted 1.5 cm: the lower layer (2.5 + 15 mm) is in the 2 cm band, the upper (7.5 + 15) not
  CHECK(ratio(flat_foot(0.1, 0, top + 0.015)) == 0.5);
}

TEST_CASE("zone counts match hand-computed values", "[sensors][foot]") {
  const FootPoints<double> grid;
  terrain::Zones<double> zones;
  // columns of the sole (ankle at x = 0): x = −0.046, −0.028, … , 0.116 (step 0.018)
  // rows: y = −0.028, −0.014, 0, 0.014, 0.028; layers at 2.5 and 7.5 mm above the ground (z = 0)
  zones.boundary.push_back({Rect{{-1, 0.005}, {1, 1}}, 0.0});      // rows y > 0.005: 2 of 5
  zones.boundary.push_back({Rect{{-1, 0.02}, {1, 1}}, 0.0});       // inside the first: no extra
  zones.boundary.push_back({Rect{{-1, -0.02}, {1, -0.01}}, 0.0});  // row y = −0.014: 1 more
  zones.risers.push_back({{0.07, -1, 0.0}, {0.5, 1, 0.005}});      // 3 toe columns, lower layer
  zones.treads.push_back({Rect{{-0.05, -1}, {-0.02, 1}}, 0.0, 0.03, 0});  // columns 0, 1
  zones.treads.push_back({Rect{{-0.02, -1}, {0.05, 1}}, 0.0, 0.07, 1});   // columns 2 – 5
  zones.stones.push_back({Rect{{0.09, -1}, {0.2, 1}}, Rect{}, 0.0, 1});   // columns 8, 9
  zones.stones.push_back({Rect{{0.06, -1}, {0.2, 1}}, Rect{}, 0.1, 0});   // 10 cm higher: 0
  const sensors::ZoneIndex<double> index({}, zones);
  const std::vector<Pose> feet{flat_foot(0, 0, 0), flat_foot(5, 5, 0)};
  const auto points = world_points(grid, feet);
  std::vector<FootZoneCounts> out(2);
  sensors::ZoneWorkspace ws(100, 1);
  core::ThreadPool pool(1);
  sensors::count_zones(index, points, 100, std::span<FootZoneCounts>(out), ws, pool);
  CHECK(out[0].boundary == 10 * 3 * 2);
  CHECK(out[0].riser == 3 * 5 * 1);
  CHECK(out[0].tread == 6 * 5 * 2);
  CHECK(out[0].best_tread == 1);
  CHECK(out[0].best_tread_points == 4 * 5 * 2);
  CHECK(out[0].stone == 2 * 5 * 2);
  CHECK(out[0].best_stone == 0);
  CHECK(out[0].best_stone_points == 20);
  CHECK(out[1] == FootZoneCounts{});  // far away from every zone
  // a foot in the air over the boundary strip does not count; 2.5 cm up, its lower layer does
  const auto high = world_points(grid, {flat_foot(0, 0, 0.05)});
  const auto low = world_points(grid, {flat_foot(0, 0, 0.025)});
  FootZoneCounts c;
  std::vector<std::uint8_t> mask(100);
  index.count_foot(high, c, mask);
  CHECK(c.boundary == 0);
  index.count_foot(low, c, mask);
  CHECK(c.boundary == 10 * 3 * 1);  // the layer at 2.75 cm is in the 3 cm band, 3.25 cm not
}

namespace {

// an independent reference straight from the zone lists
FootZoneCounts reference_counts(const terrain::Zones<double>& z,
                                const sensors::ZoneQueryConfig<double>& c,
                                const MatX<double>& pts) {
  FootZoneCounts r;
  auto in_band = [](const Vec3<double>& p, const Rect& rect, double base, double lo, double hi) {
    return rect.contains(p.x(), p.y()) && p.z() >= base + lo && p.z() <= base + hi;
  };
  for (Index i = 0; i < pts.cols(); ++i) {
    const Vec3<double> p = pts.col(i);
    bool b = false, rs = false, t = false, s = false;
    for (const auto& q : z.boundary)
      b |= in_band(p, q.rect, q.ground_z, c.boundary_lo, c.boundary_hi);
    for (const auto& q : z.risers) rs |= q.contains(p);
    for (const auto& q : z.treads) t |= in_band(p, q.rect, q.top_z, c.contact_lo, c.contact_hi);
    for (const auto& q : z.stones) s |= in_band(p, q.rect, q.top_z, c.contact_lo, c.contact_hi);
    r.boundary += b;
    r.riser += rs;
    r.tread += t;
    r.stone += s;
  }
  auto best = [&](const auto& list, int& id, int& count) {
    for (std::size_t k = 0; k < list.size(); ++k) {
      int n = 0;
      for (Index i = 0; i < pts.cols(); ++i)
        n += in_band(pts.col(i), list[k].rect, list[k].top_z, c.contact_lo, c.contact_hi);
      if (n > count) {
        count = n;
        id = int(k);
      }
    }
  };
  best(z.treads, r.best_tread, r.best_tread_points);
  best(z.stones, r.best_stone, r.best_stone_points);
  return r;
}

}  // namespace

TEST_CASE("the grid index agrees with a loop over every zone, on any thread count",
          "[sensors][foot]") {
  core::Rng rng(11);
  terrain::Zones<double> zones;
  auto rect = [&](double size) {
    const double x = rng.uniform(0.0, 4.0), y = rng.uniform(0.0, 4.0);
    return Rect{{x, y}, {x + rng.uniform(0.02, size), y + rng.uniform(0.02, size)}};
  };
  for (int i = 0; i < 40; ++i) zones.boundary.push_back({rect(1.5), rng.uniform(0.0, 0.1)});
  for (int i = 0; i < 60; ++i) {
    const auto r = rect(0.4);
    const double z = rng.uniform(0.0, 0.2);
    zones.risers.push_back({{r.lo.x(), r.lo.y(), z}, {r.hi.x(), r.hi.y(), z + 0.1}});
  }
  for (int i = 0; i < 80; ++i) zones.treads.push_back({rect(0.4), rng.uniform(0.0, 0.2), 0.3, i});
  for (int i = 0; i < 150; ++i)
    zones.stones.push_back({rect(0.3), Rect{}, rng.uniform(0.0, 0.2), 0});
  const sensors::ZoneQueryConfig<double> cfg{.cell_size = 0.15};
  const sensors::ZoneIndex<double> index(cfg, zones);
  CHECK(index.cells_x() > 20);
  const FootPoints<double> grid;
  std::vector<Pose> feet;
  for (int i = 0; i < 400; ++i)
    feet.push_back({{rng.uniform(-0.2, 4.5), rng.uniform(-0.2, 4.5), rng.uniform(0.0, 0.3)},
                    core::quat_from_rpy(rng.uniform(-0.3, 0.3), rng.uniform(-0.3, 0.3),
                                        rng.uniform(-3.0, 3.0))});
  const auto points = world_points(grid, feet, 2);
  std::vector<FootZoneCounts> one(400), two(400), brute(400);
  sensors::ZoneWorkspace ws1(100, 1), ws2(100, 2);
  core::ThreadPool pool1(1), pool2(2);
  sensors::count_zones(index, points, 100, std::span<FootZoneCounts>(one), ws1, pool1);
  sensors::count_zones(index, points, 100, std::span<FootZoneCounts>(two), ws2, pool2);
  sensors::count_zones_brute_force(index, points, 100, std::span<FootZoneCounts>(brute), ws2,
                                   pool2);
  int touched = 0;
  for (int f = 0; f < 400; ++f) {
    const auto ref = reference_counts(zones, cfg, points.middleCols(f * 100, 100));
    CHECK(one[f] == ref);
    CHECK(two[f] == ref);
    CHECK(brute[f] == ref);
    touched += ref.boundary + ref.riser + ref.tread + ref.stone > 0;
  }
  CHECK(touched > 100);  // the random scene exercises every path
  // a workspace sized for fewer threads than the pool is refused
  CHECK_THROWS_AS(
      sensors::count_zones(index, points, 100, std::span<FootZoneCounts>(one), ws1, pool2), Error);
  sensors::ZoneQueryConfig<double> inverted;
  inverted.contact_lo = 0.1;
  CHECK_THROWS_WITH(sensors::ZoneIndex<double>(inverted, zones),
                    Catch::Matchers::Contains("contact_lo = 0.1"));
}
