// Foot volume points against reward zones, one control step of the paper's batch: 4096 envs ×
// 2 feet × 100 points. The grid index must keep the cost flat in the number of zones per tile
// (1, 10, 100, 1000); the anchor is the naive loop over every zone, measured in the same run.
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "support/bench.hpp"
#include <wmloco/core/rng.hpp>
#include <wmloco/sensors/foot_points.hpp>
#include <wmloco/sensors/foot_zones.hpp>

using namespace wmloco;
using S = float;

namespace {

// k zones over an 8 m × 8 m tile: a g × g layout of cells, each holding one zone of 80 % of
// the cell, kinds cycling boundary → riser → tread → stone, tops between 0 and 0.2 m
terrain::Zones<S> make_zones(int k, core::Rng& rng) {
  terrain::Zones<S> z;
  const int g = int(std::ceil(std::sqrt(double(k))));
  const S cell = S(8) / S(g);
  for (int i = 0; i < k; ++i) {
    const S x = S(i % g) * cell, y = S(i / g) * cell;
    const core::Rect<S> r{{x, y}, {x + S(0.8) * cell, y + S(0.8) * cell}};
    const S top = rng.uniform(S(0), S(0.2));
    switch (i % 4) {
      case 0:
        z.boundary.push_back({r, top});
        break;
      case 1:
        z.risers.push_back({{r.lo.x(), r.lo.y(), top}, {r.hi.x(), r.hi.y(), top + S(0.1)}});
        break;
      case 2:
        z.treads.push_back({r, top, r.size().x(), i});
        break;
      default:
        z.stones.push_back({r, r, top, i % 2});
        break;
    }
  }
  return z;
}

}  // namespace

int main() {
  const Index envs = 4096, feet = 2 * envs;
  const sensors::FootPoints<S> grid;
  const Index p = grid.points_per_foot();
  core::Rng rng(1);
  std::vector<core::Pose<S>> poses(static_cast<std::size_t>(feet));
  for (auto& pose : poses)
    pose = {{rng.uniform(S(0), S(8)), rng.uniform(S(0), S(8)), rng.uniform(S(0.03), S(0.25))},
            core::quat_from_rpy(rng.uniform(S(-0.2), S(0.2)), rng.uniform(S(-0.2), S(0.2)),
                                rng.uniform(S(-3.1), S(3.1)))};
  MatX<S> points(3, feet * p);
  const double pts_per_step = double(feet * p);

  for (int threads : {1, 2}) {
    core::ThreadPool pool(threads);
    // the transform itself, against transforming point by point
    const double t_ours = bench::seconds_per_call([&] {
      sensors::foot_points_world(grid, std::span<const core::Pose<S>>(poses), points, pool);
      bench::keep(points(0, 0));
    });
    const double t_naive = bench::seconds_per_call([&] {
      pool.parallel_for(feet, [&](Index b, Index e, int) {
        for (Index f = b; f < e; ++f)
          for (Index i = 0; i < p; ++i)
            points.col(f * p + i) = poses[std::size_t(f)].transform(grid.local().col(i));
      });
      bench::keep(points(0, 0));
    });
    bench::report("sensors.foot_points_world",
                  "8192 feet x 100 pts, threads=" + std::to_string(threads),
                  pts_per_step / t_ours * 1e-6, pts_per_step / t_naive * 1e-6,
                  "per-point transform", "Mpts/s");
  }

  core::ThreadPool pool1(1);
  sensors::foot_points_world(grid, std::span<const core::Pose<S>>(poses), points, pool1);
  std::vector<sensors::FootZoneCounts> out(static_cast<std::size_t>(feet));
  for (int threads : {1, 2}) {
    core::ThreadPool pool(threads);
    sensors::ZoneWorkspace ws(p, threads);
    double first = 0;
    for (int k : {1, 10, 100, 1000}) {
      core::Rng zr(7);
      const auto zones = make_zones(k, zr);
      const sensors::ZoneIndex<S> index({}, zones);
      const std::span<sensors::FootZoneCounts> o(out);
      const double t_ours = bench::seconds_per_call([&] {
        sensors::count_zones(index, points, p, o, ws, pool);
        bench::keep(out[0]);
      });
      const double t_naive = bench::seconds_per_call(
          [&] {
            sensors::count_zones_brute_force(index, points, p, o, ws, pool);
            bench::keep(out[0]);
          },
          k >= 100 ? 3 : 7);
      if (k == 1) first = t_ours;
      // the work that cannot be indexed away: (foot, zone) pairs whose boxes overlap
      long touched = 0, pairs = 0;
      sensors::count_zones(index, points, p, o, ws, pool);
      for (const auto& c : out) touched += c.boundary + c.riser + c.tread + c.stone > 0;
      for (Index f = 0; f < feet; ++f) {
        const auto block = points.middleCols(f * p, p);
        const core::Aabb<S> box{block.rowwise().minCoeff(), block.rowwise().maxCoeff()};
        for (const auto& e : index.entries()) pairs += e.box.overlaps(box);
      }
      std::printf(
          "  zones/tile %4d: %.3f ms per step (x%.2f of 1 zone), naive %.3f ms; "
          "%ld of %lld feet touch a zone, %ld overlapping foot-zone box pairs\n",
          k, t_ours * 1e3, t_ours / first, t_naive * 1e3, touched, (long long)feet, pairs);
      bench::report("sensors.count_zones",
                    "zones=" + std::to_string(k) + " threads=" + std::to_string(threads),
                    1 / t_ours, 1 / t_naive, "naive all-zones loop", "steps/s");
    }
  }
  return 0;
}
