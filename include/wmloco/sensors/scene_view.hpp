#pragma once
/// \file A picture of the robot on its terrain, for humans (rollout videos): a pinhole camera
/// ray-casts the terrain like the depth camera does, shades each hit by its height with a 1 m
/// checker on the ground and fog with distance, draws the sky where nothing is hit, and draws the
/// robot over it as world-frame primitives (capsules, spheres, boxes with lit faces) with a depth
/// test against the terrain.
///
/// Camera frame and pixels as in depth_camera.hpp: x forward along the optical axis, y left,
/// z up; pixel u runs right, v down, pixel (u, v) looks through its centre.

#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>
#include <optional>
#include <vector>

#include <wmloco/core/check.hpp>
#include <wmloco/core/eigen.hpp>
#include <wmloco/core/geometry.hpp>
#include <wmloco/core/image.hpp>
#include <wmloco/sensors/depth_camera.hpp>
#include <wmloco/terrain/concepts.hpp>

namespace wmloco::sensors {

/// The view's image and its shading.
struct SceneViewConfig {
  int width = 640;          ///< image width (px)
  int height = 360;         ///< image height (px)
  double hfov_deg = 60;     ///< horizontal field of view; the vertical follows the aspect
  double far = 40;          ///< farthest terrain drawn (m); beyond it is sky
  double height_lo = -0.6;  ///< terrain height drawn darkest (m)
  double height_hi = 0.9;   ///< terrain height drawn brightest (m)
};

/// What the view draws of the robot, in the world frame.
struct ScenePrimitive {
  enum class Kind { capsule, sphere, box } kind = Kind::sphere;
  Vec3<double> a = Vec3<double>::Zero();             ///< capsule end, sphere or box centre
  Vec3<double> b = Vec3<double>::Zero();             ///< capsule's other end
  double radius = 0;                                 ///< capsule / sphere radius (m)
  Mat3<double> rotation = Mat3<double>::Identity();  ///< box axes (columns) in the world
  Vec3<double> half_size = Vec3<double>::Zero();     ///< box half-extents (m)
  core::Rgb colour{200, 200, 200};
};

/// A camera pose at `eye` looking at `target`, its y axis level (no roll). \pre eye ≠ target,
/// and the view is not straight up or down.
inline core::Pose<double> look_at(const Vec3<double>& eye, const Vec3<double>& target) {
  const Vec3<double> x = (target - eye).normalized();
  const Vec3<double> left = Vec3<double>::UnitZ().cross(x);
  WMLOCO_REQUIRE(left.norm() > 1e-9,
                 "look_at: eye and target must differ and the view must not "
                 "be vertical");
  const Vec3<double> y = left.normalized();
  Mat3<double> r;
  r << x, y, x.cross(y);
  return {eye, Quat<double>(r)};
}

/// The renderer: one camera model, any number of frames.
class SceneView {
 public:
  explicit SceneView(const SceneViewConfig& config = {})
      : config_(config), camera_(camera_config(config)) {}

  const SceneViewConfig& config() const { return config_; }

  /// Pixel coordinates (u, v, continuous: a pixel's centre is at +0.5) and z-depth of the world
  /// point `p` seen from `camera`; nullopt when it is behind the camera.
  std::optional<Vec3<double>> project(const core::Pose<double>& camera,
                                      const Vec3<double>& p) const {
    const Vec3<double> c = camera.inverse_transform(p);
    if (c.x() <= 1e-6) return std::nullopt;
    return Vec3<double>(config_.width / 2.0 - camera_.fx() * c.y() / c.x(),
                        config_.height / 2.0 - camera_.fy() * c.z() / c.x(), c.x());
  }

