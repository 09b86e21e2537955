#include <catch2/catch.hpp>
#include <cmath>
#include <set>

#include <wmloco/terrain/world.hpp>

using namespace wmloco;
using namespace wmloco::terrain;
using S = double;

namespace {

constexpr double eps = 1e-12;

// the paper's Table tier-dims, in metres, transcribed independently of the laws
struct TierTable {
  double riser_lo, riser_hi, tread_lo, tread_hi;
  int steps;
  double gap;
  double edge_lo, edge_hi, lane_gap_lo, lane_gap_hi;
};
constexpr TierTable table[3] = {
    {0.092, 0.104, 0.255, 0.260, 3, 0.40, 0.33, 0.34, 0.07, 0.09},
    {0.128, 0.140, 0.270, 0.275, 4, 1.00, 0.30, 0.31, 0.13, 0.15},
    {0.188, 0.200, 0.295, 0.300, 5, 2.00, 0.25, 0.26, 0.23, 0.25},
};

bool in(double x, double lo, double hi) { return x >= lo - eps && x <= hi + eps; }

}  // namespace

TEST_CASE("tiers sample every dimension inside the paper's ranges", "[terrain][levels]") {
  const WorldConfig<S> cfg;
  const Tier tiers[3] = {Tier::easy, Tier::medium, Tier::hard};
  for (int k = 0; k < 3; ++k) {
    const TierTable& t = table[k];
    double riser_min = 1, riser_max = 0;
    for (std::uint64_t seed = 0; seed < 300; ++seed) {
      for (const TerrainClass c : {TerrainClass::stairs, TerrainClass::gap, TerrainClass::stones}) {
        const Tile<S> tile = make_tier_tile(cfg, c, tiers[k], Split::eval, seed);
        const TileParams<S>& p = tile.params;
        INFO("tier " << k << " seed " << seed);
        CHECK(in(p.riser, t.riser_lo, t.riser_hi));
        CHECK(in(p.tread, t.tread_lo, t.tread_hi));
        CHECK(p.steps == t.steps);
        CHECK(p.gap_width == Approx(t.gap).margin(eps));
        CHECK(in(p.stone_edge, t.edge_lo, t.edge_hi));
        CHECK(in(p.stone_gap, t.lane_gap_lo, t.lane_gap_hi));
        riser_min = std::min(riser_min, p.riser);
        riser_max = std::max(riser_max, p.riser);
      }
    }
    // the samples spread over the range rather than sitting at one value
    CHECK(riser_max - riser_min > 0.9 * (t.riser_hi - t.riser_lo));
  }
}

TEST_CASE("row ranges equal the table at rows 1, 4, 9", "[terrain][levels]") {
  const LevelConfig<S> cfg;
  const int rows[3] = {1, 4, 9};
  for (int k = 0; k < 3; ++k) {
    const TierRanges<S> r = row_ranges(cfg, rows[k]);
    CHECK(r.riser.lo == Approx(table[k].riser_lo));
    CHECK(r.riser.hi == Approx(table[k].riser_hi));
    CHECK(r.tread.lo == Approx(table[k].tread_lo));
    CHECK(r.tread.hi == Approx(table[k].tread_hi));
    CHECK(r.stone_edge.lo == Approx(table[k].edge_lo));
    CHECK(r.stone_edge.hi == Approx(table[k].edge_hi));
    CHECK(r.stone_gap.lo == Approx(table[k].lane_gap_lo));
    CHECK(r.stone_gap.hi == Approx(table[k].lane_gap_hi));
    CHECK(r.gap_width.lo == Approx(table[k].gap));
    CHECK(r.gap_width.hi == Approx(table[k].gap));
    CHECK(r.steps == table[k].steps);
  }
  // difficulty grows monotonically with the row
  for (int row = 1; row < cfg.num_rows; ++row) {
    CHECK(row_ranges(cfg, row).riser.lo >= row_ranges(cfg, row - 1).riser.hi - eps);
    CHECK(row_ranges(cfg, row).gap_width.lo > row_ranges(cfg, row - 1).gap_width.lo);
    CHECK(row_ranges(cfg, row).steps >= row_ranges(cfg, row - 1).steps);
  }
}

