#pragma once
/// \file Motion clips for the adversarial motion prior: a documented CSV format, its loader with
/// errors that name the line and column, finite-difference velocities, the AMP state of each
/// frame, and a procedurally generated G1 walking clip for tests and examples.
///
/// ## The CSV format (`wmloco-motion v1`)
/// ```
/// # wmloco-motion v1
/// # fps: 50
/// root_x,root_y,root_z,root_qw,root_qx,root_qy,root_qz,left_hip_pitch_joint,...
/// 0.0,0.0,0.78,1,0,0,0,-0.1,...
/// ```
/// Lines starting with `#` are comments, except the two metadata lines: the format tag (first
/// line) and `fps`. The header names the columns: the root position (m, world), the root
/// orientation as a unit quaternion (w, x, y, z; world ← base), then one column per joint
/// (rad), in the order the robot model uses. One frame per line. To convert a retargeted mocap
/// file, write the root pose and joint angles of each frame in this layout (for the G1 12-DoF
/// model: the six left-leg joints hip pitch, roll, yaw, knee, ankle pitch, roll, then the same
/// six on the right).

#include <cmath>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <wmloco/core/check.hpp>
#include <wmloco/core/eigen.hpp>
#include <wmloco/core/geometry.hpp>

namespace wmloco::amp {

/// A clip: one column per frame.
struct MotionClip {
  double fps = 50;
  std::vector<std::string> joint_names;
  MatX<double> root_position;     ///< [3 × F] world, m
  MatX<double> root_orientation;  ///< [4 × F] unit quaternions (w, x, y, z), world ← base
  MatX<double> joint_position;    ///< [J × F] rad

  Index frames() const { return root_position.cols(); }
  Index joints() const { return joint_position.rows(); }
  double duration() const { return frames() > 0 ? double(frames() - 1) / fps : 0.0; }
};

/// Parses a clip in the `wmloco-motion v1` CSV format. `source` names the input in errors.
inline MotionClip parse_motion_csv(std::istream& in, const std::string& source = "<motion>") {
  MotionClip clip;
  std::string line;
  std::size_t line_no = 0;
  auto where = [&](std::size_t column) {
    return source + ":" + std::to_string(line_no) + ":" + std::to_string(column);
  };
  WMLOCO_REQUIRE(std::getline(in, line), source, ": empty motion file");
  ++line_no;
  WMLOCO_REQUIRE(line.rfind("# wmloco-motion v1", 0) == 0, where(1),
                 ": not a wmloco-motion v1 file (first line must be '# wmloco-motion v1', got '",
                 line, "')");
  std::vector<std::string> header;
  std::vector<std::vector<double>> rows;
  bool have_fps = false;
  while (std::getline(in, line)) {
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty()) continue;
    if (line[0] == '#') {
      if (line.rfind("# fps:", 0) == 0) {
        try {
          clip.fps = std::stod(line.substr(6));
        } catch (const std::exception&) {
          WMLOCO_REQUIRE(false, where(7), ": fps is not a number: '", line.substr(6), "'");
        }
        WMLOCO_REQUIRE(clip.fps > 0 && std::isfinite(clip.fps), where(7), ": fps must be > 0, got ",
                       clip.fps);
        have_fps = true;
      }
      continue;
    }
    std::vector<std::string> cells;
    std::string cell;
    std::stringstream ss(line);
    while (std::getline(ss, cell, ',')) cells.push_back(cell);
    if (header.empty()) {
      header = cells;
      static const char* root[] = {"root_x",  "root_y",  "root_z", "root_qw",
                                   "root_qx", "root_qy", "root_qz"};
      WMLOCO_REQUIRE(header.size() > 7, where(1),
                     ": the header needs the 7 root columns and at "
                     "least one joint, got ",
                     header.size(), " columns");
      for (std::size_t c = 0; c < 7; ++c)
        WMLOCO_REQUIRE(header[c] == root[c], where(c + 1), ": column ", c + 1, " must be '",
                       root[c], "', got '", header[c], "'");
      clip.joint_names.assign(header.begin() + 7, header.end());
      continue;
    }
    WMLOCO_REQUIRE(cells.size() == header.size(), where(1), ": expected ", header.size(),
                   " values, got ", cells.size());
    std::vector<double> values(cells.size());
    for (std::size_t c = 0; c < cells.size(); ++c) {
      std::size_t used = 0;
      double v = 0;
      try {
        v = std::stod(cells[c], &used);
      } catch (const std::exception&) {
        used = 0;
      }
      WMLOCO_REQUIRE(used > 0 && used == cells[c].size() && std::isfinite(v), where(c + 1),
                     ": column '", header[c], "' is not a finite number: '", cells[c], "'");
      values[c] = v;
    }
    const double qn = std::sqrt(values[3] * values[3] + values[4] * values[4] +
                                values[5] * values[5] + values[6] * values[6]);
    WMLOCO_REQUIRE(std::abs(qn - 1.0) < 1e-3, where(4),
                   ": the root quaternion must have unit norm, got norm ", qn);
    rows.push_back(std::move(values));
  }
  WMLOCO_REQUIRE(have_fps, source, ": missing '# fps: <frames per second>' line");
  WMLOCO_REQUIRE(rows.size() >= 3, source, ": a clip needs at least 3 frames, got ", rows.size());
  const Index F = static_cast<Index>(rows.size()), J = static_cast<Index>(header.size() - 7);
  clip.root_position.resize(3, F);
  clip.root_orientation.resize(4, F);
  clip.joint_position.resize(J, F);
  for (Index f = 0; f < F; ++f) {
    const auto& r = rows[static_cast<std::size_t>(f)];
    clip.root_position.col(f) << r[0], r[1], r[2];
    Vec4<double> q(r[3], r[4], r[5], r[6]);
    clip.root_orientation.col(f) = q.normalized();
    for (Index j = 0; j < J; ++j) clip.joint_position(j, f) = r[static_cast<std::size_t>(7 + j)];
  }
  return clip;
}

