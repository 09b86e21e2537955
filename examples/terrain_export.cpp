// Writes a terrain tile (or the whole training grid) as JSON, OBJ or MJCF.
//
//   terrain_export --class stairs --tier easy --seed 3 --format json --out stairs.json
//   terrain_export --grid --seed 1 --format mjcf --out grid.xml
//   terrain_export --smoke     (every class and tier in every format into a temp dir, read back)
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>

#include <wmloco/terrain.hpp>

using namespace wmloco;
using S = double;

namespace {

void usage(std::FILE* to) {
  std::fprintf(to,
               "usage: terrain_export [options]\n"
               "  --class flat|stairs|gap|stones   terrain class (default stairs)\n"
               "  --tier easy|medium|hard|real|0..9 tier or generator row (default easy)\n"
               "  --seed N                         experiment seed (default 0)\n"
               "  --split train|eval               seed stream (default eval: held out)\n"
               "  --grid                           the whole 10-row training grid instead\n"
               "  --format json|obj|mjcf           output format (default json)\n"
               "  --out PATH                       output file (default: stdout)\n"
               "  --smoke                          write every class in every format to a temp\n"
               "                                   dir and read the JSON back\n"
               "  --help                           this text\n");
}

std::string render(const terrain::World<S>& w, const std::string& format) {
  if (format == "json") return terrain::world_to_json(w).dump(1) + "\n";
  if (format == "obj") return terrain::to_obj(w.boxes());
  if (format == "mjcf") return terrain::to_mjcf(w.boxes());
  throw Error("--format must be json, obj or mjcf, got \"" + format + "\"");
}

terrain::Tile<S> make(const terrain::WorldConfig<S>& cfg, terrain::TerrainClass cls,
                      const std::string& tier, terrain::Split split, std::uint64_t seed) {
  if (!tier.empty() && tier.find_first_not_of("0123456789-") == std::string::npos)
    return terrain::make_row_tile(cfg, cls, std::stoi(tier), split, seed);
  return terrain::make_tier_tile(cfg, cls, terrain::tier_from_name(tier), split, seed);
}

int smoke() {
  const auto dir = std::filesystem::temp_directory_path() / "wmloco_terrain_export_smoke";
  std::filesystem::create_directories(dir);
  const terrain::WorldConfig<S> cfg;
  int files = 0;
  for (const auto cls : terrain::all_classes) {
    for (const char* tier : {"easy", "medium", "hard", "real"}) {
      const auto w = terrain::make_single_tile_world(
          make(cfg, cls, tier, terrain::Split::eval, 3));
      const std::string stem = std::string(terrain::class_name(cls)) + "_" + tier;
      for (const char* fmt : {"json", "obj", "mjcf"}) {
        const std::string ext = std::string(fmt) == "mjcf" ? "xml" : fmt;
        terrain::write_file((dir / (stem + "." + ext)).string(), render(w, fmt));
        ++files;
      }
      const auto back = terrain::load_world_json<S>((dir / (stem + ".json")).string());
      if (back.boxes().size() != w.boxes().size() ||
          back.tile(0, 0).zones.treads.size() != w.tile(0, 0).zones.treads.size() ||
          back.tile(0, 0).spawn != w.tile(0, 0).spawn) {
        std::fprintf(stderr, "round trip of %s changed the terrain\n", stem.c_str());
        return 1;
      }
    }
  }
  const auto grid = terrain::make_grid_world(cfg, terrain::Split::train, 1);
  terrain::write_file((dir / "grid.json").string(), render(grid, "json"));
  const auto back = terrain::load_world_json<S>((dir / "grid.json").string());
  if (back.boxes().size() != grid.boxes().size()) {
    std::fprintf(stderr, "round trip of the grid changed the terrain\n");
    return 1;
  }
  std::printf("wrote %d files and read the JSON back in %s\n", files + 1, dir.string().c_str());
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  std::string cls = "stairs", tier = "easy", format = "json", out, split = "eval";
  std::uint64_t seed = 0;
  bool grid = false;
  try {
    for (int i = 1; i < argc; ++i) {
      const std::string a = argv[i];
      auto value = [&]() -> std::string {
        if (i + 1 >= argc) throw Error(a + " needs a value");
        return argv[++i];
      };
      if (a == "--smoke") return smoke();
      if (a == "--help") {
        usage(stdout);
        return 0;
      }
      if (a == "--class") cls = value();
      else if (a == "--tier") tier = value();
      else if (a == "--seed") seed = std::stoull(value());
      else if (a == "--split") split = value();
      else if (a == "--format") format = value();
      else if (a == "--out") out = value();
      else if (a == "--grid") grid = true;
      else {
        std::fprintf(stderr, "unknown option \"%s\"\n", a.c_str());
        usage(stderr);
        return 2;
      }
    }
    if (split != "train" && split != "eval")
      throw Error("--split must be train or eval, got \"" + split + "\"");
    const auto sp = split == "train" ? terrain::Split::train : terrain::Split::eval;
    const terrain::WorldConfig<S> cfg;
    const auto world = grid ? terrain::make_grid_world(cfg, sp, seed)
                            : terrain::make_single_tile_world(
                                  make(cfg, terrain::class_from_name(cls), tier, sp, seed));
    const std::string text = render(world, format);
    if (out.empty()) std::fputs(text.c_str(), stdout);
    else terrain::write_file(out, text);
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "terrain_export: %s\n", e.what());
    return 1;
  }
}
