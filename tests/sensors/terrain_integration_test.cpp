#include <vector>

#include <catch2/catch.hpp>

#include "box_world.hpp"
#include <wmloco/core/rng.hpp>
#include <wmloco/sensors/depth_camera.hpp>
#include <wmloco/sensors/foot_points.hpp>
#include <wmloco/sensors/foot_zones.hpp>
#include <wmloco/terrain/world.hpp>

using namespace wmloco;
using Pose = core::Pose<double>;

namespace {

terrain::Tile<double> tile_of(terrain::TerrainClass cls, terrain::Tier tier) {
  return terrain::make_tier_tile(terrain::WorldConfig<double>{}, cls, tier, terrain::Split::eval,
                                 5);
}

Pose upright(double x, double y, double z) { return {{x, y, z}, Quat<double>::Identity()}; }

}  // namespace

TEST_CASE("depth over generated terrain equals a brute-force cast over the same boxes",
          "[sensors][terrain]") {
  for (auto cls :
       {terrain::TerrainClass::stairs, terrain::TerrainClass::stones, terrain::TerrainClass::gap}) {
    const auto tile = tile_of(cls, terrain::Tier::hard);
    const auto world = terrain::make_single_tile_world(tile);
    const test::BoxWorld<double> brute{tile.boxes};
    const sensors::DepthCamera<double> cam;
    std::vector<Pose> torsos;
    // walk the robot from the spawn across the obstacle
    const double y = tile.origin.y() + tile.size.y() / 2;
    for (double x = tile.spawn.x(); x < tile.obstacle.hi.x(); x += 0.3)
      torsos.push_back(upright(x, y, 0.8 + std::max(0.0, world.height_at(x, y))));
    core::ThreadPool pool(2);
    const Index n = Index(torsos.size());
    MatX<double> fast(cam.crop_pixels(), n), ref(cam.crop_pixels(), n);
    sensors::render(cam, world, std::span<const Pose>(torsos), fast, pool);
    sensors::render(cam, brute, std::span<const Pose>(torsos), ref, pool);
    CHECK((fast - ref).cwiseAbs().maxCoeff() < 1e-9);
    // the obstacle shows up: some envs see a pit (no return) or a step (a nearer surface)
    CHECK(fast.maxCoeff() - fast.minCoeff() > 0.1);
  }
}

TEMPLATE_TEST_CASE("the box-by-box render equals one ray cast per pixel from any pose",
                   "[sensors][terrain]", float, double) {
  using S = TestType;
  using P = core::Pose<S>;
  // the 10 × 4 training grid (flat, stairs, gap, stones): boxes across many index cells
  const auto world = terrain::make_grid_world(terrain::WorldConfig<S>{}, terrain::Split::train, 7);
  const test::BoxWorld<S> brute{world.boxes()};
  core::Rng rng(11);
  std::vector<P> torsos;
  const auto& b = world.index().bounds();
  for (int i = 0; i < 300; ++i) {
    // anywhere over the grid and a little beyond it, any attitude, from inside the terrain
    // (the camera in a box) to 2 m above it
    const S x = rng.uniform(b.lo.x() - S(1), b.hi.x() + S(1));
    const S y = rng.uniform(b.lo.y() - S(1), b.hi.y() + S(1));
    const S ground = std::max(S(0), world.height_at(x, y));
    const S z = ground + rng.uniform(S(-0.6), S(2));
    torsos.push_back({{x, y, z},
                      core::quat_from_rpy(rng.uniform(S(-1), S(1)), rng.uniform(S(-1.5), S(1.5)),
                                          rng.uniform(S(-3.2), S(3.2)))});
  }
  for (const auto near_hits : {sensors::NearHits::ignore, sensors::NearHits::clip}) {
    sensors::DepthCameraConfig<S> config;
    config.near_hits = near_hits;
    const sensors::DepthCamera<S> cam(config);
    core::ThreadPool pool(2);
    const Index n = Index(torsos.size());
    const std::span<const P> poses(torsos);
    MatX<S> fast(cam.full_pixels(), n), ref(cam.full_pixels(), n);
    sensors::render_full(cam, world, poses, fast, pool);
    sensors::render_full(cam, brute, poses, ref, pool);
    const Index differ = ((fast - ref).array().abs() > S(1e-5)).count();
    CHECK(differ == 0);
    MatX<S> crop(cam.crop_pixels(), n), crop_ref(cam.crop_pixels(), n);
    sensors::render(cam, world, poses, crop, pool);
    sensors::crop(cam, ref, crop_ref);
    CHECK(((crop - crop_ref).array().abs() > S(1e-5)).count() == 0);
    // the poses cover hits, misses and near hits
    CHECK((ref.array() == S(1)).count() > ref.size() / 20);
    CHECK((ref.array() < S(0.5)).count() > ref.size() / 20);
  }
}

