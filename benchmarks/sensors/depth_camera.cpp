// Depth images per second over a generated box world (the 10 × 4 training grid: flat, stairs,
// gap, stones), 1024 envs placed before the obstacles, on 1 and 2 threads. The anchor is what
// the crop-only cast saves: rendering the full 64 × 36 image and cropping it, same run.
#include <cstdio>
#include <string>
#include <vector>

#include "support/bench.hpp"
#include <wmloco/core/rng.hpp>
#include <wmloco/sensors/depth_camera.hpp>
#include <wmloco/terrain/world.hpp>

using namespace wmloco;
using S = float;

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
  MatX<S> crop(camera.crop_pixels(), envs), full(camera.full_pixels(), envs),
      cropped(camera.crop_pixels(), envs);
  const std::span<const core::Pose<S>> poses(torsos);
  for (int threads : {1, 2}) {
    core::ThreadPool pool(threads);
    const double t_crop = bench::seconds_per_call([&] {
      sensors::render(camera, world, poses, crop, pool);
      bench::keep(crop(0, 0));
    });
    const double t_full = bench::seconds_per_call([&] {
      sensors::render_full(camera, world, poses, full, pool);
      sensors::crop(camera, full, cropped);
      bench::keep(cropped(0, 0));
    });
    if (crop != cropped) std::printf("MISMATCH between crop-only and full-then-crop\n");
    std::printf("  threads %d: %.3f ms per batch of %lld (%.2f M rays/s), full+crop %.3f ms\n",
                threads, t_crop * 1e3, (long long)envs,
                double(envs * camera.crop_pixels()) / t_crop * 1e-6, t_full * 1e3);
    bench::report("sensors.depth_render",
                  "1024 envs 32x18 crop, threads=" + std::to_string(threads), double(envs) / t_crop,
                  double(envs) / t_full, "full 64x36 + crop", "images/s");
  }
  return 0;
}
