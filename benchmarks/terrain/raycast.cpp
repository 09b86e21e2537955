// anchors: embree
// Depth-camera ray casting, one thread: 64 × 36 pinhole rays (89.5° × 58.3°, the D435 of the
// paper) from many poses above a tile, pitched down-forward, clipped at 2.5 m. Ours (uniform-grid
// index, slab tests) against Embree 3 on the same boxes as triangles (12 per box): rtcIntersect1
// and the 8- and 16-ray packet APIs. Also ours against a brute-force loop over all boxes.
#include <cmath>
#include <cstdio>
#include <numbers>
#include <string>
#include <vector>

#include <support/bench.hpp>
#include <wmloco/terrain/world.hpp>

#ifdef WMLOCO_HAVE_EMBREE
#include <support/embree_boxes.hpp>
#endif

using namespace wmloco;
using S = float;

namespace {

constexpr int width = 64, height = 36;
constexpr S t_max = 2.5f;

struct Rays {
  std::vector<core::Ray<S>> rays;
  std::size_t size() const { return rays.size(); }
};

// `poses` camera poses over `region`, 1.1–1.3 m above the surface, 48° pitch down, yaw ±0.4
Rays camera_rays(const terrain::World<S>& world, const core::Rect<S>& region, int poses,
                 core::Rng& rng) {
  const S fx = S(width / 2) / std::tan(S(89.5 * std::numbers::pi / 360));
  const S fy = S(height / 2) / std::tan(S(58.3 * std::numbers::pi / 360));
  Rays out;
  out.rays.reserve(std::size_t(poses) * width * height);
  for (int p = 0; p < poses; ++p) {
    const S x = rng.uniform(region.lo.x(), region.hi.x());
    const S y = rng.uniform(region.lo.y(), region.hi.y());
    // the head of a G1 standing on the surface below (over a pit: at platform level)
    const Vec3<S> pos(x, y, std::max(world.height_at(x, y), S(0)) + rng.uniform(1.1f, 1.3f));
    const Quat<S> q = core::quat_from_rpy(S(0), S(48 * std::numbers::pi / 180),
                                          rng.uniform(-0.4f, 0.4f));
    for (int v = 0; v < height; ++v) {
      for (int u = 0; u < width; ++u) {
        // camera looks along body x; image u → −y, v → −z
        const Vec3<S> d(1, -(S(u) + 0.5f - width / 2) / fx, -(S(v) + 0.5f - height / 2) / fy);
        out.rays.push_back({pos, (q * d).normalized()});
      }
    }
  }
  return out;
}


void run_case(const std::string& name, const terrain::World<S>& world, const Rays& rays) {
  const std::size_t n = rays.size();
  std::vector<S> ours(n), other(n);
  const double s_ours = bench::seconds_per_call([&] {
    for (std::size_t i = 0; i < n; ++i) ours[i] = world.raycast(rays.rays[i], t_max);
    bench::keep(ours);
  }, 5);
  const double s_brute = bench::seconds_per_call([&] {
    for (std::size_t i = 0; i < n; ++i)
      other[i] = terrain::brute_raycast(world.boxes(), rays.rays[i], t_max);
    bench::keep(other);
  }, 5);
  std::size_t mismatch = 0;
  for (std::size_t i = 0; i < n; ++i) mismatch += !(ours[i] == other[i]);
  std::printf("# %s: %zu boxes, %zu rays, %zu index-vs-brute mismatches\n", name.c_str(),
              world.boxes().size(), n, mismatch);
  const double rate = double(n) / s_ours;
  bench::report("terrain.raycast", name + " vs brute force", rate, double(n) / s_brute,
                "brute_force_boxes", "rays/s");
#ifdef WMLOCO_HAVE_EMBREE
  const bench::EmbreeBoxes em(world.boxes(), t_max);
  const double s_e1 = bench::seconds_per_call([&] {
    for (std::size_t i = 0; i < n; ++i) other[i] = em.cast1(rays.rays[i]);
    bench::keep(other);
  }, 5);
  std::size_t differ = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const bool both_miss = std::isinf(ours[i]) && std::isinf(other[i]);
    differ += !both_miss && !(std::abs(ours[i] - other[i]) < 1e-3f);
  }
  std::printf("# %s: %zu of %zu rays differ from Embree by more than 1 mm\n", name.c_str(), differ,
              n);
  bench::report("terrain.raycast", name + " vs embree rtcIntersect1", rate, double(n) / s_e1,
                "embree3_intersect1", "rays/s");
  const double s_e8 = bench::seconds_per_call([&] {
    for (std::size_t i = 0; i + 8 <= n; i += 8)
      em.cast_n<8, RTCRayHit8>(&rays.rays[i], &other[i], rtcIntersect8);
    bench::keep(other);
  }, 5);
  bench::report("terrain.raycast", name + " vs embree rtcIntersect8", rate, double(n) / s_e8,
                "embree3_intersect8", "rays/s");
  const double s_e16 = bench::seconds_per_call([&] {
    for (std::size_t i = 0; i + 16 <= n; i += 16)
      em.cast_n<16, RTCRayHit16>(&rays.rays[i], &other[i], rtcIntersect16);
    bench::keep(other);
  }, 5);
  bench::report("terrain.raycast", name + " vs embree rtcIntersect16", rate, double(n) / s_e16,
                "embree3_intersect16", "rays/s");
#else
  std::printf("# %s: Embree not found, anchor skipped\n", name.c_str());
#endif
}

}  // namespace

// usage: wmloco_bench_terrain_raycast [--quick [cell_size_m]]
int main(int argc, char** argv) {
  const bool quick = argc > 1 && std::string(argv[1]) == "--quick";
  const int poses = quick ? 50 : 400;
  terrain::WorldConfig<S> cfg;
  if (argc > 2) cfg.cell_size = std::stof(argv[2]);
  core::Rng rng(2026);
  for (const auto cls : {terrain::TerrainClass::stairs, terrain::TerrainClass::stones}) {
    const auto world = terrain::make_single_tile_world(
        terrain::make_tier_tile(cfg, cls, terrain::Tier::hard, terrain::Split::eval, 1),
        cfg.cell_size);
    const auto& t = world.tile(0, 0);
    // poses from the spawn side to the goal, over the middle of the tile
    const core::Rect<S> region{Vec2<S>(t.origin.x() + 0.5f, t.origin.y() + 3),
                               Vec2<S>(t.goal.x, t.origin.y() + 5)};
    run_case(std::string(terrain::class_name(cls)) + "_hard_tile", world,
             camera_rays(world, region, poses, rng));
  }
  // the whole 10 × 4 training grid: where the index pays against brute force
  const auto grid = terrain::make_grid_world(cfg, terrain::Split::train, 1);
  const core::Rect<S> all{Vec2<S>(0.5f, 0.5f), Vec2<S>(79.5f, 31.5f)};
  run_case("grid_10x4", grid, camera_rays(grid, all, poses, rng));
  return 0;
}
