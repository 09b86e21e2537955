// anchors: the stepper's analytic shin capsule (computed in this file)
// The G1 knee link's real shell (17 096-triangle mesh, FCL OBBRSS hierarchy) against the Easy
// stairs tile, one thread: `LinkMesh::collides` at knee poses over the
// flight (0.15–0.45 m above the surface, pitch ±0.8, roll ±0.3 rad), against the reference
// stepper's shin capsule (r 0.04 m, the same frame) tested on the boxes near it — the
// approximation the physics uses. Also how often the two disagree.
#include <cstdio>
#include <string>
#include <vector>

#include <support/bench.hpp>
#include <wmloco/core/file.hpp>
#include <wmloco/sim/contact.hpp>
#include <wmloco/terrain/fcl/mesh.hpp>
#include <wmloco/terrain/world.hpp>

using namespace wmloco;
using sim::Vec3d;

int main(int argc, char** argv) {
  const bool quick = argc > 1 && std::string(argv[1]) == "--quick";
  const int count = quick ? 500 : 4000;
  const terrain::WorldConfig<double> cfg;
  const auto tile = terrain::make_tier_tile(cfg, terrain::TerrainClass::stairs,
                                            terrain::Tier::easy, terrain::Split::eval, 1);
  const auto world = terrain::make_single_tile_world(tile);
  const terrain::fcl_bridge::FclTerrain<double> fcl_terrain(world.boxes());
  const sim::BoxTerrain box_terrain(world.boxes());
  terrain::fcl_bridge::LinkMesh<double> knee(terrain::fcl_bridge::read_binary_stl<double>(
      core::data_file("models/unitree_g1/meshes/left_knee_link.STL")));

  core::Rng rng(2026);
  std::vector<core::Pose<double>> poses;
  for (int i = 0; i < count; ++i) {
    Vec3d p(rng.uniform(tile.obstacle.lo.x() - 0.3, tile.obstacle.hi.x()),
            rng.uniform(tile.origin.y() + 1.0, tile.origin.y() + tile.size.y() - 1.0), 0.0);
    p.z() = std::max(world.height_at(p.x(), p.y()), 0.0) + rng.uniform(0.15, 0.45);
    poses.push_back({p, core::quat_from_rpy(rng.uniform(-0.3, 0.3), rng.uniform(-0.8, 0.8),
                                            rng.uniform(-0.5, 0.5))});
  }
  std::vector<char> mesh_hit(poses.size()), capsule_hit(poses.size());
  std::vector<int> candidates;
  const auto capsule = [&](const core::Pose<double>& pose) {
    const Vec3d a = pose.transform(Vec3d(0, 0, -0.05)), b = pose.transform(Vec3d(0, 0, -0.26));
    const double reach = 0.105 + 0.04;
    const Vec3d c = 0.5 * (a + b);
    box_terrain.candidates(c.x() - reach, c.x() + reach, c.y() - reach, c.y() + reach,
                           candidates);
    for (const int bi : candidates) {
      const auto& box = box_terrain.boxes()[std::size_t(bi)];
      const double t = sim::segment_box_parameter(a, b, box);
      Vec3d n, q;
      if (sim::sphere_box(a + t * (b - a), 0.04, box, n, q) < 0) return true;
    }
    return false;
  };
  const auto timed = bench::paired_seconds_per_call(
      [&] {
        for (std::size_t i = 0; i < poses.size(); ++i)
          mesh_hit[i] = knee.collides(fcl_terrain, poses[i]);
        bench::keep(mesh_hit);
      },
      [&] {
        for (std::size_t i = 0; i < poses.size(); ++i) capsule_hit[i] = capsule(poses[i]);
        bench::keep(capsule_hit);
      });
  long both = 0, mesh_only = 0, capsule_only = 0;
  for (std::size_t i = 0; i < poses.size(); ++i) {
    both += mesh_hit[i] && capsule_hit[i];
    mesh_only += mesh_hit[i] && !capsule_hit[i];
    capsule_only += capsule_hit[i] && !mesh_hit[i];
  }
  const double n = double(poses.size());
  std::printf(
      "# %zu knee poses over the Easy flight (%zu boxes, %ld mesh triangles): both touch %ld, "
      "only the mesh %ld, only the capsule %ld\n"
      "# per query: mesh %.2f us, capsule %.3f us\n",
      poses.size(), world.boxes().size(), long(knee.triangles()), both, mesh_only, capsule_only,
      timed.a / n * 1e6, timed.b / n * 1e6);
  bench::report("terrain.knee_mesh", "FCL mesh collide vs shin capsule", timed.a / n,
                timed.b / n, "analytic_shin_capsule", "s", timed.ratio);
  return 0;
}