inline MotionClip load_motion_csv(const std::string& path) {
  std::ifstream in(path);
  WMLOCO_REQUIRE(in.good(), "cannot open motion file '", path, "'");
  return parse_motion_csv(in, path);
}

/// Writes a clip in the `wmloco-motion v1` CSV format.
inline void write_motion_csv(const MotionClip& clip, std::ostream& out) {
  out << "# wmloco-motion v1\n# fps: " << clip.fps << "\n";
  out << "root_x,root_y,root_z,root_qw,root_qx,root_qy,root_qz";
  for (const auto& n : clip.joint_names) out << "," << n;
  out << "\n";
  out.precision(9);
  for (Index f = 0; f < clip.frames(); ++f) {
    for (int i = 0; i < 3; ++i) out << clip.root_position(i, f) << ",";
    for (int i = 0; i < 4; ++i) out << clip.root_orientation(i, f) << ",";
    for (Index j = 0; j < clip.joints(); ++j)
      out << clip.joint_position(j, f) << (j + 1 < clip.joints() ? "," : "\n");
  }
}

/// Per-frame quantities derived by central differences (one-sided at the ends).
struct MotionKinematics {
  MatX<double> base_linear_velocity;   ///< [3 × F] m/s, base frame
  MatX<double> base_angular_velocity;  ///< [3 × F] rad/s, base frame
  MatX<double> joint_velocity;         ///< [J × F] rad/s
};

inline MotionKinematics differentiate(const MotionClip& clip) {
  const Index F = clip.frames();
  WMLOCO_REQUIRE(F >= 2, "differentiate: a clip needs at least 2 frames, got ", F);
  MotionKinematics k;
  k.base_linear_velocity.resize(3, F);
  k.base_angular_velocity.resize(3, F);
  k.joint_velocity.resize(clip.joints(), F);
  auto quat = [&](Index f) {
    const auto c = clip.root_orientation.col(f);
    return Quat<double>(c(0), c(1), c(2), c(3));
  };
  for (Index f = 0; f < F; ++f) {
    const Index a = f > 0 ? f - 1 : 0, b = f + 1 < F ? f + 1 : F - 1;
    const double dt = double(b - a) / clip.fps;
    const Quat<double> q = quat(f);
    const Vec3<double> v_world = (clip.root_position.col(b) - clip.root_position.col(a)) / dt;
    k.base_linear_velocity.col(f) = q.conjugate() * v_world;
    // body angular velocity: log(q_a⁻¹ q_b) / dt, expressed in the base frame at f
    Quat<double> dq = quat(a).conjugate() * quat(b);
    if (dq.w() < 0) dq.coeffs() = -dq.coeffs();
    const Eigen::AngleAxis<double> aa(dq);
    const Vec3<double> omega_a = aa.axis() * aa.angle() / dt;  // in the frame at a
    k.base_angular_velocity.col(f) = (q.conjugate() * quat(a)) * omega_a;
    k.joint_velocity.col(f) = (clip.joint_position.col(b) - clip.joint_position.col(a)) / dt;
  }
  return k;
}