  /// The picture of `world` and the robot's `primitives` from `camera` (world frame).
  template <class World>
  requires terrain::RayCastable<World, double> core::Image render(
      const World& world, const core::Pose<double>& camera,
      const std::vector<ScenePrimitive>& primitives)
  const {
    const int w = config_.width, h = config_.height;
    depth_.resize(std::size_t(w) * std::size_t(h));
    camera_.render_window(world, camera, 0, 0, w, h, depth_.data(), nullptr);
    core::Image image = core::Image::blank(w, h, 3);
    const Mat3<double> r = camera.rotation.toRotationMatrix();
    for (int v = 0; v < h; ++v)
      for (int u = 0; u < w; ++u) {
        const double d = depth_[std::size_t(v) * std::size_t(w) + std::size_t(u)];
        const core::Rgb sky = sky_at(v);
        if (d >= config_.far) {
          image.set(u, v, sky);
          continue;
        }
        const Vec3<double> hit = camera.position + r * camera_.direction(u, v) * d;
        image.set(u, v, mix(ground_at(hit), sky, std::pow(d / config_.far, 1.5)));
      }
    // far primitives first, so near ones cover them; each drawn dark and wide, then in colour
    std::vector<std::pair<double, const ScenePrimitive*>> order;
    for (const auto& p : primitives) {
      const auto c = project(camera, p.a);
      if (c) order.emplace_back(c->z(), &p);
    }
    std::sort(order.begin(), order.end(), [](auto& x, auto& y) { return x.first > y.first; });
    for (const bool outline : {true, false})
      for (const auto& [depth, p] : order) draw(image, camera, *p, outline);
    return image;
  }

 private:
  static DepthCameraConfig<double> camera_config(const SceneViewConfig& c) {
    WMLOCO_REQUIRE(c.width > 0 && c.height > 0, "SceneViewConfig: image ", c.width, " × ", c.height,
                   " must not be empty");
    WMLOCO_REQUIRE(c.far > 0, "SceneViewConfig.far must be > 0, got ", c.far);
    WMLOCO_REQUIRE(c.height_hi > c.height_lo, "SceneViewConfig: height_hi must be > height_lo");
    DepthCameraConfig<double> d;
    d.width = d.crop_width = c.width;
    d.height = d.crop_height = c.height;
    d.crop_u0 = d.crop_v0 = 0;
    d.hfov_deg = c.hfov_deg;
    const double to_rad = std::numbers::pi / 180;
    d.vfov_deg = 2 * std::atan(std::tan(c.hfov_deg * to_rad / 2) * c.height / c.width) / to_rad;
    d.near = 0.01;
    d.far = c.far;
    d.normalise = false;
    d.mount_position = Vec3<double>::Zero();
    d.mount_rpy = Vec3<double>::Zero();
    return d;
  }

  static core::Rgb mix(core::Rgb a, core::Rgb b, double t) {
    t = std::clamp(t, 0.0, 1.0);
    auto m = [t](std::uint8_t x, std::uint8_t y) {
      return static_cast<std::uint8_t>(std::lround(x * (1 - t) + y * t));
    };
    return {m(a.r, b.r), m(a.g, b.g), m(a.b, b.b)};
  }

  core::Rgb sky_at(int v) const {
    return mix(core::Rgb{150, 185, 225}, core::Rgb{225, 235, 245}, double(v) / config_.height);
  }

  // sand-coloured by height (low dark, high bright), a 1 m checker to show motion
  core::Rgb ground_at(const Vec3<double>& p) const {
    const double t = (p.z() - config_.height_lo) / (config_.height_hi - config_.height_lo);
    const core::Rgb base =
        mix(core::Rgb{110, 100, 85}, core::Rgb{235, 220, 190}, std::clamp(t, 0.0, 1.0));
    const bool odd = (long(std::floor(p.x())) + long(std::floor(p.y()))) & 1;
    return odd ? mix(base, core::Rgb{0, 0, 0}, 0.12) : base;
  }

  // a disc at world point c of world radius r, hidden where the terrain is nearer
  void disc(core::Image& image, const core::Pose<double>& camera, const Vec3<double>& c, double r,
            core::Rgb colour) const {
    const auto p = project(camera, c);
    if (!p) return;
    const int radius = std::max(1, int(std::lround(camera_.fx() * r / p->z())));
    const int u = int(std::floor(p->x())), v = int(std::floor(p->y()));
    for (int j = -radius; j <= radius; ++j)
      for (int i = -radius; i <= radius; ++i) {
        if (i * i + j * j > radius * radius || !image.inside(u + i, v + j)) continue;
        const double terrain =
            depth_[std::size_t(v + j) * std::size_t(config_.width) + std::size_t(u + i)];
        if (terrain + 0.02 < p->z() - r) continue;
        image.set(u + i, v + j, colour);
      }
  }

  // a capsule as discs along its axis, at about a pixel's spacing
  void capsule(core::Image& image, const core::Pose<double>& camera, const Vec3<double>& a,
               const Vec3<double>& b, double r, core::Rgb colour) const {
    const auto pa = project(camera, a), pb = project(camera, b);
    const double pixels = pa && pb ? (pa->head<2>() - pb->head<2>()).norm() : 1;
    const int n = std::clamp(int(std::ceil(pixels)), 1, 4096);
    for (int k = 0; k <= n; ++k) disc(image, camera, a + (b - a) * (double(k) / n), r, colour);
  }