TEST_CASE("the real course has the paper's dimensions exactly", "[terrain][levels]") {
  const WorldConfig<S> cfg;
  for (const TerrainClass c : all_classes) {
    const Tile<S> t = make_tier_tile(cfg, c, Tier::real, Split::eval, 3);
    CHECK(t.params.riser == 0.15);
    CHECK(t.params.tread == 0.25);
    CHECK(t.params.steps == 4);
    CHECK(t.params.gap_width == 0.8);
    CHECK(t.params.stone_edge == 0.25);
    CHECK(t.params.stone_gap == 0.45);
  }
}

TEST_CASE("held-out seeds never equal training seeds", "[terrain][levels]") {
  std::set<std::uint64_t> train, eval;
  for (std::uint64_t seed = 0; seed < 50; ++seed) {
    for (int row = -1; row < 10; ++row) {
      for (int col = 0; col < 8; ++col) {
        train.insert(instance_seed(Split::train, seed, row, col));
        eval.insert(instance_seed(Split::eval, seed, row, col));
      }
    }
  }
  CHECK(train.size() == 50u * 11u * 8u);  // no collisions within a split either
  CHECK(eval.size() == train.size());
  for (const auto s : eval) CHECK(train.count(s) == 0);
  for (const auto s : train) CHECK(split_of(s) == Split::train);
  // and the instances differ: the same seed gives another tile under the other split
  const WorldConfig<S> cfg;
  const Tile<S> a = make_tier_tile(cfg, TerrainClass::stairs, Tier::hard, Split::train, 5);
  const Tile<S> b = make_tier_tile(cfg, TerrainClass::stairs, Tier::hard, Split::eval, 5);
  CHECK(a.params.riser != b.params.riser);
  CHECK(split_of(a.seed) == Split::train);
  CHECK(split_of(b.seed) == Split::eval);
}

TEST_CASE("stairs zones match the boxes", "[terrain][zones]") {
  const WorldConfig<S> cfg;
  for (const Tier tier : {Tier::easy, Tier::medium, Tier::hard, Tier::real}) {
    const Tile<S> t = make_tier_tile(cfg, TerrainClass::stairs, tier, Split::train, 11);
    const TileParams<S>& p = t.params;
    const int n = p.steps;
    INFO("tier " << tier_name(tier));
    // treads: 2(n − 1) + landing, in order along +x, each the top face of one box
    REQUIRE(t.zones.treads.size() == std::size_t(2 * (n - 1) + 1));
    for (std::size_t k = 0; k < t.zones.treads.size(); ++k) {
      const TreadRegion<S>& r = t.zones.treads[k];
      CHECK(r.order == int(k));
      if (k > 0) CHECK(r.rect.lo.x() == Approx(t.zones.treads[k - 1].rect.hi.x()));
      CHECK(r.depth == Approx(r.rect.hi.x() - r.rect.lo.x()));
      const bool landing = k == std::size_t(n - 1);
      CHECK(r.depth == Approx(landing ? cfg.tile.landing : p.tread));
      const int level = k < std::size_t(n) ? int(k) + 1 : 2 * n - 1 - int(k);
      CHECK(r.top_z == Approx(level * p.riser));
      int matches = 0;
      for (const auto& b : t.boxes) {
        matches += b.lo.x() == r.rect.lo.x() && b.hi.x() == r.rect.hi.x() &&
                   b.lo.y() == r.rect.lo.y() && b.hi.y() == r.rect.hi.y() && b.hi.z() == r.top_z;
      }
      CHECK(matches == 1);
      // the tread top is the terrain height there
      CHECK(t.height_at(r.rect.center().x(), r.rect.center().y()) == Approx(r.top_z));
    }
    // risers: 2n cuboids, each stopping riser_clearance (4 cm) below the tread edge above it
    REQUIRE(t.zones.risers.size() == std::size_t(2 * n));
    for (int k = 0; k < 2 * n; ++k) {
      const core::Aabb<S>& z = t.zones.risers[std::size_t(k)];
      const bool up = k < n;
      const int upper = up ? k + 1 : 2 * n - k;  // the step level at the riser's top
      CHECK(z.hi.z() == Approx(upper * p.riser - 0.04));
      CHECK(z.lo.z() == Approx((upper - 1) * p.riser));
      // the cuboid lies inside the solid, against the riser face
      const S face = up ? z.lo.x() : z.hi.x();
      const S inside_x = up ? face + 1e-6 : face - 1e-6;
      const S outside_x = up ? face - 1e-6 : face + 1e-6;
      const S zc = (z.lo.z() + z.hi.z()) / 2;
      CHECK(t.height_at(inside_x, 4) == Approx(upper * p.riser));
      CHECK(t.height_at(outside_x, 4) == Approx((upper - 1) * p.riser));
      CHECK(brute_inside(t.boxes, Vec3<S>(inside_x, 4, zc)));
      CHECK_FALSE(brute_inside(t.boxes, Vec3<S>(outside_x, 4, zc)));
      CHECK(z.lo.y() == t.origin.y());
      CHECK(z.hi.y() == t.origin.y() + t.size.y());
    }
    // boundary strips: full lateral range, flanking the footprint in x on flat ground
    REQUIRE(t.zones.boundary.size() == 2);
    const auto& before = t.zones.boundary[0].rect;
    const auto& after = t.zones.boundary[1].rect;
    CHECK(before.hi.x() == t.obstacle.lo.x());
    CHECK(after.lo.x() == t.obstacle.hi.x());
    CHECK(before.hi.x() == t.zones.treads.front().rect.lo.x());
    CHECK(after.lo.x() == t.zones.treads.back().rect.hi.x());
    for (const auto* r : {&before, &after}) {
      CHECK(r->lo.y() == t.origin.y());
      CHECK(r->hi.y() == t.origin.y() + t.size.y());
      CHECK(r->hi.x() - r->lo.x() == Approx(cfg.tile.boundary_strip));
      CHECK(t.height_at(r->center().x(), r->center().y()) == 0.0);
    }
    CHECK(t.goal.x > t.obstacle.hi.x());
  }
}