/// The AMP state of every frame, as WMP uses it: [joint positions; base linear velocity; base
/// angular velocity; joint velocities] → [(2J + 6) × F] (30 × F for the 12-DoF G1).
inline MatX<double> amp_states(const MotionClip& clip) {
  const auto k = differentiate(clip);
  const Index J = clip.joints(), F = clip.frames();
  MatX<double> s(2 * J + 6, F);
  s.topRows(J) = clip.joint_position;
  s.middleRows(J, 3) = k.base_linear_velocity;
  s.middleRows(J + 3, 3) = k.base_angular_velocity;
  s.bottomRows(J) = k.joint_velocity;
  return s;
}

/// The G1 12-DoF joint order of the bundled model and clips.
inline std::vector<std::string> g1_leg_joint_names() {
  std::vector<std::string> names;
  for (const char* side : {"left", "right"})
    for (const char* j : {"hip_pitch", "hip_roll", "hip_yaw", "knee", "ankle_pitch", "ankle_roll"})
      names.push_back(std::string(side) + "_" + j + "_joint");
  return names;
}

/// Shape of the procedural walking gait.
struct WalkingClipConfig {
  double fps = 50;
  double duration_s = 4.0;
  double speed = 0.6;           ///< forward root speed (m/s)
  double step_frequency = 1.8;  ///< gait cycles per second (one left + one right step each)
  double base_height = 0.78;    ///< mean root height (m), unitree_rl_gym's target
  double bob = 0.015;           ///< vertical root oscillation amplitude (m), twice per cycle
  double hip_swing = 0.35;      ///< hip-pitch amplitude (rad)
  double knee_lift = 0.6;       ///< peak extra knee flexion in swing (rad)
  double hip_roll_sway = 0.04;  ///< hip-roll amplitude (rad)
};

/// A procedurally generated G1 walking clip: a sinusoidal hip swing around the default pose
/// (hip pitch −0.1, knee 0.3, ankle pitch −0.2), extra knee flexion in each leg's swing half,
/// the ankle keeping the sole roughly level, the legs in anti-phase, the root moving forward at
/// `speed` with a small vertical bob. Not mocap — a plausible periodic gait for tests, examples
/// and as a default style prior until a retargeted clip is supplied.
inline MotionClip make_walking_clip(const WalkingClipConfig& c = {}) {
  WMLOCO_REQUIRE(c.fps > 0 && c.duration_s > 0, "walking clip: fps and duration must be > 0");
  const double pi = 3.14159265358979323846;
  MotionClip clip;
  clip.fps = c.fps;
  clip.joint_names = g1_leg_joint_names();
  const Index F = static_cast<Index>(std::lround(c.duration_s * c.fps)) + 1;
  clip.root_position.resize(3, F);
  clip.root_orientation.resize(4, F);
  clip.joint_position.resize(12, F);
  for (Index f = 0; f < F; ++f) {
    const double t = double(f) / c.fps, phase = 2 * pi * c.step_frequency * t;
    clip.root_position.col(f) << c.speed * t, 0.0, c.base_height + c.bob * std::cos(2 * phase);
    clip.root_orientation.col(f) << 1, 0, 0, 0;
    for (int side = 0; side < 2; ++side) {
      const double p = phase + side * pi;               // legs in anti-phase
      const double swing = std::max(0.0, std::sin(p));  // swing half of this leg's cycle
      const double hip_pitch = -0.1 - c.hip_swing * std::cos(p);
      const double knee = 0.3 + c.knee_lift * swing * swing;
      const double ankle_pitch = -0.2 - 0.5 * (hip_pitch + 0.1) - 0.5 * (knee - 0.3);
      const double roll = c.hip_roll_sway * std::sin(p) * (side == 0 ? 1 : -1);
      clip.joint_position.col(f).segment<6>(6 * side) << hip_pitch, roll, 0.0, knee, ankle_pitch,
          -roll;
    }
  }
  return clip;
}

}  // namespace wmloco::amp