  void draw(core::Image& image, const core::Pose<double>& camera, const ScenePrimitive& p,
            bool outline) const {
    // the outline pass draws every shape 1.5 px wider in a dark shade of its colour
    const auto centre = project(camera, p.a);
    const double grow = outline && centre ? 1.5 * centre->z() / camera_.fx() : 0;
    const core::Rgb colour = outline ? mix(p.colour, core::Rgb{0, 0, 0}, 0.6) : p.colour;
    using Kind = ScenePrimitive::Kind;
    if (p.kind == Kind::capsule) capsule(image, camera, p.a, p.b, p.radius + grow, colour);
    if (p.kind == Kind::sphere) disc(image, camera, p.a, p.radius + grow, colour);
    if (p.kind == Kind::box) box(image, camera, p, grow, colour, outline);
  }

  // a box as its faces towards the camera, each a filled quad shaded by its angle to the light
  void box(core::Image& image, const core::Pose<double>& camera, const ScenePrimitive& p,
           double grow, core::Rgb colour, bool outline) const {
    const Vec3<double> light = Vec3<double>(0.4, 0.3, 1).normalized();
    for (int axis = 0; axis < 3; ++axis)
      for (const double side : {-1.0, 1.0}) {
        const Vec3<double> normal = side * p.rotation.col(axis);
        const Vec3<double> centre = p.a + normal * (p.half_size[axis] + grow);
        if (normal.dot(centre - camera.position) >= 0) continue;  // faces away
        const int u_axis = (axis + 1) % 3, v_axis = (axis + 2) % 3;
        std::array<Vec3<double>, 4> quad;  // the face's corners, in order around it
        int k = 0;
        for (const auto& [su, sv] : {std::pair{-1, -1}, {1, -1}, {1, 1}, {-1, 1}}) {
          const auto c =
              project(camera, centre + p.rotation.col(u_axis) * su * (p.half_size[u_axis] + grow) +
                                  p.rotation.col(v_axis) * sv * (p.half_size[v_axis] + grow));
          if (!c) return;
          quad[std::size_t(k++)] = *c;
        }
        const double lit = outline ? 1 : 0.55 + 0.45 * std::max(0.0, normal.dot(light));
        fill_quad(image, quad, mix(core::Rgb{0, 0, 0}, colour, lit));
      }
  }

  // fills the convex quad `q` (pixel u, v and z-depth per corner), hidden where the terrain is
  // nearer than its nearest corner
  void fill_quad(core::Image& image, const std::array<Vec3<double>, 4>& q, core::Rgb colour) const {
    double u0 = q[0].x(), u1 = u0, v0 = q[0].y(), v1 = v0, z = q[0].z();
    for (const auto& c : q) {
      u0 = std::min(u0, c.x()), u1 = std::max(u1, c.x());
      v0 = std::min(v0, c.y()), v1 = std::max(v1, c.y());
      z = std::min(z, c.z());
    }
    // the sign of the quad's winding, so that "inside" is the same side of every edge
    const double area = (q[1].x() - q[0].x()) * (q[2].y() - q[0].y()) -
                        (q[1].y() - q[0].y()) * (q[2].x() - q[0].x());
    const int x_lo = std::max(0, int(std::floor(u0))), x_hi = std::min(image.width - 1, int(u1));
    const int y_lo = std::max(0, int(std::floor(v0))), y_hi = std::min(image.height - 1, int(v1));
    for (int y = y_lo; y <= y_hi; ++y)
      for (int x = x_lo; x <= x_hi; ++x) {
        const double px = x + 0.5, py = y + 0.5;
        bool inside = true;
        for (std::size_t e = 0; e < 4 && inside; ++e) {
          const auto& a = q[e];
          const auto& b = q[(e + 1) % 4];
          const double cross = (b.x() - a.x()) * (py - a.y()) - (b.y() - a.y()) * (px - a.x());
          inside = cross * area >= 0;
        }
        if (!inside) continue;
        if (depth_[std::size_t(y) * std::size_t(config_.width) + std::size_t(x)] + 0.02 < z)
          continue;
        image.set(x, y, colour);
      }
  }

  SceneViewConfig config_;
  DepthCamera<double> camera_;
  mutable std::vector<double> depth_;  // the last render's terrain z-depth per pixel
};

}  // namespace wmloco::sensors
