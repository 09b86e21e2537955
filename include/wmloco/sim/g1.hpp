#pragma once
/// \file The Unitree G1 12-DoF model with its training defaults (unitree_rl_gym): PD gains,
/// default pose, and the collision sets the reference stepper uses.
///
/// Collision: the MJCF declares four r = 5 mm spheres per foot (ankle-roll frame) and meshes
/// elsewhere; meshes are not loaded. `G1Config::body_collisions` adds an approximate set,
/// hand-placed against the link frames of the MJCF (not fitted to the meshes):
///   pelvis box, half (0.07, 0.12, 0.07) m at (0, 0, 0.02) in the pelvis frame;
///   torso box, half (0.08, 0.12, 0.14) m at (0, 0, 0.25) in the pelvis frame;
///   thigh capsules, r 0.05 m, (0, 0, −0.03) → (−0.07, 0, −0.16) in each hip-yaw frame;
///   shin capsules, r 0.04 m, (0, 0, −0.05) → (0, 0, −0.26) in each knee frame.
/// They exist so that undesired contacts (shin on a stair nose, a fallen pelvis) are seen.
/// The shoulder cylinders of the MJCF are disabled with them off, so the default is feet-only.

#include <array>
#include <string>

#include <wmloco/core/check.hpp>
#include <wmloco/core/file.hpp>
#include <wmloco/sim/dynamics.hpp>
#include <wmloco/sim/mjcf.hpp>
#include <wmloco/sim/model.hpp>

