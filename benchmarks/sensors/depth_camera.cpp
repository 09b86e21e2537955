// anchors: embree
// Cropped depth images per second (32 × 18 of the 64 × 36 D435 image) over a generated box
// world (the 10 × 4 training grid: flat, stairs, gap, stones), 1024 envs placed before the
// obstacles, on 1 and 2 threads. Ours renders box by box through the terrain's index. Anchors in
// the same run: the same camera cast pixel by pixel through the index (`World::raycast`, what a
// world without a box index gets), and Embree 3's 16-ray packets on the same rays (one thread).
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "support/bench.hpp"
#include <wmloco/core/rng.hpp>
#include <wmloco/sensors/depth_camera.hpp>
#include <wmloco/terrain/world.hpp>

#ifdef WMLOCO_HAVE_EMBREE
#include "support/embree_boxes.hpp"
#endif

using namespace wmloco;
using S = float;

namespace {

// the world seen only as `RayCastable`: the camera casts one ray per pixel
struct RaysOnly {
  const terrain::World<S>* world;
  S raycast(const core::Ray<S>& ray, S t_max) const { return world->raycast(ray, t_max); }
};

}  // namespace

int main() {
  const terrain::WorldConfig<S> wcfg;
  const auto world = terrain::make_grid_world(wcfg, terrain::Split::train, 3);
  std::printf("world: %zu boxes in %d x %d tiles\n", world.boxes().size(), world.rows(),
              world.cols());
  const Index envs = 1024;
  core::Rng rng(5);
  std::vector<core::Pose<S>> torsos;
  for (Index e = 0; e < envs; ++e) {
    const auto& tile = world.tiles()[std::size_t(e) % world.tiles().size()];
    // somewhere between 1.5 m before and 1 m into the obstacle, near the centre line
    const S x = tile.obstacle.lo.x() + rng.uniform(S(-1.5), S(1.0));
    const S y = tile.origin.y() + tile.size.y() / 2 + rng.uniform(S(-0.5), S(0.5));
    const S ground = std::max(S(0), world.height_at(x, y));
    torsos.push_back(
        {{x, y, ground + S(0.8)}, core::quat_from_rpy(S(0), S(0), rng.uniform(S(-0.5), S(0.5)))});
  }
  const sensors::DepthCamera<S> camera;
  const auto& c = camera.config();
  const Index pixels = camera.crop_pixels();
  MatX<S> ours(pixels, envs), per_ray(pixels, envs);
  const std::span<const core::Pose<S>> poses(torsos);
  const RaysOnly rays_only{&world};
  for (int threads : {1, 2}) {
    core::ThreadPool pool(threads);
    const double t_ours = bench::seconds_per_call([&] {
      sensors::render(camera, world, poses, ours, pool);
      bench::keep(ours(0, 0));
    });
    const double t_rays = bench::seconds_per_call([&] {
      sensors::render(camera, rays_only, poses, per_ray, pool);
      bench::keep(per_ray(0, 0));
    });
    std::printf("# threads %d: %.3f ms per batch of %lld (%.1f M rays/s); %lld pixels differ "
                "from the per-pixel cast\n",
                threads, t_ours * 1e3, (long long)envs, double(envs * pixels) / t_ours * 1e-6,
                (long long)((ours - per_ray).array().abs() > S(1e-6)).count());
    bench::report("sensors.depth_render",
                  "1024 envs 32x18 crop, threads=" + std::to_string(threads), double(envs) / t_ours,
                  double(envs) / t_rays, "per-pixel index cast", "images/s");
  }
#ifdef WMLOCO_HAVE_EMBREE
  // the crop's rays of every env, as the camera casts them (direction x = 1: t is the z-depth)
  std::vector<core::Ray<S>> rays;
  for (const auto& torso : torsos) {
    const core::Pose<S> cam = torso * camera.mount();
    for (int v = c.crop_v0; v < c.crop_v0 + c.crop_height; ++v)
      for (int u = c.crop_u0; u < c.crop_u0 + c.crop_width; ++u)
        rays.push_back({cam.position, cam.rotation * camera.direction(u, v)});
  }
  const bench::EmbreeBoxes em(world.boxes(), c.far);
  std::vector<S> hits(rays.size());
  const double t_embree = bench::seconds_per_call([&] {
    for (std::size_t i = 0; i + 16 <= rays.size(); i += 16)
      em.cast_n<16, RTCRayHit16>(&rays[i], &hits[i], rtcIntersect16);
    bench::keep(hits);
  });
  core::ThreadPool one(1);
  const double t_ours = bench::seconds_per_call([&] {
    sensors::render(camera, world, poses, ours, one);
    bench::keep(ours(0, 0));
  });
  // the same images from Embree's hits (a miss or a hit nearer than `near` reads far)
  std::size_t differ = 0;
  for (std::size_t i = 0; i < rays.size(); ++i) {
    const S d = hits[i] <= c.far && hits[i] >= c.near ? hits[i] : c.far;
    differ += !(std::abs(d / c.far - ours.data()[i]) < S(1e-3) / c.far);
  }
  std::printf("# %zu of %zu pixels differ from Embree's by more than 1 mm\n", differ,
              rays.size());
  bench::report("sensors.depth_render", "1024 envs 32x18 crop, threads=1 vs embree",
                double(envs) / t_ours, double(envs) / t_embree, "embree3_intersect16 (cast only)",
                "images/s");
#else
  std::printf("# Embree not found, its anchor skipped\n");
#endif
  return 0;
}
