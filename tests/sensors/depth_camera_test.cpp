#include <cmath>
#include <numbers>
#include <vector>

#include <catch2/catch.hpp>

#include "box_world.hpp"
#include <wmloco/core/rng.hpp>
#include <wmloco/sensors/depth_camera.hpp>

using namespace wmloco;
using sensors::DepthCamera;
using sensors::DepthCameraConfig;
using Pose = core::Pose<double>;
using Box = core::Aabb<double>;

namespace {

// a camera sitting exactly at the torso origin, looking along the torso's +x
DepthCameraConfig<double> bare_config() {
  DepthCameraConfig<double> c;
  c.mount_position.setZero();
  c.mount_rpy.setZero();
  return c;
}

// a wall whose camera-facing side is the plane x = distance
test::BoxWorld<double> wall_at(double distance) {
  return {{Box{{distance, -50, -50}, {distance + 1, 50, 50}}}};
}

MatX<double> render_one(const DepthCamera<double>& cam, const test::BoxWorld<double>& world,
                        const Pose& torso, bool full) {
  core::ThreadPool pool(1);
  std::vector<Pose> poses{torso};
  MatX<double> out(full ? cam.full_pixels() : cam.crop_pixels(), 1);
  if (full) {
    sensors::render_full(cam, world, std::span<const Pose>(poses), out, pool);
  } else {
    sensors::render(cam, world, std::span<const Pose>(poses), out, pool);
  }
  return out;
}

}  // namespace

TEST_CASE("intrinsics follow from the D435 field of view", "[sensors][depth]") {
  const DepthCamera<double> cam;
  // Hiking in the Wild: square pixels, f ≈ 32.27 px for 64 × 36 at 89.51° × 58.29°
  CHECK(cam.fx() == Approx(32.27).margin(0.01));
  CHECK(cam.fy() == Approx(32.28).margin(0.01));
  CHECK(cam.crop_pixels() == 32 * 18);
  CHECK(cam.full_pixels() == 64 * 36);
  CHECK(2 * std::atan(32.0 / cam.fx()) * 180 / std::numbers::pi == Approx(89.51));
  CHECK(2 * std::atan(18.0 / cam.fy()) * 180 / std::numbers::pi == Approx(58.29));
  // pixel (0, 0) is the top-left: its ray points left (+y) and up (+z) through its centre
  CHECK(cam.direction(0, 0).x() == 1.0);
  CHECK(cam.direction(0, 0).y() == Approx(31.5 / cam.fx()));
  CHECK(cam.direction(0, 0).z() == Approx(17.5 / cam.fy()));
  CHECK(cam.direction(63, 35).y() == Approx(-31.5 / cam.fx()));
}

TEST_CASE("a wall at a known distance reads the same z-depth in every pixel", "[sensors][depth]") {
  auto cfg = bare_config();
  cfg.normalise = false;
  const DepthCamera<double> cam(cfg);
  const auto full = render_one(cam, wall_at(1.7), Pose{{0, 0, 1}, Quat<double>::Identity()}, true);
  for (Index i = 0; i < full.size(); ++i) CHECK(full(i) == Approx(1.7).epsilon(1e-12));
  // the ray length differs across the image; z-depth does not: the corner ray is longer
  CHECK(cam.direction(0, 0).norm() > 1.3);
  // normalised: d / far
  const DepthCamera<double> norm_cam(bare_config());
  const Pose raised{{0, 0, 1}, Quat<double>::Identity()};
  const auto n = render_one(norm_cam, wall_at(1.7), raised, false);
  for (Index i = 0; i < n.size(); ++i) CHECK(n(i) == Approx(1.7 / 2.5).epsilon(1e-12));
}

