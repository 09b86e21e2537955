#pragma once
/// \file The simulated head depth camera (WM-LOCO §2, an Intel RealSense D435 as configured by
/// Hiking in the Wild): a pinhole camera ray-cast against any `terrain::RayCastable` world,
/// batched over envs.
///
/// Frames. The mount frame (and camera frame) is x forward along the optical axis, y left,
/// z up, fixed on the torso by `mount_position` and `mount_rpy`. Pixel u runs right (towards
/// −y), v runs down (towards −z); pixel (u, v) looks through its centre (u + ½, v + ½), with
/// the principal point at the image centre (W/2, H/2) and focal lengths
/// fx = (W/2) / tan(hfov/2), fy = (H/2) / tan(vfov/2) (pixels; ≈ 32.27 and 32.28 by default).
///
/// Depth. Each pixel reads the z-depth of its first hit, the distance along the optical axis
/// (not the ray length): the ray direction is (1, −(u+½−W/2)/fx, −(v+½−H/2)/fy) in the camera
/// frame, so the cast's parameter t is the z-depth itself. A flat wall facing the camera reads
/// the same value in every pixel.
///
/// Pipeline per pixel: cast with t_max = far; a miss reads `far`; a hit nearer than `near` is
/// ignored and reads `far` as well (Hiking in the Wild drops such hits: the D435 returns no
/// depth there) or, with `NearHits::clip`, reads `near`; optional Gaussian noise is added to
/// hits; the result is clamped to [near, far] and, when `normalise`, divided by far, giving
/// d / 2.5 ∈ [0.04, 1] with the defaults (a miss or an ignored hit reads exactly 1).
///
/// Only the pixels that survive the crop are cast (the default crop, the bottom half and
/// central half of 64 × 36, is a quarter of the rays); `render_full` casts the whole image for
/// viewing. Output images are columns of a pixels × envs matrix, row-major inside a column:
/// pixel (u, v) of the crop sits at row v·crop_width + u.

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <numbers>
#include <span>
#include <type_traits>
#include <vector>

#include <wmloco/core/check.hpp>
#include <wmloco/core/eigen.hpp>
#include <wmloco/core/geometry.hpp>
#include <wmloco/core/rng.hpp>
#include <wmloco/core/thread_pool.hpp>
#include <wmloco/sensors/history.hpp>
#include <wmloco/terrain/concepts.hpp>
#include <wmloco/terrain/index.hpp>

namespace wmloco::sensors {

/// What a hit nearer than `DepthCameraConfig::near` reads.
enum class NearHits {
  ignore,  ///< as no return: the pixel reads `far` (Hiking in the Wild, the real D435)
  clip,    ///< clamped: the pixel reads `near`
};

/// The depth camera: intrinsics, crop, range, mount and the optional noise model. Defaults are
/// the paper's D435 settings (64 × 36, 89.5° × 58.3°, crop 32 × 18, 0.1–2.5 m, [0, 1]) with
/// Hiking in the Wild's exact FOV and G1 head mount.
template <Scalar S>
struct DepthCameraConfig {
  int width = 64;                         ///< rendered image width W (px)
  int height = 36;                        ///< rendered image height H (px)
  S hfov_deg = S(89.51);                  ///< horizontal field of view (degrees), in (0, 180)
  S vfov_deg = S(58.29);                  ///< vertical field of view (degrees), in (0, 180)
  int crop_u0 = 16;                       ///< first column kept (central half: (64 − 32) / 2)
  int crop_v0 = 18;                       ///< first row kept (bottom half: 36 − 18)
  int crop_width = 32;                    ///< columns kept (px)
  int crop_height = 18;                   ///< rows kept (px)
  S near = S(0.1);                        ///< nearest valid z-depth (m)
  S far = S(2.5);                         ///< farthest z-depth (m); misses read this
  NearHits near_hits = NearHits::ignore;  ///< what a hit nearer than `near` reads
  bool normalise = true;                  ///< output z-depth / far ∈ [0, 1] (else metres)
  /// camera origin in the torso frame (m): Hiking in the Wild's G1 head mount
  Vec3<S> mount_position = Vec3<S>(S(0.049), S(0.01), S(0.438));
  /// mount roll, pitch, yaw (rad) relative to the torso, R = Rz·Ry·Rx; positive pitch looks
  /// down (48° by default)
  Vec3<S> mount_rpy = Vec3<S>(S(0), S(48 * std::numbers::pi / 180), S(0));
  S noise_std = 0;  ///< std of additive Gaussian noise on hit depths (m); 0 = off
};

/// A validated camera with its rays precomputed. Immutable once built; share it across threads.
template <Scalar S>
class DepthCamera {
 public:
  using Config = DepthCameraConfig<S>;