namespace wmloco::sim {

/// How to build the G1. Gains and pose per joint in the order hip pitch, hip roll, hip yaw,
/// knee, ankle pitch, ankle roll (the same for both legs).
struct G1Config {
  /// the MJCF file; a relative path is found by `core::data_file` (working directory,
  /// $WMLOCO_DATA_DIR, the source tree or installed prefix)
  std::string mjcf_path = "models/unitree_g1/g1_12dof.xml";
  std::array<double, 6> kp{100, 100, 100, 150, 40, 40};      ///< [N·m/rad] (unitree_rl_gym)
  std::array<double, 6> kd{2, 2, 2, 4, 2, 2};                ///< [N·m·s/rad] (unitree_rl_gym)
  std::array<double, 6> default_pose{-0.1, 0, 0, 0.3, -0.2, 0};  ///< [rad] (unitree_rl_gym)
  double gain_scale = 1.0;        ///< multiplies kp and kd (documented tuning knob)
  bool body_collisions = false;   ///< add the approximate pelvis / torso / thigh / shin set
  double dt = 0.005;              ///< physics step [s]
};

/// The loaded robot: model plus the per-actuator training defaults, in actuator order
/// (left leg then right leg).
struct G1 {
  Model model;                 ///< 13 bodies, nq 19, nv 18, 12 motors
  VecX<double> kp;             ///< per actuator [N·m/rad]
  VecX<double> kd;             ///< per actuator [N·m·s/rad]
  VecX<double> default_pose;   ///< per actuator [rad]
  int pelvis = 0;              ///< body index
  int left_foot = 0;           ///< left ankle-roll link
  int right_foot = 0;          ///< right ankle-roll link
};

/// The shortest rotation taking +z onto the unit vector `d`. (Eigen's `FromTwoVectors` does the
/// same, but its antiparallel case compiles an SVD into every file that includes this one.)
inline Quatd rotation_from_z(const Vec3d& d) {
  if (d.z() < -1 + 1e-12) return Quatd(0, 1, 0, 0);  // half a turn about x
  // q = (1 + z·d, z × d) normalised: half the angle between z and d about their common normal
  return Quatd(1 + d.z(), -d.y(), d.x(), 0).normalized();
}

/// A capsule geom on `body` between points a and b (body frame) of radius r.
inline Geom capsule_between(int body, const Vec3d& a, const Vec3d& b, double r,
                            std::string name) {
  Geom g;
  g.name = std::move(name);
  g.body = body;
  g.type = GeomType::capsule;
  g.radius = r;
  g.half_length = 0.5 * (b - a).norm();
  g.pos = 0.5 * (a + b);
  g.quat = rotation_from_z((b - a).normalized());
  return g;
}

/// A box geom on `body` with half-extents `half` centred at `pos` (body frame).
inline Geom box_at(int body, const Vec3d& pos, const Vec3d& half, std::string name) {
  Geom g;
  g.name = std::move(name);
  g.body = body;
  g.type = GeomType::box;
  g.half_size = half;
  g.pos = pos;
  return g;
}

/// Loads the G1 12-DoF MJCF and attaches the training defaults and the chosen collision set.
inline G1 load_g1(const G1Config& cfg = {}) {
  WMLOCO_REQUIRE(cfg.gain_scale > 0, "G1Config.gain_scale must be > 0, got ", cfg.gain_scale);
  WMLOCO_REQUIRE(cfg.dt > 0, "G1Config.dt must be > 0, got ", cfg.dt);
  G1 g;
  g.model = load_mjcf(core::data_file(cfg.mjcf_path));
  g.model.dt = cfg.dt;
  Model& m = g.model;
  WMLOCO_REQUIRE(m.actuators.size() == 12 && m.floating(), "load_g1: '", cfg.mjcf_path,
                 "' is not the 12-DoF floating G1 (", m.actuators.size(), " motors)");
  g.pelvis = m.body_id("pelvis");
  g.left_foot = m.body_id("left_ankle_roll_link");
  g.right_foot = m.body_id("right_ankle_roll_link");
  for (auto& geom : m.geoms) geom.contact = geom.body == g.left_foot || geom.body == g.right_foot;
  if (cfg.body_collisions) {
    m.geoms.push_back(box_at(g.pelvis, {0, 0, 0.02}, {0.07, 0.12, 0.07}, "pelvis_box"));
    m.geoms.push_back(box_at(g.pelvis, {0, 0, 0.25}, {0.08, 0.12, 0.14}, "torso_box"));
    for (const char* side : {"left", "right"}) {
      const std::string s(side);
      m.geoms.push_back(capsule_between(m.body_id(s + "_hip_yaw_link"), {0, 0, -0.03},
                                        {-0.07, 0, -0.16}, 0.05, s + "_thigh"));
      m.geoms.push_back(capsule_between(m.body_id(s + "_knee_link"), {0, 0, -0.05},
                                        {0, 0, -0.26}, 0.04, s + "_shin"));
    }
  }
  g.kp.resize(12);
  g.kd.resize(12);
  g.default_pose.resize(12);
  for (int i = 0; i < 12; ++i) {
    g.kp[i] = cfg.gain_scale * cfg.kp[static_cast<std::size_t>(i % 6)];
    g.kd[i] = cfg.gain_scale * cfg.kd[static_cast<std::size_t>(i % 6)];
    g.default_pose[i] = cfg.default_pose[static_cast<std::size_t>(i % 6)];
  }
  return g;
}

/// The configuration (nq) with the base at `xy`, yaw 0, the joints at `joints` (per actuator)
/// and the base height chosen so the lowest contact geom rests `clearance` above `ground_z`.
inline VecX<double> standing_configuration(const G1& g, const ConstVecRef<double>& joints,
                                           double ground_z = 0, double clearance = 0.001,
                                           const Vec2<double>& xy = Vec2<double>::Zero()) {
  const Model& m = g.model;
  VecX<double> q = m.q0;
  for (std::size_t i = 0; i < m.actuators.size(); ++i)
    q[m.bodies[static_cast<std::size_t>(m.actuators[i].body)].q_index] =
        joints[static_cast<Index>(i)];
  q.head<2>() = xy;
  q[2] = 0;
  Data d(m);
  forward_kinematics(m, d, q, VecX<double>::Zero(m.nv));
  double lowest = std::numeric_limits<double>::infinity();
  for (const Geom& geom : m.geoms) {
    if (!geom.contact) continue;
    const auto ub = static_cast<std::size_t>(geom.body);
    const double z = (d.body_position[ub] + d.body_rotation[ub] * geom.pos).z();
    const double r = geom.type == GeomType::box ? geom.half_size.norm()
                                                : geom.radius + geom.half_length;
    lowest = std::min(lowest, z - r);
  }
  q[2] = ground_z + clearance - lowest;
  return q;
}

}  // namespace wmloco::sim