TEST_CASE("ground pixels match the analytic ray-plane depth", "[sensors][depth]") {
  // default mount: 48° down at (0.049, 0.01, 0.438) on an upright torso 0.3 m above the ground
  DepthCameraConfig<double> cfg;
  cfg.normalise = false;
  const DepthCamera<double> cam(cfg);
  const test::BoxWorld<double> ground{{Box{{-20, -20, -1}, {20, 20, 0}}}};
  const auto img = render_one(cam, ground, Pose{{0, 0, 0.3}, Quat<double>::Identity()}, false);
  const double h = 0.3 + 0.438, theta = 48 * std::numbers::pi / 180;
  const double fy = 18 / std::tan(58.29 / 2 * std::numbers::pi / 180);
  int checked = 0;
  for (int v = 0; v < 18; ++v)
    for (int u = 0; u < 32; ++u) {
      // pixel row v of the crop is row v + 18 of the image; its ray falls (v + 18.5 − 18)/fy
      // per unit of optical axis; pitched down by θ it descends sinθ + cosθ·that per unit
      const double slope = (v + 18 + 0.5 - 18) / fy;
      const double expected = h / (std::sin(theta) + std::cos(theta) * slope);
      CHECK(img(v * 32 + u) == Approx(std::clamp(expected, 0.1, 2.5)).epsilon(1e-9));
      ++checked;
    }
  CHECK(checked == 576);
}

TEST_CASE("a box in front fills exactly the pixels whose rays cross its face", "[sensors][depth]") {
  auto cfg = bare_config();
  cfg.normalise = false;
  const DepthCamera<double> cam(cfg);
  // face x = 1.2 spanning y ∈ [−0.3, 0.1], z ∈ [−0.2, 0.25] around a camera at the origin
  const test::BoxWorld<double> world{{Box{{1.2, -0.3, -0.2}, {1.6, 0.1, 0.25}}}};
  const auto img = render_one(cam, world, Pose{}, true);
  int hits = 0;
  for (int v = 0; v < 36; ++v)
    for (int u = 0; u < 64; ++u) {
      const double y = -(u + 0.5 - 32) / cam.fx() * 1.2, z = -(v + 0.5 - 18) / cam.fy() * 1.2;
      const bool hit = y >= -0.3 && y <= 0.1 && z >= -0.2 && z <= 0.25;
      hits += hit;
      CHECK(img(v * 64 + u) == Approx(hit ? 1.2 : 2.5).epsilon(1e-12));
    }
  CHECK(hits > 50);
  // frame convention: the box lies mostly to the right (−y) and above (+z), so it covers more
  // columns right of centre and more rows above the centre
  int right = 0, left = 0, up = 0, down = 0;
  for (int v = 0; v < 36; ++v)
    for (int u = 0; u < 64; ++u)
      if (img(v * 64 + u) < 2) {
        (u >= 32 ? right : left) += 1;
        (v < 18 ? up : down) += 1;
      }
  CHECK(right > left);
  CHECK(up > down);
}

TEST_CASE("clipping and normalisation at the bounds", "[sensors][depth]") {
  auto cfg = bare_config();
  const DepthCamera<double> cam(cfg);
  auto centre = [&](double distance, const DepthCamera<double>& c) {
    return render_one(c, wall_at(distance), Pose{}, false)(0);
  };
  CHECK(centre(1.25, cam) == Approx(0.5));
  CHECK(centre(2.5, cam) == Approx(1.0));
  CHECK(centre(3.0, cam) == 1.0);                              // beyond far: a miss, reads far
  CHECK(centre(0.1, cam) == Approx(0.1 / 2.5));                // at near: valid
  CHECK(centre(0.05, cam) == 1.0);                             // nearer than near: ignored → far
  CHECK(render_one(cam, {}, Pose{}, true).minCoeff() == 1.0);  // nothing at all
  cfg.near_hits = sensors::NearHits::clip;
  const DepthCamera<double> clip_cam(cfg);
  CHECK(centre(0.05, clip_cam) == Approx(0.1 / 2.5));
  cfg.normalise = false;
  const DepthCamera<double> metres(cfg);
  CHECK(centre(0.05, metres) == Approx(0.1));
  CHECK(centre(4.0, metres) == Approx(2.5));
  // every output lies in [near/far, 1]
  const test::BoxWorld<double> mixed{
      {Box{{0.02, -5, -5}, {0.03, -0.1, 5}}, Box{{0.7, 0, -5}, {0.8, 5, 5}}}};
  const auto img = render_one(cam, mixed, Pose{}, true);
  CHECK(img.minCoeff() >= 0.04 - 1e-12);
  CHECK(img.maxCoeff() <= 1.0);
}