  explicit DepthCamera(const Config& config = {}) : config_(config) {
    const Config& c = config_;
    WMLOCO_REQUIRE(c.width > 0, "DepthCameraConfig.width must be > 0, got ", c.width);
    WMLOCO_REQUIRE(c.height > 0, "DepthCameraConfig.height must be > 0, got ", c.height);
    WMLOCO_REQUIRE(c.hfov_deg > 0 && c.hfov_deg < 180,
                   "DepthCameraConfig.hfov_deg must be in (0, 180), got ", c.hfov_deg);
    WMLOCO_REQUIRE(c.vfov_deg > 0 && c.vfov_deg < 180,
                   "DepthCameraConfig.vfov_deg must be in (0, 180), got ", c.vfov_deg);
    WMLOCO_REQUIRE(c.crop_width > 0 && c.crop_height > 0,
                   "DepthCameraConfig crop must be non-empty, got crop_width = ", c.crop_width,
                   ", crop_height = ", c.crop_height);
    WMLOCO_REQUIRE(c.crop_u0 >= 0 && c.crop_u0 + c.crop_width <= c.width,
                   "DepthCameraConfig crop columns [", c.crop_u0, ", ", c.crop_u0 + c.crop_width,
                   ") exceed the image width ", c.width);
    WMLOCO_REQUIRE(c.crop_v0 >= 0 && c.crop_v0 + c.crop_height <= c.height,
                   "DepthCameraConfig crop rows [", c.crop_v0, ", ", c.crop_v0 + c.crop_height,
                   ") exceed the image height ", c.height);
    WMLOCO_REQUIRE(c.near >= 0 && c.near < c.far, "DepthCameraConfig clip range must satisfy ",
                   "0 <= near < far, got near = ", c.near, ", far = ", c.far);
    WMLOCO_REQUIRE(c.noise_std >= 0, "DepthCameraConfig.noise_std must be >= 0, got ", c.noise_std);
    const S to_rad = S(std::numbers::pi / 180);
    fx_ = S(c.width) / 2 / std::tan(c.hfov_deg * to_rad / 2);
    fy_ = S(c.height) / 2 / std::tan(c.vfov_deg * to_rad / 2);
    mount_ = {c.mount_position,
              core::quat_from_rpy(c.mount_rpy.x(), c.mount_rpy.y(), c.mount_rpy.z())};
    directions_.reserve(std::size_t(c.width) * std::size_t(c.height));
    for (int v = 0; v < c.height; ++v)
      for (int u = 0; u < c.width; ++u) directions_.push_back(direction(u, v));
  }

  const Config& config() const { return config_; }
  S fx() const { return fx_; }
  S fy() const { return fy_; }
  /// The mount: camera frame in the torso frame.
  const core::Pose<S>& mount() const { return mount_; }
  /// Pixels of one cropped image (crop_width · crop_height).
  Index crop_pixels() const { return Index(config_.crop_width) * config_.crop_height; }
  /// Pixels of one full image (width · height).
  Index full_pixels() const { return Index(config_.width) * config_.height; }

  /// Camera-frame direction through pixel (u, v) of the full image; its x component is 1, so
  /// a ray parameter along it is a z-depth.
  Vec3<S> direction(int u, int v) const {
    const S cu = S(config_.width) / 2, cv = S(config_.height) / 2;
    return {S(1), -(S(u) + S(0.5) - cu) / fx_, -(S(v) + S(0.5) - cv) / fy_};
  }