TEST_CASE("feet on generated stairs and stones land in the right zones", "[sensors][terrain]") {
  const sensors::FootPoints<double> grid;
  core::ThreadPool pool(1);
  sensors::ZoneWorkspace ws(grid.points_per_foot(), 1);
  auto counts_for = [&](const terrain::Zones<double>& zones, const std::vector<Pose>& feet) {
    const sensors::ZoneIndex<double> index({}, zones);
    MatX<double> pts(3, 100 * Index(feet.size()));
    sensors::foot_points_world(grid, std::span<const Pose>(feet), pts, pool);
    std::vector<sensors::FootZoneCounts> out(feet.size());
    sensors::count_zones(index, pts, 100, std::span<sensors::FootZoneCounts>(out), ws, pool);
    return out;
  };

  const auto stairs = tile_of(terrain::TerrainClass::stairs, terrain::Tier::medium);
  const auto& z = stairs.zones;
  REQUIRE(z.treads.size() >= 3);
  REQUIRE(z.boundary.size() == 2);
  std::vector<Pose> feet;
  // flat on the middle of each tread (sole centre 0.035 ahead of the ankle)
  for (const auto& t : z.treads) {
    const auto c = t.rect.center();
    feet.push_back(upright(c.x() - 0.035, c.y(), t.top_z + 0.035));
  }
  // flat in the middle of the first boundary strip
  const auto b = z.boundary[0].rect.center();
  feet.push_back(upright(b.x() - 0.035, b.y(), z.boundary[0].ground_z + 0.035));
  const auto out = counts_for(z, feet);
  for (std::size_t k = 0; k < z.treads.size(); ++k) {
    CHECK(out[k].best_tread == int(k));
    CHECK(out[k].best_tread_points == 100);
    CHECK(out[k].boundary == 0);
  }
  CHECK(out.back().boundary == 100);
  CHECK(out.back().tread == 0);

  // a toe pushed into the first riser face: the cuboid sits behind the face, below the top
  // clearance, so a foot standing on the ground with its toes 3 cm into the step counts
  const auto& riser = z.risers.front();
  const auto toe = upright(riser.lo.x() + 0.03 - 0.125, riser.center().y(), 0.035);
  const auto r = counts_for(z, {toe});
  CHECK(r[0].riser == 2 * 5 * 2);  // the two toe columns, 0.3 and 2.1 cm past the face

  const auto stones = tile_of(terrain::TerrainClass::stones, terrain::Tier::easy);
  std::vector<Pose> on_stones;
  for (const auto& s : stones.zones.stones) {
    const auto c = s.rect.center();
    on_stones.push_back(upright(c.x() - 0.035, c.y(), s.top_z + 0.035));
  }
  const auto so = counts_for(stones.zones, on_stones);
  for (std::size_t k = 0; k < so.size(); ++k) {
    CHECK(so[k].best_stone == int(k));
    CHECK(so[k].best_stone_points == 100);  // easy stones (33 cm) are larger than the 18 × 7 sole
  }

  // a flat tile has no zones: every count is zero
  const auto flat = tile_of(terrain::TerrainClass::flat, terrain::Tier::easy);
  const auto fo = counts_for(flat.zones, {upright(flat.spawn.x(), flat.spawn.y(), 0.035)});
  CHECK(fo[0] == sensors::FootZoneCounts{});
}