TEST_CASE("stone tops coincide with pillar tops and lanes alternate", "[terrain][zones]") {
  const WorldConfig<S> cfg;
  for (const Tier tier : {Tier::easy, Tier::medium, Tier::hard, Tier::real}) {
    const Tile<S> t = make_tier_tile(cfg, TerrainClass::stones, tier, Split::train, 2);
    INFO("tier " << tier_name(tier));
    const auto& st = t.zones.stones;
    REQUIRE(st.size() == std::size_t(2 * cfg.tile.stones_per_lane));
    for (std::size_t i = 0; i < st.size(); ++i) {
      CHECK(st[i].lane == int(i % 2));
      const S cy = st[i].rect.center().y(), mid = t.origin.y() + t.size.y() / 2;
      CHECK((st[i].lane == 0 ? cy > mid : cy < mid));  // lane 0 is the left (+y) lane
      CHECK(st[i].rect.size().x() == Approx(t.params.stone_edge));
      CHECK(st[i].rect.size().y() == Approx(t.params.stone_edge));
      int matches = 0;
      for (const auto& b : t.boxes) {
        matches += b.lo.x() == st[i].rect.lo.x() && b.hi.x() == st[i].rect.hi.x() &&
                   b.lo.y() == st[i].rect.lo.y() && b.hi.y() == st[i].rect.hi.y() &&
                   b.hi.z() == st[i].top_z;
      }
      CHECK(matches == 1);
      CHECK(st[i].rect.contains(st[i].plateau.lo));
      CHECK(st[i].rect.contains(st[i].plateau.hi));
      CHECK(st[i].plateau.center().isApprox(st[i].rect.center()));
      // consecutive stones of one lane are the same-lane gap apart
      if (i >= 2) CHECK(st[i].rect.lo.x() - st[i - 2].rect.hi.x() == Approx(t.params.stone_gap));
    }
    // between the stones the pit is deep: a miss is a fall
    const S x = (st[0].rect.hi.x() + st[2].rect.lo.x()) / 2;
    CHECK(t.height_at(x, st[0].rect.center().y()) == Approx(-cfg.tile.pit_depth));
  }
}

TEST_CASE("gap tiles have the pit of the gap width with a floor far below", "[terrain][zones]") {
  const WorldConfig<S> cfg;
  for (const Tier tier : {Tier::easy, Tier::medium, Tier::hard, Tier::real}) {
    const Tile<S> t = make_tier_tile(cfg, TerrainClass::gap, tier, Split::train, 4);
    CHECK(t.obstacle.hi.x() - t.obstacle.lo.x() == Approx(t.params.gap_width));
    CHECK(t.height_at(t.obstacle.center().x(), 3) == Approx(-cfg.tile.pit_depth));
    CHECK(t.height_at(t.obstacle.lo.x() - 1e-6, 3) == 0.0);
    CHECK(t.height_at(t.obstacle.hi.x() + 1e-6, 3) == 0.0);
    CHECK(t.spawn.x() < t.obstacle.lo.x());
    CHECK(t.spawn.z() == 0.0);
    CHECK(t.goal.x == Approx(t.obstacle.hi.x() + cfg.tile.goal_offset));
  }
}

