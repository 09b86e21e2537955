#pragma once
/// \file A terrain world: a rows × cols grid of tiles (rows = difficulty levels, IsaacLab
/// layout: tile (row, col) has its low corner at (row·size_x, col·size_y)) or a single tile for
/// evaluation, with all boxes in one spatial index. Satisfies `RayCastable` and
/// `HeightQueryable`.

#include <cstdint>
#include <type_traits>
#include <vector>

#include <wmloco/core/check.hpp>
#include <wmloco/core/geometry.hpp>
#include <wmloco/core/rng.hpp>
#include <wmloco/terrain/concepts.hpp>
#include <wmloco/terrain/index.hpp>
#include <wmloco/terrain/levels.hpp>
#include <wmloco/terrain/tile.hpp>

namespace wmloco::terrain {

/// What a grid world is made of.
template <Scalar S>
struct WorldConfig {
  TileConfig<S> tile{};      ///< tile size and layout constants
  LevelConfig<S> levels{};   ///< difficulty laws; `levels.num_rows` rows
  std::vector<TerrainClass> columns = {TerrainClass::flat, TerrainClass::stairs,
                                       TerrainClass::gap, TerrainClass::stones};  ///< per column
  S cell_size = S(1.0);      ///< spatial-index cell edge (m); 1 m measured fastest for depth rays
};

/// Tiles, their boxes and the index over them.
template <Scalar S>
class World {
 public:
  World() = default;

  /// A world of `tiles` laid out as `rows` × `cols` (row-major); the boxes of every tile go into
  /// one index with cells of `cell_size`.
  World(std::vector<Tile<S>> tiles, int rows, int cols, S cell_size)
      : tiles_(std::move(tiles)), rows_(rows), cols_(cols) {
    WMLOCO_REQUIRE(rows >= 1 && cols >= 1, "world rows and cols must be >= 1, got ", rows, " x ",
                   cols);
    WMLOCO_REQUIRE(tiles_.size() == std::size_t(rows) * std::size_t(cols), "world of ", rows,
                   " x ", cols, " needs ", rows * cols, " tiles, got ", tiles_.size());
    for (const auto& t : tiles_) {
      boxes_.insert(boxes_.end(), t.boxes.begin(), t.boxes.end());
      append(zones_, t.zones);
    }
    index_.build(boxes_, cell_size);
  }

  int rows() const { return rows_; }
  int cols() const { return cols_; }
  const std::vector<Tile<S>>& tiles() const { return tiles_; }
  const Tile<S>& tile(int row, int col) const {
    WMLOCO_REQUIRE(row >= 0 && row < rows_ && col >= 0 && col < cols_, "tile (", row, ", ", col,
                   ") outside the ", rows_, " x ", cols_, " grid");
    return tiles_[std::size_t(row) * std::size_t(cols_) + std::size_t(col)];
  }
  /// The index into `tiles()` of the tile whose rectangle holds (x, y) (closed; the lower tile
  /// on a shared edge), or −1 off the grid.
  int tile_index_at(S x, S y) const {
    for (std::size_t i = 0; i < tiles_.size(); ++i) {
      if (tiles_[i].rect().contains(x, y)) return static_cast<int>(i);
    }
    return -1;
  }
  /// Every box of every tile.
  const std::vector<core::Aabb<S>>& boxes() const { return boxes_; }
  /// The zones of every tile, concatenated (tile order).
  const Zones<S>& zones() const { return zones_; }
  const BoxIndex<S>& index() const { return index_; }

  /// `RayCastable`: first t ∈ [0, t_max] on a solid, or +∞.
  S raycast(const core::Ray<S>& ray, S t_max) const { return index_.raycast(ray, t_max); }
  /// `HeightQueryable`: highest solid top at (x, y), or −∞ off the terrain.
  S height_at(S x, S y) const { return index_.height_at(x, y); }
  /// `height_at` of every column of `points` (rows x, y, …) into `out`, faster for clustered
  /// points (`BoxIndex::heights_at`).
  void heights_at(std::type_identity_t<Eigen::Ref<const MatX<S>>> points, S* out) const {
    index_.heights_at(points, out);
  }
  /// Whether p is in a solid.
  bool inside(const Vec3<S>& p) const { return index_.inside(p); }
  /// Signed distance to the solid (exact outside; inside, minus the deepest single-box depth).
  S signed_distance(const Vec3<S>& p) const { return index_.signed_distance(p); }

