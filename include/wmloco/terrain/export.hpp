#pragma once
/// \file Terrain export: JSON (boxes, zones, spawn, goal; the schema is in docs/terrain.md) and
/// back, a triangle mesh (Wavefront OBJ, 12 triangles per box) and MJCF `<geom type="box">`s so
/// MuJoCo sees the same world. Loading checks every field and names the one that is wrong.

#include <charconv>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <wmloco/core/check.hpp>
#include <wmloco/core/json.hpp>
#include <wmloco/terrain/world.hpp>

namespace wmloco::terrain {

inline constexpr const char* json_format_name = "wmloco.terrain";
inline constexpr int json_format_version = 1;

namespace detail {

template <Scalar S>
core::Json vec(const Vec2<S>& v) {
  return core::Json(core::Json::Array{double(v.x()), double(v.y())});
}
template <Scalar S>
core::Json vec(const Vec3<S>& v) {
  return core::Json(core::Json::Array{double(v.x()), double(v.y()), double(v.z())});
}
template <Scalar S>
core::Json rect_json(const core::Rect<S>& r) {
  return core::Json(core::Json::Array{double(r.lo.x()), double(r.lo.y()), double(r.hi.x()),
                                      double(r.hi.y())});
}
template <Scalar S>
core::Json box_json(const core::Aabb<S>& b) {
  return core::Json(core::Json::Array{double(b.lo.x()), double(b.lo.y()), double(b.lo.z()),
                                      double(b.hi.x()), double(b.hi.y()), double(b.hi.z())});
}

inline std::vector<double> numbers(const core::Json& j, const std::string& field,
                                   std::size_t n) {
  const auto& a = j.as_array(field);
  WMLOCO_REQUIRE(a.size() == n, field, " must have ", n, " numbers, got ", a.size());
  std::vector<double> out;
  for (std::size_t i = 0; i < n; ++i) {
    const double x = a[i].as_number(field + "[" + std::to_string(i) + "]");
    WMLOCO_REQUIRE(std::isfinite(x), field, "[", i, "] must be finite, got ", x);
    out.push_back(x);
  }
  return out;
}
inline const core::Json& field(const core::Json& obj, const std::string& path,
                               const std::string& key) {
  const core::Json* v = obj.as_object(path).empty() ? nullptr : obj.find(key);
  WMLOCO_REQUIRE(v != nullptr, "missing field ", path, ".", key);
  return *v;
}
template <Scalar S>
S number(const core::Json& obj, const std::string& path, const std::string& key) {
  const double x = field(obj, path, key).as_number(path + "." + key);
  WMLOCO_REQUIRE(std::isfinite(x), path, ".", key, " must be finite, got ", x);
  return S(x);
}
inline int integer(const core::Json& obj, const std::string& path, const std::string& key) {
  return int(field(obj, path, key).as_int(path + "." + key));
}
template <Scalar S>
Vec2<S> vec2(const core::Json& j, const std::string& f) {
  const auto v = numbers(j, f, 2);
  return {S(v[0]), S(v[1])};
}
template <Scalar S>
Vec3<S> vec3(const core::Json& j, const std::string& f) {
  const auto v = numbers(j, f, 3);
  return {S(v[0]), S(v[1]), S(v[2])};
}
template <Scalar S>
core::Rect<S> rect_of(const core::Json& j, const std::string& f) {
  const auto v = numbers(j, f, 4);
  const core::Rect<S> r{Vec2<S>(S(v[0]), S(v[1])), Vec2<S>(S(v[2]), S(v[3]))};
  WMLOCO_REQUIRE(r.lo.x() <= r.hi.x() && r.lo.y() <= r.hi.y(), f,
                 " is inverted (lo > hi): [", v[0], ", ", v[1], ", ", v[2], ", ", v[3], "]");
  return r;
}
template <Scalar S>
core::Aabb<S> box_of(const core::Json& j, const std::string& f) {
  const auto v = numbers(j, f, 6);
  const core::Aabb<S> b{Vec3<S>(S(v[0]), S(v[1]), S(v[2])), Vec3<S>(S(v[3]), S(v[4]), S(v[5]))};
  WMLOCO_REQUIRE(!b.is_empty(), f, " is inverted (lo > hi): [", v[0], ", ", v[1], ", ", v[2],
                 ", ", v[3], ", ", v[4], ", ", v[5], "]");
  return b;
}

}  // namespace detail

/// One tile as a JSON object (see docs/terrain.md).
template <Scalar S>
core::Json tile_to_json(const Tile<S>& t) {
  using core::Json;
  using detail::box_json;
  using detail::rect_json;
  using detail::vec;
  Json j = Json::object();
  j.set("class", class_name(t.terrain_class));
  j.set("row", t.row);
  j.set("col", t.col);
  // 64-bit seeds do not fit a double: written as a decimal string
  j.set("seed", std::to_string(t.seed));
  j.set("origin", vec(t.origin));
  j.set("size", vec(t.size));
  Json p = Json::object();
  p.set("difficulty", double(t.params.difficulty));
  p.set("riser", double(t.params.riser));
  p.set("tread", double(t.params.tread));
  p.set("steps", t.params.steps);
  p.set("gap_width", double(t.params.gap_width));
  p.set("stone_edge", double(t.params.stone_edge));
  p.set("stone_gap", double(t.params.stone_gap));
  j.set("params", std::move(p));
  j.set("obstacle", rect_json(t.obstacle));
  j.set("spawn", vec(t.spawn));
  Json g = Json::object();
  g.set("x", double(t.goal.x));
  g.set("y_lo", double(t.goal.y_lo));
  g.set("y_hi", double(t.goal.y_hi));
  j.set("goal", std::move(g));
  Json boxes = Json::array();
  for (const auto& b : t.boxes) boxes.push_back(box_json(b));
  j.set("boxes", std::move(boxes));
  Json z = Json::object();
  Json bd = Json::array();
  for (const auto& b : t.zones.boundary) {
    Json e = Json::object();
    e.set("rect", rect_json(b.rect));
    e.set("ground_z", double(b.ground_z));
    bd.push_back(std::move(e));
  }
  z.set("boundary", std::move(bd));
  Json rs = Json::array();
  for (const auto& r : t.zones.risers) rs.push_back(box_json(r));
  z.set("risers", std::move(rs));
  Json tr = Json::array();
  for (const auto& r : t.zones.treads) {
    Json e = Json::object();
    e.set("rect", rect_json(r.rect));
    e.set("top_z", double(r.top_z));
    e.set("depth", double(r.depth));
    e.set("order", r.order);
    tr.push_back(std::move(e));
  }
  z.set("treads", std::move(tr));
  Json st = Json::array();
  for (const auto& s : t.zones.stones) {
    Json e = Json::object();
    e.set("rect", rect_json(s.rect));
    e.set("plateau", rect_json(s.plateau));
    e.set("top_z", double(s.top_z));
    e.set("lane", s.lane);
    st.push_back(std::move(e));
  }
  z.set("stones", std::move(st));
  j.set("zones", std::move(z));
  return j;
}

/// A world as a JSON document: format tag, version, grid shape, index cell size, tiles.
template <Scalar S>
core::Json world_to_json(const World<S>& w) {
  using core::Json;
  Json j = Json::object();
  j.set("format", json_format_name);
  j.set("version", json_format_version);
  j.set("rows", w.rows());
  j.set("cols", w.cols());
  j.set("cell_size", double(w.index().cell_size()));
  Json tiles = Json::array();
  for (const auto& t : w.tiles()) tiles.push_back(tile_to_json(t));
  j.set("tiles", std::move(tiles));
  return j;
}

/// A tile from its JSON object; `path` prefixes field names in error messages.
template <Scalar S>
Tile<S> tile_from_json(const core::Json& j, const std::string& path) {
  using namespace detail;
  Tile<S> t;
  t.terrain_class = class_from_name(field(j, path, "class").as_string(path + ".class"));
  t.row = integer(j, path, "row");
  t.col = integer(j, path, "col");
  {
    const std::string& s = field(j, path, "seed").as_string(path + ".seed");
    const auto r = std::from_chars(s.data(), s.data() + s.size(), t.seed);
    WMLOCO_REQUIRE(!s.empty() && r.ec == std::errc() && r.ptr == s.data() + s.size(), path,
                   ".seed must be a decimal 64-bit unsigned integer string, got \"", s, "\"");
  }
  t.origin = vec2<S>(field(j, path, "origin"), path + ".origin");
  t.size = vec2<S>(field(j, path, "size"), path + ".size");
  WMLOCO_REQUIRE(t.size.x() > 0 && t.size.y() > 0, path, ".size must be positive, got [",
                 t.size.x(), ", ", t.size.y(), "]");
  const std::string pp = path + ".params";
  const core::Json& p = field(j, path, "params");
  t.params.difficulty = number<S>(p, pp, "difficulty");
  t.params.riser = number<S>(p, pp, "riser");
  t.params.tread = number<S>(p, pp, "tread");
  t.params.steps = integer(p, pp, "steps");
  t.params.gap_width = number<S>(p, pp, "gap_width");
  t.params.stone_edge = number<S>(p, pp, "stone_edge");
  t.params.stone_gap = number<S>(p, pp, "stone_gap");
  t.obstacle = rect_of<S>(field(j, path, "obstacle"), path + ".obstacle");
  t.spawn = vec3<S>(field(j, path, "spawn"), path + ".spawn");
  const core::Json& g = field(j, path, "goal");
  t.goal = {number<S>(g, path + ".goal", "x"), number<S>(g, path + ".goal", "y_lo"),
            number<S>(g, path + ".goal", "y_hi")};
  const auto& boxes = field(j, path, "boxes").as_array(path + ".boxes");
  for (std::size_t i = 0; i < boxes.size(); ++i)
    t.boxes.push_back(box_of<S>(boxes[i], path + ".boxes[" + std::to_string(i) + "]"));
  const std::string zp = path + ".zones";
  const core::Json& z = field(j, path, "zones");
  const auto& bd = field(z, zp, "boundary").as_array(zp + ".boundary");
  for (std::size_t i = 0; i < bd.size(); ++i) {
    const std::string ep = zp + ".boundary[" + std::to_string(i) + "]";
    t.zones.boundary.push_back(
        {rect_of<S>(field(bd[i], ep, "rect"), ep + ".rect"), number<S>(bd[i], ep, "ground_z")});
  }
  const auto& rs = field(z, zp, "risers").as_array(zp + ".risers");
  for (std::size_t i = 0; i < rs.size(); ++i)
    t.zones.risers.push_back(box_of<S>(rs[i], zp + ".risers[" + std::to_string(i) + "]"));
  const auto& tr = field(z, zp, "treads").as_array(zp + ".treads");
  for (std::size_t i = 0; i < tr.size(); ++i) {
    const std::string ep = zp + ".treads[" + std::to_string(i) + "]";
    t.zones.treads.push_back({rect_of<S>(field(tr[i], ep, "rect"), ep + ".rect"),
                              number<S>(tr[i], ep, "top_z"), number<S>(tr[i], ep, "depth"),
                              integer(tr[i], ep, "order")});
  }
  const auto& st = field(z, zp, "stones").as_array(zp + ".stones");
  for (std::size_t i = 0; i < st.size(); ++i) {
    const std::string ep = zp + ".stones[" + std::to_string(i) + "]";
    const int lane = integer(st[i], ep, "lane");
    WMLOCO_REQUIRE(lane >= -1 && lane <= 1, ep, ".lane must be -1, 0 or 1, got ", lane);
    t.zones.stones.push_back({rect_of<S>(field(st[i], ep, "rect"), ep + ".rect"),
                              rect_of<S>(field(st[i], ep, "plateau"), ep + ".plateau"),
                              number<S>(st[i], ep, "top_z"), lane});
  }
  return t;
}

/// A world from a JSON document made by `world_to_json`.
template <Scalar S>
World<S> world_from_json(const core::Json& j) {
  using namespace detail;
  const std::string fmt = field(j, "terrain", "format").as_string("terrain.format");
  WMLOCO_REQUIRE(fmt == json_format_name, "terrain.format must be \"", json_format_name,
                 "\", got \"", fmt, "\"");
  const int version = integer(j, "terrain", "version");
  WMLOCO_REQUIRE(version == json_format_version, "terrain.version must be ",
                 json_format_version, ", got ", version);
  const int rows = integer(j, "terrain", "rows"), cols = integer(j, "terrain", "cols");
  const S cell = number<S>(j, "terrain", "cell_size");
  const auto& arr = field(j, "terrain", "tiles").as_array("terrain.tiles");
  WMLOCO_REQUIRE(rows >= 1 && cols >= 1 && arr.size() == std::size_t(rows) * std::size_t(cols),
                 "terrain.tiles must hold rows x cols = ", rows, " x ", cols, " tiles, got ",
                 arr.size());
  std::vector<Tile<S>> tiles;
  for (std::size_t i = 0; i < arr.size(); ++i)
    tiles.push_back(tile_from_json<S>(arr[i], "terrain.tiles[" + std::to_string(i) + "]"));
  return World<S>(std::move(tiles), rows, cols, cell);
}

/// The boxes as a triangle mesh: 8 vertices and 12 outward-wound triangles per box.
template <Scalar S>
std::string to_obj(const std::vector<core::Aabb<S>>& boxes) {
  std::ostringstream out;
  out.precision(9);
  out << "# wmloco terrain: " << boxes.size() << " boxes, " << 12 * boxes.size()
      << " triangles\n";
  for (const auto& b : boxes) {
    for (int k = 0; k < 8; ++k) {
      out << "v " << (k & 1 ? b.hi.x() : b.lo.x()) << ' ' << (k & 2 ? b.hi.y() : b.lo.y()) << ' '
          << (k & 4 ? b.hi.z() : b.lo.z()) << '\n';
    }
  }
  // corner k has bits (x, y, z); each face as two counter-clockwise triangles seen from outside
  constexpr int faces[12][3] = {{0, 2, 3}, {0, 3, 1}, {4, 5, 7}, {4, 7, 6},  // z−, z+
                                {0, 1, 5}, {0, 5, 4}, {2, 6, 7}, {2, 7, 3},  // y−, y+
                                {0, 4, 6}, {0, 6, 2}, {1, 3, 7}, {1, 7, 5}};  // x−, x+
  for (std::size_t i = 0; i < boxes.size(); ++i) {
    const std::size_t base = 8 * i + 1;
    for (const auto& f : faces) {
      out << "f " << base + std::size_t(f[0]) << ' ' << base + std::size_t(f[1]) << ' '
          << base + std::size_t(f[2]) << '\n';
    }
  }
  return out.str();
}

/// The boxes as an MJCF model of static `<geom type="box">`s (size = half extents).
template <Scalar S>
std::string to_mjcf(const std::vector<core::Aabb<S>>& boxes,
                    const std::string& model = "wmloco_terrain") {
  std::ostringstream out;
  out.precision(9);
  out << "<mujoco model=\"" << model << "\">\n  <worldbody>\n";
  for (std::size_t i = 0; i < boxes.size(); ++i) {
    const Vec3<S> c = boxes[i].center(), h = boxes[i].size() / 2;
    out << "    <geom name=\"terrain_" << i << "\" type=\"box\" pos=\"" << c.x() << ' ' << c.y()
        << ' ' << c.z() << "\" size=\"" << h.x() << ' ' << h.y() << ' ' << h.z() << "\"/>\n";
  }
  out << "  </worldbody>\n</mujoco>\n";
  return out.str();
}

/// A height map of `region` sampled every `step` m (row i ↔ x = lo.x + i·step, col j ↔
/// y = lo.y + j·step, both ends included): the world's `height_at`, −∞ off the terrain. An
/// approximation for tools that want a grid; the boxes stay the reference.
template <Scalar S, class W>
  requires HeightQueryable<W, S>
MatX<S> sample_heights(const W& world, const core::Rect<S>& region, S step) {
  WMLOCO_REQUIRE(step > 0, "height-map step must be > 0, got ", step);
  WMLOCO_REQUIRE(region.lo.x() <= region.hi.x() && region.lo.y() <= region.hi.y(),
                 "height-map region is inverted: [", region.lo.transpose(), "] to [",
                 region.hi.transpose(), "]");
  const Index nx = Index(std::floor((region.hi.x() - region.lo.x()) / step + S(1e-6))) + 1;
  const Index ny = Index(std::floor((region.hi.y() - region.lo.y()) / step + S(1e-6))) + 1;
  MatX<S> h(nx, ny);
  for (Index j = 0; j < ny; ++j) {
    for (Index i = 0; i < nx; ++i)
      h(i, j) = world.height_at(region.lo.x() + S(i) * step, region.lo.y() + S(j) * step);
  }
  return h;
}

/// Writes `text` to `path`; throws naming the path when it cannot.
inline void write_file(const std::string& path, const std::string& text) {
  std::ofstream f(path, std::ios::binary);
  WMLOCO_REQUIRE(f.good(), "cannot open \"", path, "\" for writing");
  f << text;
  WMLOCO_REQUIRE(f.good(), "cannot write \"", path, "\"");
}
/// The whole of file `path`; throws naming the path when it cannot be read.
inline std::string read_file(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  WMLOCO_REQUIRE(f.good(), "cannot open \"", path, "\" for reading");
  std::ostringstream s;
  s << f.rdbuf();
  return s.str();
}

/// Loads a world from a JSON file.
template <Scalar S>
World<S> load_world_json(const std::string& path) {
  return world_from_json<S>(core::Json::parse(read_file(path)));
}

}  // namespace wmloco::terrain
