#pragma once
// The G1's knee meshes against the terrain, exactly (FCL): which knee link of env e touches the
// terrain, beside what the simulator's shin capsules report (a contact force on the link).

#include <array>
#include <string>

#include <wmloco/core/file.hpp>
#include <wmloco/env/concepts.hpp>
#include <wmloco/terrain/fcl/mesh.hpp>
#include <wmloco/terrain/world.hpp>

namespace wmloco::examples {

class KneeMeshes {
 public:
  static constexpr std::array<const char*, 2> links = {"left_knee_link", "right_knee_link"};

  template <env::RobotSim Sim>
  KneeMeshes(const terrain::World<double>& world, const Sim& sim)
      : terrain_(world.boxes()),
        meshes_{mesh_of(links[0]), mesh_of(links[1])} {
    for (std::size_t k = 0; k < 2; ++k) {
      body_[k] = env::body_index(sim, links[k]);
      WMLOCO_REQUIRE(body_[k] >= 0, "KneeMeshes: the simulator has no body '", links[k], "'");
    }
  }

  /// Whether knee link k (0 left, 1 right) of env e touches the terrain: its mesh, exactly.
  template <env::RobotSim Sim>
  bool mesh_touches(const Sim& sim, Index e, std::size_t k) {
    return meshes_[k].collides(terrain_, env::body_pose(sim, e, body_[k]));
  }
  /// Whether the simulator reports a contact force on knee link k of env e (its shin capsule).
  template <env::RobotSim Sim>
  bool simulator_touches(const Sim& sim, Index e, std::size_t k) const {
    return sim.contact_forces().col(e).segment(3 * body_[k], 3).norm() > 1.0;
  }

 private:
  static terrain::fcl_bridge::LinkMesh<double> mesh_of(const std::string& link) {
    return terrain::fcl_bridge::LinkMesh<double>(terrain::fcl_bridge::read_binary_stl<double>(
        core::data_file("models/unitree_g1/meshes/" + link + ".STL")));
  }

  terrain::fcl_bridge::FclTerrain<double> terrain_;
  std::array<terrain::fcl_bridge::LinkMesh<double>, 2> meshes_;
  std::array<Index, 2> body_{};
};

}  // namespace wmloco::examples