  /// Renders the window [u0, u0 + w) × [v0, v0 + h) of the full image seen from the camera
  /// pose `camera` (world frame) into `out` (h·w values, row-major). `rng` is used only when
  /// noise is on. A world with a box index (`terrain::BoxIndexed`) is rendered box by box
  /// (`first_hits_by_box`), any other by one ray cast per pixel; both give the same image.
  template <class World>
  requires terrain::RayCastable<World, S>
  void render_window(const World& world, const core::Pose<S>& camera, int u0, int v0, int w, int h,
                     S* out, core::Rng* rng) const {
    const Config& c = config_;
    const Mat3<S> rotation = camera.rotation.toRotationMatrix();
    if constexpr (terrain::BoxIndexed<World, S>) {
      first_hits_by_box(world.index(), camera.position, rotation, u0, v0, w, h, out);
    } else {
      core::Ray<S> ray{camera.position, Vec3<S>::UnitX()};
      for (int v = v0; v < v0 + h; ++v)
        for (int u = u0; u < u0 + w; ++u) {
          ray.direction = world_direction(rotation, u, v);
          out[(v - v0) * w + (u - u0)] = static_cast<S>(world.raycast(ray, c.far));
        }
    }
    const S scale = c.normalise ? S(1) / c.far : S(1);
    for (S* p = out; p != out + std::ptrdiff_t(w) * h; ++p) {
      S d = *p;
      if (!(d <= c.far)) {
        d = c.far;  // a miss (+inf)
      } else if (d < c.near) {
        d = c.near_hits == NearHits::ignore ? c.far : c.near;
      } else if (c.noise_std > 0) {
        d += c.noise_std * rng->template normal<S>();
      }
      d = std::clamp(d, c.near, c.far);
      *p = d * scale;
    }
  }

