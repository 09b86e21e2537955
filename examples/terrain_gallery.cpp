// Every evaluation terrain at a glance. For each class (flat, stairs, gap, stones) and tier
// (easy, medium, hard, real) it generates the evaluation tile, stands the camera at the spawn
// pose (torso 0.8 m above the spawn point, facing +x, D435 defaults) and writes
//   <class>_<tier>.png: the tile from above (height colour-coded, spawn marked magenta, the goal
//                       line green) with the full 64 × 36 depth image from the spawn beside it
//                       (scaled up 4×, the policy's crop outlined red; dark is near);
//   index.png:          all sixteen pictures in a grid, rows = classes, columns = tiers;
//   index.md:           the list of files with each tile's box count and crop depth range.
//
// usage: terrain_gallery [--out DIR] [--seed S] [--config FILE] [--set key=value ...] [--smoke]
// --smoke writes into a fresh temporary directory, checks the images and removes them.

#include <algorithm>
#include <cctype>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <wmloco/core/image.hpp>
#include <wmloco/sensors.hpp>
#include <wmloco/terrain.hpp>
#include <wmloco/train/plot.hpp>

#include "common/command_line.hpp"

using namespace wmloco;
using S = float;
using Pose = core::Pose<S>;

namespace {

constexpr terrain::Tier all_tiers[] = {terrain::Tier::easy, terrain::Tier::medium,
                                       terrain::Tier::hard, terrain::Tier::real};

constexpr const char* usage =
    "terrain_gallery: every evaluation class and tier as a top view beside the spawn's depth\n"
    "  --out DIR  --seed S  --smoke";

std::string upper(std::string s) {
  for (auto& c : s) c = char(std::toupper(static_cast<unsigned char>(c)));
  return s;
}

int run(int argc, char** argv) {
  std::string out_dir = "terrain_gallery";
  std::uint64_t seed = 7;
  train::Settings s;
  s.add("out", out_dir, "output directory");
  s.add("seed", seed, "experiment seed of the evaluation tiles");
  std::vector<std::string> switches;
  if (!examples::parse_command_line(argc, argv, s, {{"--out", "out"}, {"--seed", "seed"}}, switches,
                                    {"--smoke"}, usage))
    return 0;
  const bool smoke = examples::has(switches, "--smoke");
  if (smoke) out_dir = examples::fresh_smoke_dir("terrain_gallery");
  std::filesystem::create_directories(out_dir);

  const terrain::WorldConfig<S> wcfg;
  const sensors::DepthCamera<S> camera;
  const auto& cc = camera.config();
  core::ThreadPool pool(2);
  const int scale = 4, pad = 8, label_h = 20;
  const core::Rgb grey{40, 40, 40}, white{255, 255, 255};

  std::vector<core::Image> pictures;
  std::ofstream md(out_dir + "/index.md");
  md << "# Evaluation terrain gallery (seed " << seed << ")\n\n"
     << "Top view (height colour-coded, spawn magenta, goal line green) and the depth image "
        "from the spawn (crop outlined red; dark is near).\n\n"
     << "| class | tier | file | boxes | crop depth min / mean / max (× far) |\n"
     << "|---|---|---|---|---|\n";
  for (const auto cls : terrain::all_classes)
    for (const auto tier : all_tiers) {
      const auto tile = terrain::make_tier_tile(wcfg, cls, tier, terrain::Split::eval, seed);
      const auto world = terrain::make_single_tile_world(tile);

      const Pose torso{tile.spawn + Vec3<S>(0, 0, S(0.8)), Quat<S>::Identity()};
      MatX<S> full(camera.full_pixels(), 1), crop(camera.crop_pixels(), 1);
      sensors::render_full(camera, world, std::span<const Pose>(&torso, 1), full, pool);
      sensors::render(camera, world, std::span<const Pose>(&torso, 1), crop, pool);

      const sensors::TopViewMap<S> map{tile.rect(), S(0.02)};
      core::Image top = sensors::top_view(world, map, S(-0.3), S(0.8));
      const auto [sx, sy] = map.pixel(tile.spawn.x(), tile.spawn.y());
      core::draw_dot(top, sx, sy, 4, core::Rgb{255, 0, 255});
      const auto [gx, gy_hi] = map.pixel(tile.goal.x, tile.goal.y_hi);
      const auto [gx_lo, gy_lo] = map.pixel(tile.goal.x, tile.goal.y_lo);
      core::draw_line(top, gx, gy_hi, gx_lo, gy_lo, core::Rgb{0, 220, 0});

      core::Image depth =
          core::upscale(sensors::depth_image<S>(full.col(0), cc.width, cc.height), scale);
      core::draw_rect(depth, cc.crop_u0 * scale, cc.crop_v0 * scale,
                      (cc.crop_u0 + cc.crop_width) * scale - 1,
                      (cc.crop_v0 + cc.crop_height) * scale - 1, core::Rgb{255, 60, 60});

      core::Image pic =
          core::Image::filled(top.width + depth.width + 3 * pad,
                              std::max(top.height, depth.height) + label_h + 2 * pad, grey);
      const std::string name =
          std::string(terrain::class_name(cls)) + "_" + terrain::tier_name(tier);
      train::draw_text(pic, pad, pad, upper(name), white);
      core::blit(pic, top, pad, pad + label_h);
      core::blit(pic, depth, 2 * pad + top.width, pad + label_h);
      core::write_png(out_dir + "/" + name + ".png", pic);
      pictures.push_back(pic);

      const auto c = crop.col(0);
      char row[256];
      std::snprintf(row, sizeof row, "| %s | %s | [%s.png](%s.png) | %zu | %.3f / %.3f / %.3f |\n",
                    terrain::class_name(cls), terrain::tier_name(tier), name.c_str(), name.c_str(),
                    tile.boxes.size(), double(c.minCoeff()), double(c.mean()),
                    double(c.maxCoeff()));
      md << row;
      std::printf("%s", row);

      if (smoke) {
        WMLOCO_REQUIRE(c.minCoeff() >= cc.near / cc.far && c.maxCoeff() <= 1, "smoke: ", name,
                       " crop depth outside [near/far, 1]");
        // the spawn stands on ground, so part of the view must return before the far plane
        WMLOCO_REQUIRE(c.minCoeff() < 1, "smoke: ", name, " crop sees nothing");
      }
    }
  md.close();

  // the grid: one row per class, one column per tier
  const int cols = int(std::size(all_tiers)), rows = int(pictures.size()) / cols;
  const int cw = pictures[0].width, ch = pictures[0].height;
  core::Image index = core::Image::filled(cols * cw, rows * ch, grey);
  for (int i = 0; i < int(pictures.size()); ++i)
    core::blit(index, pictures[std::size_t(i)], (i % cols) * cw, (i / cols) * ch);
  core::write_png(out_dir + "/index.png", index);
  std::printf("wrote %zu tile pictures, index.png and index.md to %s\n", pictures.size(),
              out_dir.c_str());

  if (smoke) {
    WMLOCO_REQUIRE(pictures.size() == 16, "smoke: expected 16 pictures, got ", pictures.size());
    WMLOCO_REQUIRE(std::filesystem::file_size(out_dir + "/index.png") > 10000 &&
                       std::filesystem::file_size(out_dir + "/stairs_hard.png") > 1000,
                   "smoke: PNGs too small");
    std::filesystem::remove_all(out_dir);
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  return examples::guarded_main("terrain_gallery", argc, argv, run);
}
