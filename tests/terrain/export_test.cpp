#include <catch2/catch.hpp>
#include <cstdio>
#include <filesystem>
#include <sstream>
#include <string>

#include <wmloco/terrain/export.hpp>

using namespace wmloco;
using namespace wmloco::terrain;
using S = double;

namespace {

std::string load_error(const std::string& text) {
  try {
    world_from_json<S>(core::Json::parse(text));
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

// replaces the first occurrence of `from` in `text`
std::string patched(std::string text, const std::string& from, const std::string& to) {
  const auto at = text.find(from);
  REQUIRE(at != std::string::npos);
  return text.replace(at, from.size(), to);
}

void check_same(const Tile<S>& a, const Tile<S>& b) {
  CHECK(a.terrain_class == b.terrain_class);
  CHECK(a.row == b.row);
  CHECK(a.col == b.col);
  CHECK(a.seed == b.seed);
  CHECK(a.origin == b.origin);
  CHECK(a.spawn == b.spawn);
  CHECK(a.goal.x == b.goal.x);
  CHECK(a.params.riser == b.params.riser);
  CHECK(a.params.stone_gap == b.params.stone_gap);
  REQUIRE(a.boxes.size() == b.boxes.size());
  for (std::size_t i = 0; i < a.boxes.size(); ++i) {
    CHECK(a.boxes[i].lo == b.boxes[i].lo);
    CHECK(a.boxes[i].hi == b.boxes[i].hi);
  }
  REQUIRE(a.zones.risers.size() == b.zones.risers.size());
  for (std::size_t i = 0; i < a.zones.risers.size(); ++i)
    CHECK(a.zones.risers[i].hi == b.zones.risers[i].hi);
  REQUIRE(a.zones.treads.size() == b.zones.treads.size());
  for (std::size_t i = 0; i < a.zones.treads.size(); ++i) {
    CHECK(a.zones.treads[i].rect.lo == b.zones.treads[i].rect.lo);
    CHECK(a.zones.treads[i].depth == b.zones.treads[i].depth);
    CHECK(a.zones.treads[i].order == b.zones.treads[i].order);
  }
  REQUIRE(a.zones.stones.size() == b.zones.stones.size());
  for (std::size_t i = 0; i < a.zones.stones.size(); ++i) {
    CHECK(a.zones.stones[i].plateau.hi == b.zones.stones[i].plateau.hi);
    CHECK(a.zones.stones[i].lane == b.zones.stones[i].lane);
  }
  REQUIRE(a.zones.boundary.size() == b.zones.boundary.size());
  for (std::size_t i = 0; i < a.zones.boundary.size(); ++i)
    CHECK(a.zones.boundary[i].rect.hi == b.zones.boundary[i].rect.hi);
}

}  // namespace

TEST_CASE("JSON round trip gives back the same world, bit for bit", "[terrain][export]") {
  const World<S> w = make_grid_world(WorldConfig<S>{}, Split::train, 17);
  const std::string text = world_to_json(w).dump(2);
  const World<S> back = world_from_json<S>(core::Json::parse(text));
  REQUIRE(back.rows() == w.rows());
  REQUIRE(back.cols() == w.cols());
  for (std::size_t i = 0; i < w.tiles().size(); ++i) check_same(w.tiles()[i], back.tiles()[i]);
  CHECK(world_to_json(back).dump(2) == text);
  // and through a file
  const auto path = std::filesystem::temp_directory_path() / "wmloco_terrain_roundtrip.json";
  write_file(path.string(), text);
  const World<S> loaded = load_world_json<S>(path.string());
  CHECK(loaded.boxes().size() == w.boxes().size());
  std::filesystem::remove(path);
}

TEST_CASE("OBJ has 8 vertices and 12 outward triangles per box", "[terrain][export]") {
  const Tile<S> t = make_tier_tile(WorldConfig<S>{}, TerrainClass::stones, Tier::hard,
                                   Split::eval, 1);
  const std::string obj = to_obj(t.boxes);
  std::istringstream in(obj);
  std::vector<Vec3<S>> v;
  std::vector<std::array<std::size_t, 3>> f;
  std::string line;
  while (std::getline(in, line)) {
    std::istringstream l(line);
    std::string tag;
    l >> tag;
    if (tag == "v") {
      Vec3<S> p;
      l >> p.x() >> p.y() >> p.z();
      v.push_back(p);
    } else if (tag == "f") {
      std::array<std::size_t, 3> idx{};
      l >> idx[0] >> idx[1] >> idx[2];
      f.push_back(idx);
    }
  }
  REQUIRE(v.size() == 8 * t.boxes.size());
  REQUIRE(f.size() == 12 * t.boxes.size());
  for (std::size_t i = 0; i < f.size(); ++i) {
    const auto& b = t.boxes[i / 12];
    const Vec3<S> a = v[f[i][0] - 1], p1 = v[f[i][1] - 1], p2 = v[f[i][2] - 1];
    for (const auto& p : {a, p1, p2}) CHECK((p - b.lo).cwiseMin(b.hi - p).minCoeff() > -1e-6);
    const Vec3<S> n = (p1 - a).cross(p2 - a);
    const Vec3<S> c = (a + p1 + p2) / 3;
    CHECK(n.dot(c - b.center()) > 0);  // outward
  }
}

TEST_CASE("MJCF has one box geom per box with half sizes", "[terrain][export]") {
  const Tile<S> t = make_tier_tile(WorldConfig<S>{}, TerrainClass::stairs, Tier::easy,
                                   Split::eval, 1);
  const std::string xml = to_mjcf(t.boxes);
  std::size_t count = 0, at = 0;
  while ((at = xml.find("type=\"box\"", at)) != std::string::npos) {
    ++count;
    ++at;
  }
  CHECK(count == t.boxes.size());
  const auto& b = t.boxes[1];
  std::ostringstream want;
  want.precision(9);
  want << "size=\"" << b.size().x() / 2 << ' ' << b.size().y() / 2 << ' ' << b.size().z() / 2;
  CHECK(xml.find(want.str()) != std::string::npos);
  CHECK(xml.rfind("<mujoco model=\"wmloco_terrain\">", 0) == 0);
}

TEST_CASE("malformed JSON terrain is rejected naming the field", "[terrain][export][errors]") {
  const World<S> w = make_single_tile_world(
      make_tier_tile(WorldConfig<S>{}, TerrainClass::stairs, Tier::easy, Split::eval, 1));
  const std::string good = world_to_json(w).dump();
  CHECK(load_error(good).empty());
  CHECK_THAT(load_error(patched(good, "\"format\":\"wmloco.terrain\"", "\"format\":\"x\"")),
             Catch::Contains("terrain.format must be \"wmloco.terrain\", got \"x\""));
  CHECK_THAT(load_error(patched(good, "\"version\":1", "\"version\":2")),
             Catch::Contains("terrain.version must be 1, got 2"));
  CHECK_THAT(load_error(patched(good, "\"rows\":1", "\"rows\":2")),
             Catch::Contains("terrain.tiles must hold rows x cols = 2 x 1 tiles, got 1"));
  CHECK_THAT(load_error(patched(good, "\"class\":\"stairs\"", "\"class\":\"ramp\"")),
             Catch::Contains("got \"ramp\""));
  CHECK_THAT(load_error(patched(good, "\"class\":\"stairs\",", "")),
             Catch::Contains("missing field terrain.tiles[0].class"));
  CHECK_THAT(load_error(patched(good, "\"steps\":3", "\"steps\":\"3\"")),
             Catch::Contains("terrain.tiles[0].params.steps must be a number, got a string"));
  CHECK_THAT(load_error(patched(good, "\"boxes\":[[", "\"boxes\":[[1,")),
             Catch::Contains("terrain.tiles[0].boxes[0] must have 6 numbers, got 7"));
  const std::string stones = world_to_json(make_single_tile_world(make_tier_tile(
      WorldConfig<S>{}, TerrainClass::stones, Tier::easy, Split::eval, 1))).dump();
  CHECK_THAT(load_error(patched(stones, "\"lane\":0", "\"lane\":5")),
             Catch::Contains("terrain.tiles[0].zones.stones[0].lane must be -1, 0 or 1, got 5"));
  CHECK_THAT(load_error(patched(good, "\"seed\":\"", "\"seed\":\"-")),
             Catch::Contains("terrain.tiles[0].seed must be a decimal 64-bit unsigned"));
  CHECK_THAT(load_error(patched(good, "\"cell_size\":1,", "\"cell_size\":0,")),
             Catch::Contains("cell_size must be > 0, got 0"));
  // an inverted box in front of the others
  CHECK_THAT(load_error(patched(good, "\"boxes\":[[", "\"boxes\":[[9,0,0,1,1,1],[")),
             Catch::Contains("tiles[0].boxes[0] is inverted (lo > hi): [9, 0, 0, 1, 1, 1]"));
  CHECK_THAT(load_error(good.substr(0, good.size() / 2)), Catch::Contains("JSON parse error"));
  CHECK_THROWS_WITH(load_world_json<S>("/nonexistent/terrain.json"),
                    Catch::Contains("cannot open \"/nonexistent/terrain.json\""));
}

TEST_CASE("height map samples the terrain on a regular grid", "[terrain][export]") {
  const Tile<S> t = make_tier_tile(WorldConfig<S>{}, TerrainClass::stairs, Tier::hard,
                                   Split::eval, 2);
  const World<S> w = make_single_tile_world(t);
  const core::Rect<S> r{Vec2<S>(0, 0), Vec2<S>(8, 8)};
  const MatX<S> h = sample_heights(w, r, S(0.1));
  REQUIRE(h.rows() == 81);
  REQUIRE(h.cols() == 81);
  CHECK(h.maxCoeff() == Approx(5 * t.params.riser));  // the landing
  CHECK(h(0, 0) == 0.0);
  CHECK(h(40, 40) == w.height_at(4.0, 4.0));
  CHECK_THROWS_WITH(sample_heights(w, r, S(0)), Catch::Contains("step must be > 0, got 0"));
}

TEST_CASE("tile_index_at finds the tile under a point", "[terrain][world]") {
  const World<S> w = make_grid_world(WorldConfig<S>{}, Split::train, 2);
  CHECK(w.tile_index_at(0.5, 0.5) == 0);
  CHECK(w.tile_index_at(8.5, 0.5) == w.cols());      // row 1, col 0
  CHECK(w.tile_index_at(20.0, 17.0) == 2 * w.cols() + 2);
  CHECK(w.tile_index_at(-1, 0) == -1);
  CHECK(w.tile_index_at(81, 0) == -1);
}