  /// The first-hit parameter t ∈ [0, far] (+∞ for none) of the ray through every pixel of the
  /// window, from the boxes of `index` (`o`, `rotation`: the camera's world pose; `t`: h·w values,
  /// row-major). The boxes in the view volume are gathered once; each is slab-tested against the
  /// pixels of its screen rectangle only, eight pixels at a time. Per pixel and box this is the
  /// arithmetic of `BoxIndex::raycast` on the same ray, so the result is the same, at a cost
  /// that follows the boxes' screen area instead of every ray walking the grid.
  void first_hits_by_box(const terrain::BoxIndex<S>& index, const Vec3<S>& o,
                         const Mat3<S>& rotation, int u0, int v0, int w, int h, S* t) const {
    using Lanes = typename terrain::BoxIndex<S>::Lanes;
    constexpr int L = terrain::BoxIndex<S>::lanes;
    constexpr S inf = std::numeric_limits<S>::infinity();
    const S far = config_.far;
    const int groups = (w + L - 1) / L;  // lane groups per window row
    // per row and group: the inverse direction x, y, z and the best t so far; padding lanes
    // repeat the row's last pixel. The inverses are divided eight at a time (one at a time,
    // they were half of the render).
    thread_local std::vector<Lanes> lanes;
    lanes.resize(std::size_t(h) * std::size_t(groups) * 4);
    for (int r = 0; r < h; ++r)
      for (int g = 0; g < groups; ++g) {
        Lanes* q = &lanes[(std::size_t(r) * std::size_t(groups) + std::size_t(g)) * 4];
        Vec3<S> d[L];
        for (int l = 0; l < L; ++l)
          d[l] = world_direction(rotation, u0 + std::min(g * L + l, w - 1), v0 + r);
        // built in registers: lanes stored one by one and loaded whole would stall the load
        static_assert(L == 8, "the lane initialiser below lists eight directions");
        for (int a = 0; a < 3; ++a)
          q[a] = S(1) / Lanes{d[0][a], d[1][a], d[2][a], d[3][a], d[4][a], d[5][a], d[6][a], d[7][a]};
        q[3] = Lanes{} + inf;
      }
    // the view volume's xy and z bounds: the apex and the far ends of the corner rays
    Vec3<S> lo = o, hi = o;
    for (const int v : {v0, v0 + h - 1})
      for (const int u : {u0, u0 + w - 1}) {
        const Vec3<S> p = o + far * world_direction(rotation, u, v);
        lo = lo.cwiseMin(p);
        hi = hi.cwiseMax(p);
      }
    const Mat3<S> to_camera = rotation.transpose();
    const S cu = S(config_.width) / 2 - S(0.5) - S(u0), cv = S(config_.height) / 2 - S(0.5) - S(v0);
    index.visit_rect_unique(lo.x(), hi.x(), lo.y(), hi.y(), [&](int, const auto& b) {
      if (b.hi[2] < lo.z() || b.lo[2] > hi.z()) return;
      // the corners in the camera frame: x is the z-depth, and the ray of window pixel u passes
      // through a point with −y/x = (u − cu) / fx (v: −z/x = (v − cv) / fy)
      S x_min = inf, x_max = -inf, pu_min = inf, pu_max = -inf, pv_min = inf, pv_max = -inf;
      bool in_front = true;
      for (int k = 0; k < 8; ++k) {
        const Vec3<S> c = to_camera * Vec3<S>((k & 1 ? b.hi[0] : b.lo[0]) - o.x(),
                                              (k & 2 ? b.hi[1] : b.lo[1]) - o.y(),
                                              (k & 4 ? b.hi[2] : b.lo[2]) - o.z());
        x_min = std::min(x_min, c.x());
        x_max = std::max(x_max, c.x());
        if (c.x() > S(1e-4)) {
          pu_min = std::min(pu_min, -c.y() / c.x());
          pu_max = std::max(pu_max, -c.y() / c.x());
          pv_min = std::min(pv_min, -c.z() / c.x());
          pv_max = std::max(pv_max, -c.z() / c.x());
        } else {
          in_front = false;  // the box reaches the camera plane: every pixel may see it
        }
      }
      if (x_min > far * S(1 + 1e-6) || x_max < S(0)) return;  // past the far plane or behind
      int ua = 0, ub = w - 1, va = 0, vb = h - 1;
      if (in_front) {  // the box's screen rectangle, one pixel wider each side for rounding
        ua = clamp_pixel(std::ceil(cu + fx_ * pu_min) - 1, w);
        ub = clamp_pixel(std::floor(cu + fx_ * pu_max) + 1, w);
        va = clamp_pixel(std::ceil(cv + fy_ * pv_min) - 1, h);
        vb = clamp_pixel(std::floor(cv + fy_ * pv_max) + 1, h);
        if (ub < 0 || ua >= w || vb < 0 || va >= h) return;
        ua = std::max(ua, 0), ub = std::min(ub, w - 1), va = std::max(va, 0),
        vb = std::min(vb, h - 1);
      }
      const S near_rel[3] = {b.lo[0] - o.x(), b.lo[1] - o.y(), b.lo[2] - o.z()};
      const S far_rel[3] = {b.hi[0] - o.x(), b.hi[1] - o.y(), b.hi[2] - o.z()};
      const Lanes zero = Lanes{} + S(0), far_lanes = zero + far;
      for (int r = va; r <= vb; ++r)
        for (int g = ua / L; g <= ub / L; ++g) {
          Lanes* q = &lanes[(std::size_t(r) * std::size_t(groups) + std::size_t(g)) * 4];
          // BoxIndex::raycast's slab test with the planes ordered per lane (the lanes' rays
          // differ in sign); NaN (0·∞) loses every comparison and keeps the running bound
          Lanes t_lo = zero, t_hi = q[3] < far_lanes ? q[3] : far_lanes;
          for (int a = 0; a < 3; ++a) {
            const Lanes t0 = near_rel[a] * q[a], t1 = far_rel[a] * q[a];
            const Lanes tn = t0 > t1 ? t1 : t0, tf = t0 > t1 ? t0 : t1;
            t_lo = tn > t_lo ? tn : t_lo;
            t_hi = tf < t_hi ? tf : t_hi;
          }
          q[3] = t_lo <= t_hi ? t_lo : q[3];
        }
    });
    for (int r = 0; r < h; ++r)
      for (int u = 0; u < w; ++u)
        t[r * w + u] =
            lanes[(std::size_t(r) * std::size_t(groups) + std::size_t(u / L)) * 4 + 3][u % L];
  }

