#pragma once
/// \file Reward zones: the plain geometry the terrain-specific reward terms are computed from
/// (WM-LOCO §2.2). World coordinates, metres. Made by the terrain generators, consumed by the
/// foot volume-point sensor and the rewards, which need not know anything else about terrain.

#include <vector>

#include <wmloco/core/geometry.hpp>

namespace wmloco::terrain {

/// A 2-D rectangle on flat ground beside a stair footprint (Z_bdry, Eq. r_bdry).
template <Scalar S>
struct BoundaryZone {
  core::Rect<S> rect;  ///< the tile's full lateral range × an x-strip flanking the footprint
  S ground_z = 0;      ///< height of the ground the rectangle lies on
};

/// A horizontal tread region R_k of the sequential stair-tread reward.
template <Scalar S>
struct TreadRegion {
  core::Rect<S> rect;  ///< the tread's top face in x, y
  S top_z = 0;         ///< height of the tread surface
  S depth = 0;         ///< ℓ_k: extent along the direction of travel (m)
  int order = 0;       ///< position in the sequence along the robot's heading (0 first)
};

/// The top face of one stepping stone.
template <Scalar S>
struct StoneTop {
  core::Rect<S> rect;     ///< the stone's top face
  core::Rect<S> plateau;  ///< the centre plateau that earns the centred-foothold shaping
  S top_z = 0;
  int lane = -1;  ///< 0: a left-foot lane, 1: a right-foot lane, −1: untagged
};

/// All reward zones of one tile (or of a whole grid, concatenated).
template <Scalar S>
struct Zones {
  std::vector<BoundaryZone<S>> boundary;  ///< Z_bdry
  std::vector<core::Aabb<S>> risers;      ///< Z_riser: cuboids over riser faces, top 4 cm excluded
  std::vector<TreadRegion<S>> treads;     ///< R_1, R_2, … in order
  std::vector<StoneTop<S>> stones;        ///< stone tops with lane tags
};

}  // namespace wmloco::terrain
