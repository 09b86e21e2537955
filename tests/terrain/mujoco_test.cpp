// MuJoCo sees the same world as the analytic queries: the MJCF export loaded by MuJoCo and
// cast with mj_ray gives our ray-cast distances.
#ifdef WMLOCO_HAVE_MUJOCO
#include <catch2/catch.hpp>
#include <cmath>
#include <filesystem>
#include <mujoco/mujoco.h>

#include <wmloco/terrain/export.hpp>

using namespace wmloco;
using namespace wmloco::terrain;
using S = double;

TEST_CASE("MJCF export ray-casts in MuJoCo like the analytic terrain", "[terrain][mujoco]") {
  for (const TerrainClass cls : {TerrainClass::stairs, TerrainClass::stones}) {
    const World<S> w = make_single_tile_world(
        make_tier_tile(WorldConfig<S>{}, cls, Tier::medium, Split::eval, 6));
    const auto path = std::filesystem::temp_directory_path() /
                      (std::string("wmloco_terrain_") + class_name(cls) + ".xml");
    write_file(path.string(), to_mjcf(w.boxes()));
    char err[512] = "";
    mjModel* m = mj_loadXML(path.string().c_str(), nullptr, err, sizeof err);
    INFO(err);
    REQUIRE(m != nullptr);
    CHECK(m->ngeom == int(w.boxes().size()));
    mjData* d = mj_makeData(m);
    mj_forward(m, d);
    core::Rng rng(12);
    int hits = 0;
    for (int i = 0; i < 500; ++i) {
      const Vec3<S> o(rng.uniform<S>(0.5, 7.5), rng.uniform<S>(0.5, 7.5), rng.uniform<S>(1, 2));
      const Vec3<S> dir = Vec3<S>(rng.normal<S>(), rng.normal<S>(), -2).normalized();
      int geom = -1;
      const mjtNum t_mj = mj_ray(m, d, o.data(), dir.data(), nullptr, 1, -1, &geom);
      const S ours = w.raycast({o, dir}, 100);
      if (t_mj < 0) {
        CHECK(std::isinf(ours));
      } else {
        ++hits;
        CHECK(ours == Approx(t_mj).margin(1e-6));
      }
    }
    CHECK(hits > 400);
    mj_deleteData(d);
    mj_deleteModel(m);
    std::filesystem::remove(path);
  }
}
#endif