TEST_CASE("casting only the crop equals cropping a full render", "[sensors][depth]") {
  core::Rng rng(7);
  test::BoxWorld<double> world{{Box{{-10, -10, -1}, {10, 10, 0}}}};
  for (int i = 0; i < 30; ++i) {
    const Vec3<double> c(rng.uniform(-1.0, 3.0), rng.uniform(-2.0, 2.0), rng.uniform(0.0, 0.3));
    const Vec3<double> s(rng.uniform(0.1, 0.6), rng.uniform(0.1, 0.6), rng.uniform(0.05, 0.4));
    world.boxes.push_back(Box::from_center_size(c, s));
  }
  const DepthCamera<double> cam;
  std::vector<Pose> poses;
  for (int e = 0; e < 9; ++e)
    poses.push_back({{rng.uniform(-0.5, 0.5), rng.uniform(-0.5, 0.5), 0.45},
                     core::quat_from_rpy(rng.uniform(-0.1, 0.1), rng.uniform(-0.1, 0.1),
                                         rng.uniform(-0.8, 0.8))});
  core::ThreadPool pool(2);
  MatX<double> full(cam.full_pixels(), 9), cropped(cam.crop_pixels(), 9),
      direct(cam.crop_pixels(), 9);
  sensors::render_full(cam, world, std::span<const Pose>(poses), full, pool);
  sensors::crop(cam, full, cropped);
  sensors::render(cam, world, std::span<const Pose>(poses), direct, pool);
  CHECK(direct == cropped);
  // the scene is not trivial: the crop sees a range of depths
  CHECK(direct.maxCoeff() - direct.minCoeff() > 0.3);
}

TEST_CASE("renders and their noise do not depend on the thread count", "[sensors][depth]") {
  DepthCameraConfig<float> cfg;
  cfg.noise_std = 0.01f;
  cfg.normalise = false;
  const DepthCamera<float> cam(cfg);
  const test::BoxWorld<float> ground{{core::Aabb<float>{{-20, -20, -1}, {20, 20, 0}}}};
  std::vector<core::Pose<float>> poses;
  for (int e = 0; e < 13; ++e)
    poses.push_back({{0.1f * float(e), 0, 0.3f}, Quat<float>::Identity()});
  auto run = [&](int threads, std::uint64_t seed) {
    core::ThreadPool pool(threads);
    core::Rng rng(seed);
    MatX<float> out(cam.crop_pixels(), 13);
    sensors::render(cam, ground, std::span<const core::Pose<float>>(poses), out, pool, rng);
    return out;
  };
  const MatX<float> one = run(1, 3), two = run(2, 3);
  CHECK(one == two);
  CHECK(run(2, 4) != one);
  // the noise is zero-mean with the configured spread
  DepthCameraConfig<float> clean_cfg = cfg;
  clean_cfg.noise_std = 0;
  const DepthCamera<float> clean(clean_cfg);
  core::ThreadPool pool(1);
  MatX<float> ref(cam.crop_pixels(), 13);
  sensors::render(clean, ground, std::span<const core::Pose<float>>(poses), ref, pool);
  const Eigen::ArrayXXf diff = (one - ref).array();
  const double mean = diff.mean();
  const double stddev = std::sqrt((diff - float(mean)).square().mean());
  CHECK(std::abs(mean) < 0.0015);
  CHECK(stddev == Approx(0.01).epsilon(0.08));
  // noise without an Rng is refused
  CHECK_THROWS_AS(
      sensors::render(cam, ground, std::span<const core::Pose<float>>(poses), ref, pool), Error);
}