 private:
  // world-frame direction of pixel (u, v)'s ray for a camera rotation (both render paths use it,
  // so both cast the same rays)
  Vec3<S> world_direction(const Mat3<S>& rotation, int u, int v) const {
    return rotation * directions_[std::size_t(v) * std::size_t(config_.width) + std::size_t(u)];
  }
  // a pixel coordinate clamped to [−1, n] before the cast (huge or infinite values must not
  // overflow int)
  static int clamp_pixel(S f, int n) { return f >= 0 ? (f < S(n) ? static_cast<int>(f) : n) : -1; }

  Config config_;
  S fx_ = 0, fy_ = 0;
  core::Pose<S> mount_;
  std::vector<Vec3<S>> directions_;  // W·H camera-frame directions, row-major, x component 1
};

namespace detail {

template <Scalar S, class World>
void render_batch(const DepthCamera<S>& camera, const World& world,
                  std::span<const core::Pose<S>> torso, bool full,
                  std::type_identity_t<MatRef<S>> out, core::ThreadPool& pool, core::Rng* rng) {
  const auto& c = camera.config();
  const Index n = static_cast<Index>(torso.size());
  const Index pixels = full ? camera.full_pixels() : camera.crop_pixels();
  WMLOCO_REQUIRE(out.rows() == pixels && out.cols() == n, "depth render: out must be ", pixels,
                 " × ", n, " (pixels × envs), got ", out.rows(), " × ", out.cols());
  WMLOCO_REQUIRE(c.noise_std == 0 || rng != nullptr, "depth render: noise_std = ", c.noise_std,
                 " needs an Rng");
  // one draw from the caller's stream keys this call; env e then uses its own child stream,
  // so the noise does not depend on how envs are cut over threads
  const std::uint64_t key = rng != nullptr ? rng->next_u64() : 0;
  const int u0 = full ? 0 : c.crop_u0, v0 = full ? 0 : c.crop_v0;
  const int w = full ? c.width : c.crop_width, h = full ? c.height : c.crop_height;
  pool.parallel_for_balanced(n, [&](Index begin, Index end, int) {
    for (Index e = begin; e < end; ++e) {
      core::Rng env_rng = core::Rng(key).split(static_cast<std::uint64_t>(e));
      const core::Pose<S> cam = torso[static_cast<std::size_t>(e)] * camera.mount();
      camera.render_window(world, cam, u0, v0, w, h, out.col(e).data(),
                           rng != nullptr ? &env_rng : nullptr);
    }
  });
}

}  // namespace detail

/// Renders the cropped depth image of every env: `torso` holds N torso poses (world frame),
/// `out` is crop_pixels × N (one image per column, row-major, see the file comment). Results
/// do not depend on the pool's thread count. Requires `noise_std == 0` (use the Rng overload).
template <Scalar S, class World>
requires terrain::RayCastable<World, S>
void render(const DepthCamera<S>& camera, const World& world, std::span<const core::Pose<S>> torso,
            std::type_identity_t<MatRef<S>> out, core::ThreadPool& pool) {
  detail::render_batch(camera, world, torso, false, out, pool, nullptr);
}

/// As `render`, with the noise model drawing from `rng` (one draw advances it per call; env e
/// uses a child stream, so results do not depend on the thread count).
template <Scalar S, class World>
requires terrain::RayCastable<World, S>
void render(const DepthCamera<S>& camera, const World& world, std::span<const core::Pose<S>> torso,
            std::type_identity_t<MatRef<S>> out, core::ThreadPool& pool, core::Rng& rng) {
  detail::render_batch(camera, world, torso, false, out, pool, &rng);
}

/// Renders the full width × height image of every env (`out`: full_pixels × N), for viewing
/// and for checking the crop; the observation pipeline uses `render`.
template <Scalar S, class World>
requires terrain::RayCastable<World, S>
void render_full(const DepthCamera<S>& camera, const World& world,
                 std::span<const core::Pose<S>> torso, std::type_identity_t<MatRef<S>> out,
                 core::ThreadPool& pool) {
  detail::render_batch(camera, world, torso, true, out, pool, nullptr);
}

/// Crops full images (full_pixels × N, as `render_full` writes them) to the configured window
/// (`out`: crop_pixels × N).
template <Scalar S>
void crop(const DepthCamera<S>& camera, const std::type_identity_t<ConstMatRef<S>>& full,
          std::type_identity_t<MatRef<S>> out) {
  const auto& c = camera.config();
  WMLOCO_REQUIRE(full.rows() == camera.full_pixels(), "crop: full images must have ",
                 camera.full_pixels(), " rows, got ", full.rows());
  WMLOCO_REQUIRE(out.rows() == camera.crop_pixels() && out.cols() == full.cols(),
                 "crop: out must be ", camera.crop_pixels(), " × ", full.cols(), ", got ",
                 out.rows(), " × ", out.cols());
  for (Index e = 0; e < full.cols(); ++e)
    for (int v = 0; v < c.crop_height; ++v)
      for (int u = 0; u < c.crop_width; ++u)
        out(Index(v) * c.crop_width + u, e) =
            full(Index(v + c.crop_v0) * c.width + u + c.crop_u0, e);
}

/// The camera with its optional latency model: what the policy reads at step t is the image
/// rendered at step t − latency_steps (a fixed delay, off by default).
template <Scalar S>
struct DepthSensorConfig {
  DepthCameraConfig<S> camera{};  ///< intrinsics, crop, range, mount, noise
  int latency_steps = 0;          ///< delay (control steps) between render and observation
};

/// A batch of depth cameras with their delay lines. After an env's reset the delay line is
/// filled with its first image, so a fresh episode never sees the previous one's images.
template <Scalar S>
class DepthSensor {
 public:
  DepthSensor(const DepthSensorConfig<S>& config, Index envs)
      : camera_(config.camera),
        delay_(camera_.crop_pixels(), validated_frames(config.latency_steps), envs),
        fresh_(camera_.crop_pixels(), envs) {}

