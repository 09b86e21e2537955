// What the robot sees. Generates one terrain tile (stairs by default), stands a G1 at the tile's
// spawn point and a second one 0.8 m before the obstacle, and writes
//   depth.png: per pose, the full 64 × 36 depth image (the crop outlined) and the 32 × 18 crop
//              the policy gets, both scaled up 8×; dark is near, bright is far / no return;
//   top.png:   the tile from above, height colour-coded, reward zones outlined (boundary red,
//              treads white, stones cyan, risers orange), both robots' foot points and the
//              ground footprint of their cropped depth rays.
//
// usage: depth_view [--class flat|stairs|gap|stones] [--tier easy|medium|hard|real]
//                   [--out DIR] [--config FILE] [--set key=value ...] [--smoke]
// --smoke writes into a fresh temporary directory and checks the images are plausible.

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include <wmloco/core/image.hpp>
#include <wmloco/sensors.hpp>
#include <wmloco/terrain.hpp>

#include "common/command_line.hpp"

using namespace wmloco;
using S = float;
using Pose = core::Pose<S>;

namespace {

constexpr const char* usage =
    "depth_view: one tile's depth image (full and cropped) and top view, for two G1 stances\n"
    "  --class flat|stairs|gap|stones  --tier easy|medium|hard|real  --out DIR  --smoke";

// the G1 standing upright facing +x at ground point (x, y, z): torso link ~0.8 m above the
// ground, feet 0.1 m either side of the centre line, ankles 3.5 cm up (sole on the ground)
struct Stance {
  Pose torso;
  std::vector<Pose> feet;
};
Stance stance_at(const Vec3<S>& ground) {
  const Quat<S> up = Quat<S>::Identity();
  return {
      {ground + Vec3<S>(0, 0, S(0.8)), up},
      {{ground + Vec3<S>(0, S(0.1), S(0.035)), up}, {ground + Vec3<S>(0, S(-0.1), S(0.035)), up}}};
}

int run(int argc, char** argv) {
  std::string cls_name = "stairs", tier_name = "medium", out_dir = ".";
  train::Settings s;
  examples::add_choice(s, "class", {"flat", "stairs", "gap", "stones"}, cls_name,
                       "terrain class of the tile");
  examples::add_choice(s, "tier", {"easy", "medium", "hard", "real"}, tier_name,
                       "evaluation tier of the tile");
  s.add("out", out_dir, "output directory");
  std::vector<std::string> switches;
  if (!examples::parse_command_line(argc, argv, s,
                                    {{"--class", "class"}, {"--tier", "tier"}, {"--out", "out"}},
                                    switches, {"--smoke"}, usage))
    return 0;
  const bool smoke = examples::has(switches, "--smoke");
  if (smoke) out_dir = examples::fresh_smoke_dir("depth_view");
  std::filesystem::create_directories(out_dir);

  // the terrain: one tile with its low corner at the origin
  const terrain::WorldConfig<S> wcfg;
  const auto tile =
      terrain::make_tier_tile(wcfg, terrain::class_from_name(cls_name),
                              terrain::tier_from_name(tier_name), terrain::Split::eval, 7);
  const auto world = terrain::make_single_tile_world(tile);

  // two robots: at the spawn point, and 0.8 m before the obstacle on the tile's centre line
  const S yc = tile.origin.y() + tile.size.y() / 2;
  const S x_before = tile.obstacle.lo.x() - S(0.8);
  std::vector<Stance> robots = {stance_at(tile.spawn),
                                stance_at({x_before, yc, world.height_at(x_before, yc)})};
  std::vector<Pose> torsos, feet;
  for (const auto& r : robots) {
    torsos.push_back(r.torso);
    feet.insert(feet.end(), r.feet.begin(), r.feet.end());
  }

  // depth: full images for viewing, and the crop the policy sees (cast on its own)
  const sensors::DepthCamera<S> camera;
  core::ThreadPool pool(2);
  const Index n = Index(robots.size());
  MatX<S> full(camera.full_pixels(), n), cropped(camera.crop_pixels(), n);
  sensors::render_full(camera, world, std::span<const Pose>(torsos), full, pool);
  sensors::render(camera, world, std::span<const Pose>(torsos), cropped, pool);

  const auto& cc = camera.config();
  const int scale = 8, pad = 8;
  const int row_h = cc.height * scale + pad;
  core::Image depth_png = core::Image::filled(cc.width * scale + cc.crop_width * scale + 3 * pad,
                                              int(n) * row_h + pad, core::Rgb{40, 40, 40});
  for (Index e = 0; e < n; ++e) {
    core::Image f = core::upscale(sensors::depth_image<S>(full.col(e), cc.width, cc.height), scale);
    core::draw_rect(f, cc.crop_u0 * scale, cc.crop_v0 * scale,
                    (cc.crop_u0 + cc.crop_width) * scale - 1,
                    (cc.crop_v0 + cc.crop_height) * scale - 1, core::Rgb{255, 60, 60});
    const core::Image c = core::upscale(
        sensors::depth_image<S>(cropped.col(e), cc.crop_width, cc.crop_height), scale);
    const int y0 = pad + int(e) * row_h;
    core::blit(depth_png, f, pad, y0);
    core::blit(depth_png, c, 2 * pad + cc.width * scale, y0 + (cc.height - cc.crop_height) * scale);
  }
  core::write_png(out_dir + "/depth.png", depth_png);

  // top view with zones, foot points and where the cropped depth rays land
  const sensors::TopViewMap<S> map{core::Rect<S>{tile.origin, tile.origin + tile.size}, S(0.01)};
  core::Image top = sensors::top_view(world, map, S(-0.3), S(0.8));
  for (const auto& z : tile.zones.treads)
    sensors::draw_world_rect(top, map, z.rect, core::Rgb{255, 255, 255});
  for (const auto& z : tile.zones.stones) {
    sensors::draw_world_rect(top, map, z.rect, core::Rgb{0, 220, 255});
    sensors::draw_world_rect(top, map, z.plateau, core::Rgb{0, 140, 200});
  }
  for (const auto& z : tile.zones.risers)
    sensors::draw_world_rect(top, map,
                             core::Rect<S>{z.lo.template head<2>(), z.hi.template head<2>()},
                             core::Rgb{255, 150, 0});
  for (const auto& z : tile.zones.boundary)
    sensors::draw_world_rect(top, map, z.rect, core::Rgb{255, 40, 40});
  for (Index e = 0; e < n; ++e) {
    const Pose cam = torsos[std::size_t(e)] * camera.mount();
    for (int v = cc.crop_v0; v < cc.crop_v0 + cc.crop_height; v += 2)
      for (int u = cc.crop_u0; u < cc.crop_u0 + cc.crop_width; u += 2) {
        const Vec3<S> dir = cam.rotation * camera.direction(u, v);
        const S d = cropped((v - cc.crop_v0) * cc.crop_width + (u - cc.crop_u0), e) * cc.far;
        if (d >= cc.far) continue;  // no return: nothing to mark
        const Vec3<S> hit = cam.position + d * dir;
        const auto [px, py] = map.pixel(hit.x(), hit.y());
        core::draw_dot(top, px, py, 1, core::Rgb{255, 0, 255});
      }
  }
  const sensors::FootPoints<S> grid;
  MatX<S> points(3, grid.points_per_foot() * Index(feet.size()));
  sensors::foot_points_world(grid, std::span<const Pose>(feet), points, pool);
  sensors::draw_world_points(top, map, points, 0, core::Rgb{0, 0, 0});
  core::write_png(out_dir + "/top.png", top);

  // what the sensors report for the two stances
  const sensors::ZoneIndex<S> zones({}, tile.zones);
  std::vector<sensors::FootZoneCounts> counts(feet.size());
  sensors::ZoneWorkspace ws(grid.points_per_foot(), pool.size());
  sensors::count_zones(zones, points, grid.points_per_foot(),
                       std::span<sensors::FootZoneCounts>(counts), ws, pool);
  std::printf("%s %s tile, seed %llu: %zu boxes; wrote %s/depth.png and %s/top.png\n",
              cls_name.c_str(), tier_name.c_str(), static_cast<unsigned long long>(tile.seed),
              tile.boxes.size(), out_dir.c_str(), out_dir.c_str());
  for (Index e = 0; e < n; ++e) {
    const auto& col = cropped.col(e);
    std::printf("robot %lld: crop depth min %.3f mean %.3f max %.3f (× 2.5 m)", (long long)e,
                double(col.minCoeff()), double(col.mean()), double(col.maxCoeff()));
    for (int s = 0; s < 2; ++s) {
      const auto& c = counts[std::size_t(2 * e + s)];
      std::printf("; %s foot: boundary %d riser %d tread %d stone %d", s == 0 ? "left" : "right",
                  c.boundary, c.riser, c.tread, c.stone);
    }
    std::printf("\n");
  }
  if (smoke) {
    // the crop is in range and both images were written
    WMLOCO_REQUIRE(cropped.minCoeff() >= cc.near / cc.far && cropped.maxCoeff() <= 1,
                   "smoke: depth outside [near/far, 1]");
    WMLOCO_REQUIRE(std::filesystem::file_size(out_dir + "/depth.png") > 1000 &&
                       std::filesystem::file_size(out_dir + "/top.png") > 1000,
                   "smoke: PNGs too small");
    std::filesystem::remove_all(out_dir);
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) { return examples::guarded_main("depth_view", argc, argv, run); }