TEST_CASE("bad camera configurations are refused naming the field", "[sensors][depth]") {
  using Catch::Matchers::Contains;
  auto bad = [](auto edit) {
    DepthCameraConfig<double> c;
    edit(c);
    return c;
  };
  CHECK_THROWS_WITH(DepthCamera<double>(bad([](auto& c) { c.width = 0; })),
                    Contains("width must be > 0, got 0"));
  CHECK_THROWS_WITH(DepthCamera<double>(bad([](auto& c) { c.height = 0; })),
                    Contains("height must be > 0, got 0"));
  CHECK_THROWS_WITH(DepthCamera<double>(bad([](auto& c) { c.crop_width = 80; })),
                    Contains("exceed the image width 64"));
  CHECK_THROWS_WITH(DepthCamera<double>(bad([](auto& c) { c.crop_height = 20; })),
                    Contains("exceed the image height 36"));
  CHECK_THROWS_WITH(DepthCamera<double>(bad([](auto& c) {
                      c.near = 3;
                      c.far = 2;
                    })),
                    Contains("near = 3, far = 2"));
  CHECK_THROWS_WITH(DepthCamera<double>(bad([](auto& c) { c.hfov_deg = 180; })),
                    Contains("hfov_deg"));
  CHECK_THROWS_AS(DepthCamera<double>(bad([](auto& c) { c.noise_std = -1; })), Error);
  // an output of the wrong shape
  const DepthCamera<double> cam;
  core::ThreadPool pool(1);
  std::vector<Pose> poses(2);
  MatX<double> wrong(cam.crop_pixels(), 3);
  CHECK_THROWS_AS(sensors::render(cam, wall_at(1), std::span<const Pose>(poses), wrong, pool),
                  Error);
}

TEST_CASE("the latency model delays images by whole steps and refills on reset",
          "[sensors][depth]") {
  sensors::DepthSensorConfig<double> cfg;
  cfg.camera = bare_config();
  cfg.camera.normalise = false;
  cfg.latency_steps = 2;
  sensors::DepthSensor<double> sensor(cfg, 2);
  CHECK(sensor.latency_steps() == 2);
  core::ThreadPool pool(1);
  core::Rng rng(1);
  MatX<double> out(sensor.camera().crop_pixels(), 2);
  // the robots walk towards the wall one step of 0.1 m at a time: the reading lags 2 steps
  auto poses_at = [](int t) {
    return std::vector<Pose>{Pose{{0.1 * t, 0, 0}, Quat<double>::Identity()},
                             Pose{{0.1 * t, 5, 0}, Quat<double>::Identity()}};
  };
  const auto wall = wall_at(2.0);
  std::vector<double> seen;
  for (int t = 0; t < 5; ++t) {
    const auto poses = poses_at(t);
    sensor.step(wall, std::span<const Pose>(poses), {}, out, pool, rng);
    seen.push_back(out(0, 0));
  }
  CHECK(seen[0] == Approx(2.0));  // the first image fills the delay line
  CHECK(seen[1] == Approx(2.0));
  CHECK(seen[2] == Approx(2.0));
  CHECK(seen[3] == Approx(1.9));
  CHECK(seen[4] == Approx(1.8));
  // env 1 resets at t = 5: it reads its own fresh image at once; env 0 keeps lagging
  const auto poses = poses_at(5);
  const std::vector<std::uint8_t> reset{0, 1};
  sensor.step(wall, std::span<const Pose>(poses), reset, out, pool, rng);
  CHECK(out(0, 0) == Approx(1.7));
  CHECK(out(0, 1) == Approx(1.5));
  sensors::DepthSensorConfig<double> bad;
  bad.latency_steps = -1;
  CHECK_THROWS_WITH(sensors::DepthSensor<double>(bad, 1),
                    Catch::Matchers::Contains("latency_steps must be >= 0, got -1"));
}