  const DepthCamera<S>& camera() const { return camera_; }
  int latency_steps() const { return delay_.frames() - 1; }

  /// Renders this step's images (`torso`: N poses), pushes them through the delay line
  /// (`reset`: empty or N flags, as FrameHistory::push) and writes the delayed images to
  /// `out` (crop_pixels × N). `rng` drives the noise model when it is on.
  template <class World>
  requires terrain::RayCastable<World, S>
  void step(const World& world, std::span<const core::Pose<S>> torso,
            std::span<const std::uint8_t> reset, std::type_identity_t<MatRef<S>> out,
            core::ThreadPool& pool, core::Rng& rng) {
    detail::render_batch(camera_, world, torso, false, fresh_, pool, &rng);
    delay_.push(fresh_, reset);
    WMLOCO_REQUIRE(out.rows() == fresh_.rows() && out.cols() == fresh_.cols(),
                   "DepthSensor::step: out must be ", fresh_.rows(), " × ", fresh_.cols(), ", got ",
                   out.rows(), " × ", out.cols());
    out = delay_.oldest();
  }

 private:
  static int validated_frames(int latency_steps) {
    WMLOCO_REQUIRE(latency_steps >= 0, "DepthSensorConfig.latency_steps must be >= 0, got ",
                   latency_steps);
    return latency_steps + 1;
  }

  DepthCamera<S> camera_;
  FrameHistory<S> delay_;
  MatX<S> fresh_;
};

}  // namespace wmloco::sensors
