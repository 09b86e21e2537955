#include <cmath>
#include <sstream>

#include <catch2/catch.hpp>

#include <wmloco/amp/motion.hpp>

using namespace wmloco;

namespace {
std::string csv_with(const std::string& body) {
  return "# wmloco-motion v1\n# fps: "
         "10\nroot_x,root_y,root_z,root_qw,root_qx,root_qy,root_qz,j0\n" +
         body;
}
std::string error_of(const std::string& text) {
  std::istringstream in(text);
  try {
    amp::parse_motion_csv(in, "clip.csv");
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}
}  // namespace

TEST_CASE("a written clip parses back to the same frames", "[amp][motion]") {
  const auto clip = amp::make_walking_clip();
  std::stringstream io;
  amp::write_motion_csv(clip, io);
  const auto back = amp::parse_motion_csv(io);
  CHECK(back.fps == clip.fps);
  CHECK(back.joint_names == clip.joint_names);
  REQUIRE(back.frames() == clip.frames());
  CHECK((back.joint_position - clip.joint_position).cwiseAbs().maxCoeff() < 1e-8);
  CHECK((back.root_position - clip.root_position).cwiseAbs().maxCoeff() < 1e-8);
}

TEST_CASE("parse errors name the line and the column", "[amp][motion]") {
  const std::string good = "0,0,0.8,1,0,0,0,0.1\n0,0,0.8,1,0,0,0,0.2\n";
  CHECK(error_of(csv_with(good + "0,0,0.8,1,0,0,0,abc\n")).find("clip.csv:6:8") !=
        std::string::npos);
  CHECK(error_of(csv_with(good + "0,0,0.8,1,0,0,0\n")).find("clip.csv:6:1: expected 8 values") !=
        std::string::npos);
  CHECK(error_of(csv_with(good + "0,0,0.8,2,0,0,0,0.1\n")).find("unit norm") != std::string::npos);
  CHECK(error_of("x,y\n").find("not a wmloco-motion v1 file") != std::string::npos);
  CHECK(error_of("# wmloco-motion v1\nroot_x,root_y,root_z,root_qw,root_qx,root_qy,root_qz,j\n" +
                 good + good)
            .find("missing '# fps") != std::string::npos);
  CHECK(error_of(csv_with(good)).find("at least 3 frames") != std::string::npos);
  CHECK(error_of(csv_with(good + "0,0,0.8,1,0,0,0,inf\n")).find("clip.csv:6:8") !=
        std::string::npos);
}

TEST_CASE("finite-difference velocities of an analytic clip", "[amp][motion]") {
  // root turning at 0.5 rad/s while moving forward in its own frame at 1 m/s; joint = sin(t)
  amp::MotionClip clip;
  clip.fps = 200;
  clip.joint_names = {"j"};
  const Index F = 401;
  clip.root_position.resize(3, F);
  clip.root_orientation.resize(4, F);
  clip.joint_position.resize(1, F);
  for (Index f = 0; f < F; ++f) {
    const double t = double(f) / clip.fps, yaw = 0.5 * t;
    clip.root_position.col(f) << 2 * std::sin(yaw), 2 * (1 - std::cos(yaw)), 0.8;  // r = v/ω
    clip.root_orientation.col(f) << std::cos(yaw / 2), 0, 0, std::sin(yaw / 2);
    clip.joint_position(0, f) = std::sin(t);
  }
  const auto k = amp::differentiate(clip);
  for (Index f : {Index(10), Index(200), Index(390)}) {
    const double t = double(f) / clip.fps;
    CHECK(k.base_linear_velocity(0, f) == Approx(1.0).margin(1e-4));
    CHECK(k.base_linear_velocity(1, f) == Approx(0.0).margin(1e-3));
    CHECK(k.base_angular_velocity(2, f) == Approx(0.5).margin(1e-6));
    CHECK(k.joint_velocity(0, f) == Approx(std::cos(t)).margin(1e-4));
  }
  const auto s = amp::amp_states(clip);
  CHECK(s.rows() == 2 * 1 + 6);
  CHECK(s(1, 200) == Approx(k.base_linear_velocity(0, 200)));
}

TEST_CASE("the procedural G1 walk is periodic, anti-phase and inside the joint ranges",
          "[amp][motion]") {
  const amp::WalkingClipConfig cfg;
  const auto clip = amp::make_walking_clip(cfg);
  CHECK(clip.joints() == 12);
  CHECK(amp::amp_states(clip).rows() == 30);
  // anti-phase: the right leg repeats the left leg's angles half a cycle later
  const Index half = static_cast<Index>(std::lround(0.5 / cfg.step_frequency * cfg.fps));
  for (Index f = 0; f + half < clip.frames(); f += 7) {
    CHECK(clip.joint_position(6, f + half) == Approx(clip.joint_position(0, f)).margin(0.05));
    CHECK(clip.joint_position(9, f + half) == Approx(clip.joint_position(3, f)).margin(0.05));
  }
  // periodic: one gait cycle later the pose repeats
  const Index cycle = static_cast<Index>(std::lround(cfg.fps / cfg.step_frequency));
  CHECK((clip.joint_position.col(cycle + 3) - clip.joint_position.col(3)).cwiseAbs().maxCoeff() <
        0.1);
  // G1 ranges from the model file: hip pitch [−2.53, 2.88], knee [−0.087, 2.88], ankle pitch
  // [−0.873, 0.524], hip/ankle roll within ±0.26 here
  CHECK(clip.joint_position.row(0).minCoeff() > -2.53);
  CHECK(clip.joint_position.row(3).minCoeff() > -0.087);
  CHECK(clip.joint_position.row(3).maxCoeff() < 2.88);
  CHECK(clip.joint_position.row(4).minCoeff() > -0.873);
  CHECK(clip.joint_position.row(4).maxCoeff() < 0.524);
  CHECK(clip.root_position(0, clip.frames() - 1) == Approx(cfg.speed * cfg.duration_s));
}