 private:
  static void append(Zones<S>& to, const Zones<S>& from) {
    to.boundary.insert(to.boundary.end(), from.boundary.begin(), from.boundary.end());
    to.risers.insert(to.risers.end(), from.risers.begin(), from.risers.end());
    to.treads.insert(to.treads.end(), from.treads.begin(), from.treads.end());
    to.stones.insert(to.stones.end(), from.stones.begin(), from.stones.end());
  }

  std::vector<Tile<S>> tiles_;
  int rows_ = 0;
  int cols_ = 0;
  std::vector<core::Aabb<S>> boxes_;
  Zones<S> zones_;
  BoxIndex<S> index_;
};

/// Tile (row, col) of a grid world: dimensions drawn in its row, generated from its instance
/// seed, so it does not depend on the other tiles.
template <Scalar S>
Tile<S> make_grid_tile(const WorldConfig<S>& cfg, Split split, std::uint64_t seed, int row,
                       int col) {
  require_row(cfg.levels, row);
  WMLOCO_REQUIRE(col >= 0 && col < int(cfg.columns.size()), "col must be in [0, ",
                 cfg.columns.size(), "), got ", col);
  const std::uint64_t inst = instance_seed(split, seed, row, col);
  core::Rng rng(inst);
  const TileParams<S> p = sample_params(cfg.levels, row, rng);
  const Vec2<S> origin(S(row) * cfg.tile.size_x, S(col) * cfg.tile.size_y);
  Tile<S> t = make_tile(cfg.tile, cfg.columns[std::size_t(col)], p, origin, rng);
  t.row = row;
  t.col = col;
  t.seed = inst;
  return t;
}

/// The training (or evaluation) grid: `cfg.levels.num_rows` rows × `cfg.columns.size()` cols.
template <Scalar S>
World<S> make_grid_world(const WorldConfig<S>& cfg, Split split, std::uint64_t seed) {
  validate(cfg.levels);
  WMLOCO_REQUIRE(!cfg.columns.empty(), "WorldConfig.columns must not be empty");
  const int rows = cfg.levels.num_rows, cols = int(cfg.columns.size());
  std::vector<Tile<S>> tiles;
  tiles.reserve(std::size_t(rows * cols));
  for (int r = 0; r < rows; ++r) {
    for (int c = 0; c < cols; ++c) tiles.push_back(make_grid_tile(cfg, split, seed, r, c));
  }
  return World<S>(std::move(tiles), rows, cols, cfg.cell_size);
}

/// A single tile of class `cls` at generator row `row` (or the real course when `tier` is
/// `Tier::real`), with its low corner at the origin: the evaluation world.
template <Scalar S>
Tile<S> make_row_tile(const WorldConfig<S>& cfg, TerrainClass cls, int row, Split split,
                      std::uint64_t seed) {
  require_row(cfg.levels, row);
  const std::uint64_t inst = instance_seed(split, seed, row, static_cast<int>(cls));
  core::Rng rng(inst);
  const TileParams<S> p = sample_params(cfg.levels, row, rng);
  const Vec2<S> origin = Vec2<S>::Zero();
  Tile<S> t = make_tile(cfg.tile, cls, p, origin, rng);
  t.row = row;
  t.col = 0;
  t.seed = inst;
  return t;
}

template <Scalar S>
Tile<S> make_tier_tile(const WorldConfig<S>& cfg, TerrainClass cls, Tier tier, Split split,
                       std::uint64_t seed) {
  if (tier != Tier::real) return make_row_tile(cfg, cls, tier_row(tier), split, seed);
  const std::uint64_t inst = instance_seed(split, seed, -1, static_cast<int>(cls));
  core::Rng rng(inst);
  const Vec2<S> origin = Vec2<S>::Zero();
  Tile<S> t = make_tile(cfg.tile, cls, real_course_params<S>(), origin, rng);
  t.row = -1;
  t.col = 0;
  t.seed = inst;
  return t;
}

/// A world holding one tile.
template <Scalar S>
World<S> make_single_tile_world(Tile<S> tile, S cell_size = S(1.0)) {
  std::vector<Tile<S>> tiles;
  tiles.push_back(std::move(tile));
  return World<S>(std::move(tiles), 1, 1, cell_size);
}

static_assert(RayCastable<World<float>, float> && HeightQueryable<World<float>, float>);
static_assert(RayCastable<World<double>, double> && HeightQueryable<World<double>, double>);

}  // namespace wmloco::terrain