TEST_CASE("grid world lays tiles out by row and column", "[terrain][world]") {
  WorldConfig<S> cfg;
  const World<S> w = make_grid_world(cfg, Split::train, 9);
  CHECK(w.rows() == 10);
  CHECK(w.cols() == 4);
  std::size_t boxes = 0;
  for (int r = 0; r < w.rows(); ++r) {
    for (int c = 0; c < w.cols(); ++c) {
      const Tile<S>& t = w.tile(r, c);
      CHECK(t.row == r);
      CHECK(t.col == c);
      CHECK(t.terrain_class == cfg.columns[std::size_t(c)]);
      CHECK(t.origin.x() == r * 8.0);
      CHECK(t.origin.y() == c * 8.0);
      CHECK(difficulty_range(cfg.levels, r).contains(t.params.difficulty));
      CHECK(t.rect().contains(t.spawn.template head<2>()));
      CHECK(w.height_at(t.spawn.x(), t.spawn.y()) == Approx(t.spawn.z()));
      // tiles are independent of the grid: the same (row, col) alone gives the same tile
      CHECK(make_grid_tile(cfg, Split::train, 9, r, c).boxes.size() == t.boxes.size());
      boxes += t.boxes.size();
    }
  }
  CHECK(w.boxes().size() == boxes);
  CHECK_THROWS_WITH(w.tile(10, 0), Catch::Contains("tile (10, 0) outside the 10 x 4 grid"));
}

TEST_CASE("bad terrain input names the field and the value", "[terrain][errors]") {
  WorldConfig<S> cfg;
  CHECK_THROWS_WITH(make_row_tile(cfg, TerrainClass::stairs, 10, Split::train, 0),
                    Catch::Contains("row must be in [0, 10), got 10"));
  CHECK_THROWS_WITH(make_row_tile(cfg, TerrainClass::gap, -1, Split::train, 0),
                    Catch::Contains("row must be in [0, 10), got -1"));
  CHECK_THROWS_WITH(tier_from_name("extreme"), Catch::Contains("got \"extreme\""));
  CHECK_THROWS_WITH(class_from_name("ramp"), Catch::Contains("got \"ramp\""));
  CHECK_THROWS_WITH(tier_row(Tier::real), Catch::Contains("real"));
  CHECK_THROWS_WITH(difficulty(cfg.levels, 2, 1.5), Catch::Contains("got 1.5"));
  TierRanges<S> r = row_ranges(cfg.levels, 4);
  core::Rng rng(1);
  r.riser = {0.2, 0.1};
  CHECK_THROWS_WITH(sample_in(r, rng), Catch::Contains("TierRanges.riser is inverted"));
  r = row_ranges(cfg.levels, 4);
  r.stone_gap = {-0.1, 0.1};
  CHECK_THROWS_WITH(sample_in(r, rng),
                    Catch::Contains("TierRanges.stone_gap must not be negative"));
  r = row_ranges(cfg.levels, 4);
  const TileParams<S> p = sample_in(r, rng);
  CHECK(r.riser.contains(p.riser));
  cfg.tile.size_x = -1;
  CHECK_THROWS_WITH(make_row_tile(cfg, TerrainClass::flat, 0, Split::train, 0),
                    Catch::Contains("TileConfig.size_x/size_y must be > 0, got -1"));
  cfg = {};
  cfg.levels.num_rows = 11;
  CHECK_THROWS_WITH(make_grid_world(cfg, Split::train, 0),
                    Catch::Contains("LevelConfig.num_rows must be in [1, 10], got 11"));
  cfg = {};
  cfg.tile.size_x = 3;  // the hard stairs do not fit
  CHECK_THROWS_WITH(make_row_tile(cfg, TerrainClass::stairs, 9, Split::train, 0),
                    Catch::Contains("does not fit the tile of 3 m"));
  TileParams<S> bad = real_course_params<S>();
  bad.riser = -0.1;
  const Vec2<S> origin = Vec2<S>::Zero();
  CHECK_THROWS_WITH(make_tile(TileConfig<S>{}, TerrainClass::stairs, bad, origin, rng),
                    Catch::Contains("stairs riser must be > 0, got -0.1"));
}
