#pragma once
/// \file `MujocoSim`: N envs of the G1 12-DoF on MuJoCo 2.2.2, satisfying `env::RobotSim`, so
/// the same `env::LocomotionTask` runs on it unchanged. Example code (not a library header): it
/// needs `<mujoco/mujoco.h>` and links `mujoco::mujoco`.
///
/// Model. `models/unitree_g1/g1_12dof.xml` is patched in memory for MuJoCo 2.2.2 and for this
/// repository, which ships no meshes: the `actuatorfrcrange` / `actuatorfrclimited` attributes
/// (newer than 2.2.2) are dropped, `autolimits="true"` is set (joint ranges become limits),
/// mesh assets and mesh geoms are removed (the bodies keep their `<inertial>`), the shoulder
/// cylinders stop colliding, so only the four foot spheres per foot touch the terrain, as in the
/// reference stepper's default set. The terrain boxes come from `terrain::to_mjcf` and are
/// inserted into the world body. Each env owns a copy of the model (per-env friction and base
/// mass) and its `mjData`; envs step in parallel on a `core::ThreadPool`.
///
/// PD at the physics rate: τ = clamp(kp·(q* − q) − kd·q̇, ±τ_max), written to the motors.

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <regex>
#include <span>
#include <string>
#include <vector>

#include <mujoco/mujoco.h>

#include <wmloco/core/check.hpp>
#include <wmloco/core/eigen.hpp>
#include <wmloco/core/file.hpp>
#include <wmloco/core/geometry.hpp>
#include <wmloco/core/thread_pool.hpp>
#include <wmloco/env/concepts.hpp>
#include <wmloco/env/readback.hpp>
#include <wmloco/terrain/export.hpp>

namespace wmloco::mujoco_example {

/// The library's G1 MJCF (`core::data_file`: the source tree or the installed prefix).
inline std::string default_g1_path() { return core::data_file("models/unitree_g1/g1_12dof.xml"); }

/// Robot and batch settings (G1 training defaults of unitree_rl_gym).
struct MujocoSimConfig {
  std::string mjcf_path = default_g1_path();  ///< the G1 12-DoF MJCF
  Index num_envs = 1;     ///< N
  int decimation = 4;     ///< physics steps per control step
  double dt = 0.005;      ///< physics step [s]
  int threads = 1;        ///< worker threads including the caller
  /// per joint type (hip pitch, roll, yaw, knee, ankle pitch, roll), both legs
  std::array<double, 6> kp{100, 100, 100, 150, 40, 40};  ///< [N·m/rad]
  std::array<double, 6> kd{2, 2, 2, 4, 2, 2};            ///< [N·m·s/rad]
  std::array<double, 6> torque_limit{88, 139, 88, 139, 50, 50};  ///< [N·m] (MJCF values)
  double blow_up_speed = 1e3;  ///< |qvel| above this (or non-finite state) flags a blow-up
};

/// The G1 MJCF text patched for MuJoCo 2.2.2 (see the file comment), with `terrain_geoms`
/// inserted into the world body and the physics step set to `dt`.
inline std::string patch_g1_mjcf(const std::string& xml, const std::string& terrain_geoms,
                                 double dt) {
  std::string s = std::regex_replace(xml, std::regex(R"( actuatorfrc(range|limited)="[^"]*")"),
                                     "");
  s = std::regex_replace(s, std::regex(R"(<compiler[^>]*/>)"),
                         "<compiler angle=\"radian\" autolimits=\"true\"/>\n  <option timestep=\"" +
                             std::to_string(dt) + "\"/>");
  s = std::regex_replace(s, std::regex(R"(<asset>[\s\S]*?</asset>)"), "");
  s = std::regex_replace(s, std::regex(R"(\s*<geom[^>]*mesh="[^"]*"[^>]*/>)"), "");
  s = std::regex_replace(s, std::regex(R"(type="cylinder")"),
                         "type=\"cylinder\" contype=\"0\" conaffinity=\"0\"");
  const auto at = s.find("<worldbody>");
  WMLOCO_REQUIRE(at != std::string::npos, "patch_g1_mjcf: no <worldbody> in the MJCF");
  s.insert(at + std::string("<worldbody>").size(), "\n" + terrain_geoms);
  return s;
}

/// The `<geom>` lines of `terrain::to_mjcf(boxes)` (its world body's content).
inline std::string terrain_geoms(std::span<const core::Aabb<double>> boxes) {
  const std::string doc =
      terrain::to_mjcf(std::vector<core::Aabb<double>>(boxes.begin(), boxes.end()));
  const auto b = doc.find("<worldbody>") + std::string("<worldbody>").size();
  const auto e = doc.find("</worldbody>");
  return doc.substr(b, e - b);
}

class MujocoSim : public env::SimReadback {
 public:
  static constexpr env::SimCapabilities capabilities{true, true, true};

  explicit MujocoSim(const MujocoSimConfig& cfg)
      : cfg_(cfg), pool_(core::ThreadPool::shared(cfg.threads)) {
    WMLOCO_REQUIRE(cfg.num_envs >= 1, "MujocoSimConfig.num_envs must be >= 1, got ",
                   cfg.num_envs);
    WMLOCO_REQUIRE(cfg.decimation >= 1, "MujocoSimConfig.decimation must be >= 1, got ",
                   cfg.decimation);
    xml_ = terrain::read_file(cfg.mjcf_path);
    const std::vector<core::Aabb<double>> ground{
        {Vec3<double>(-50, -50, -1), Vec3<double>(50, 50, 0)}};
    load_terrain(ground, 1.0);
  }
  ~MujocoSim() { release(); }
  MujocoSim(const MujocoSim&) = delete;
  MujocoSim& operator=(const MujocoSim&) = delete;

  Index num_envs() const { return cfg_.num_envs; }
  Index num_joints() const { return static_cast<Index>(joint_names_.size()); }
  double physics_dt() const { return cfg_.dt; }
  int decimation() const { return cfg_.decimation; }
  std::span<const std::string> joint_names() const { return joint_names_; }
  std::span<const std::string> body_names() const { return body_names_; }

  /// Rebuilds every env's model with `boxes` as static box geoms of friction μ.
  void load_terrain(std::span<const core::Aabb<double>> boxes, double friction) {
    WMLOCO_REQUIRE(friction >= 0 && std::isfinite(friction),
                   "MujocoSim::load_terrain: friction must be finite and >= 0, got ", friction);
    const std::string text = patch_g1_mjcf(xml_, terrain_geoms(boxes), cfg_.dt);
    const auto path = std::filesystem::temp_directory_path() /
                      ("wmloco_g1_" + std::to_string(reinterpret_cast<std::uintptr_t>(this)) +
                       ".xml");
    terrain::write_file(path.string(), text);
    char err[1000] = "";
    mjModel* base = mj_loadXML(path.string().c_str(), nullptr, err, sizeof err);
    std::filesystem::remove(path);
    WMLOCO_REQUIRE(base != nullptr, "MujocoSim: MuJoCo could not load the patched G1: ", err);
    release();
    base_ = base;
    terrain_geoms_ = static_cast<int>(boxes.size());
    for (int g = 0; g < terrain_geoms_; ++g) base_->geom_friction[3 * g] = friction;
    setup_names();
    const auto n = static_cast<std::size_t>(cfg_.num_envs);
    for (std::size_t e = 0; e < n; ++e) {
      models_.push_back(mj_copyModel(nullptr, base_));
      datas_.push_back(mj_makeData(models_.back()));
    }
    allocate();
  }

  /// Resets the listed envs (see `env::RobotSim`).
  void reset(std::span<const Index> envs, const ConstMatRef<double>& base_pose,
             const ConstMatRef<double>& joint_pos) {
    const auto k = static_cast<Index>(envs.size());
    WMLOCO_REQUIRE(base_pose.rows() == 7 && base_pose.cols() == k && joint_pos.cols() == k &&
                       joint_pos.rows() == num_joints(),
                   "MujocoSim::reset: base_pose must be 7 x ", k, " and joint_pos ",
                   num_joints(), " x ", k);
    WMLOCO_REQUIRE(base_pose.allFinite() && joint_pos.allFinite(),
                   "MujocoSim::reset: non-finite pose");
    for (Index i = 0; i < k; ++i) {
      const Index e = envs[static_cast<std::size_t>(i)];
      check_env(e, "reset");
      const mjModel* m = models_[static_cast<std::size_t>(e)];
      mjData* d = datas_[static_cast<std::size_t>(e)];
      mj_resetData(m, d);
      for (int c = 0; c < 7; ++c) d->qpos[c] = base_pose(c, i);
      const Vec4<double> q = base_pose.col(i).tail<4>().normalized();
      for (int c = 0; c < 4; ++c) d->qpos[3 + c] = q[c];
      for (Index j = 0; j < num_joints(); ++j) d->qpos[qadr_[std::size_t(j)]] = joint_pos(j, i);
      mj_forward(m, d);
      blown_[static_cast<std::size_t>(e)] = 0;
      applied_.col(e).setZero();
      contact_.col(e).setZero();
      publish(e);
    }
  }

  /// One control step of every env that has not blown up.
  void step(const ConstMatRef<double>& targets) {
    WMLOCO_REQUIRE(targets.rows() == num_joints() && targets.cols() == num_envs(),
                   "MujocoSim::step: targets must be ", num_joints(), " x ", num_envs());
    WMLOCO_REQUIRE(targets.allFinite(), "MujocoSim::step: non-finite joint targets");
    pool_->parallel_for_balanced(num_envs(), [&](Index begin, Index end, int) {
      for (Index e = begin; e < end; ++e) step_env(e, targets.col(e));
    });
  }

  void set_friction(Index env, double mu) {
    check_env(env, "set_friction");
    WMLOCO_REQUIRE(mu >= 0 && std::isfinite(mu), "MujocoSim::set_friction: mu = ", mu);
    mjModel* m = models_[static_cast<std::size_t>(env)];
    for (int g = 0; g < terrain_geoms_; ++g) m->geom_friction[3 * g] = mu;
  }
  void set_added_base_mass(Index env, double kg) {
    check_env(env, "set_added_base_mass");
    WMLOCO_REQUIRE(std::isfinite(kg) && base_->body_mass[1] + kg > 0,
                   "MujocoSim::set_added_base_mass: base mass would be ",
                   base_->body_mass[1] + kg);
    models_[static_cast<std::size_t>(env)]->body_mass[1] = base_->body_mass[1] + kg;
  }
  void push(Index env, const Vec3<double>& dv) {
    check_env(env, "push");
    mjData* d = datas_[static_cast<std::size_t>(env)];
    for (int c = 0; c < 3; ++c) d->qvel[c] += dv[c];  // free joint: world linear velocity
    publish(env);
  }

 private:
  MujocoSimConfig cfg_;
  std::shared_ptr<core::ThreadPool> pool_;  // shared with the other users of this thread count
  std::string xml_;
  mjModel* base_ = nullptr;
  std::vector<mjModel*> models_;
  std::vector<mjData*> datas_;
  int terrain_geoms_ = 0;
  std::vector<std::string> joint_names_, body_names_;
  std::vector<int> qadr_, vadr_, actuator_of_;
  VecX<double> kp_, kd_, tau_max_;
  MatX<double> applied_;

  void release() {
    for (auto* d : datas_) mj_deleteData(d);
    for (auto* m : models_) mj_deleteModel(m);
    datas_.clear();
    models_.clear();
    if (base_ != nullptr) mj_deleteModel(base_);
    base_ = nullptr;
  }

  void check_env(Index env, const char* what) const {
    WMLOCO_REQUIRE(env >= 0 && env < num_envs(), "MujocoSim::", what, ": env ", env,
                   " out of range [0, ", num_envs(), ")");
  }

  void setup_names() {
    joint_names_.clear();
    body_names_.clear();
    qadr_.clear();
    vadr_.clear();
    actuator_of_.clear();
    WMLOCO_REQUIRE(base_->nu == 12, "MujocoSim: expected the 12-motor G1, got ", base_->nu);
    kp_.resize(base_->nu);
    kd_.resize(base_->nu);
    tau_max_.resize(base_->nu);
    for (int a = 0; a < base_->nu; ++a) {
      const int jnt = base_->actuator_trnid[2 * a];
      joint_names_.emplace_back(mj_id2name(base_, mjOBJ_JOINT, jnt));
      qadr_.push_back(base_->jnt_qposadr[jnt]);
      vadr_.push_back(base_->jnt_dofadr[jnt]);
      kp_[a] = cfg_.kp[std::size_t(a % 6)];
      kd_[a] = cfg_.kd[std::size_t(a % 6)];
      tau_max_[a] = cfg_.torque_limit[std::size_t(a % 6)];
    }
    for (int b = 1; b < base_->nbody; ++b)
      body_names_.emplace_back(mj_id2name(base_, mjOBJ_BODY, b));
  }

  void allocate() {
    const Index n = num_envs(), nj = num_joints(), nb = Index(body_names_.size());
    resize_readback(n, nj, nb);
    applied_ = MatX<double>::Zero(nj, n);
    for (Index e = 0; e < n; ++e) {
      mj_forward(models_[std::size_t(e)], datas_[std::size_t(e)]);
      publish(e);
    }
  }

  void step_env(Index e, const ConstVecRef<double>& target) {
    const auto ue = static_cast<std::size_t>(e);
    if (blown_[ue]) return;
    const mjModel* m = models_[ue];
    mjData* d = datas_[ue];
    auto contact = contact_.col(e);
    contact.setZero();
    for (int s = 0; s < cfg_.decimation; ++s) {
      for (Index j = 0; j < num_joints(); ++j) {
        const auto uj = static_cast<std::size_t>(j);
        const double tau = kp_[j] * (target[j] - d->qpos[qadr_[uj]]) - kd_[j] * d->qvel[vadr_[uj]];
        applied_(j, e) = std::clamp(tau, -tau_max_[j], tau_max_[j]);
        d->ctrl[j] = applied_(j, e);
      }
      mj_step(m, d);
      if (!healthy(m, d)) {
        blown_[ue] = 1;
        return;
      }
      accumulate_contacts(m, d, contact);
    }
    contact /= cfg_.decimation;
    publish(e);
  }

  bool healthy(const mjModel* m, const mjData* d) const {
    for (int i = 0; i < m->nq; ++i)
      if (!std::isfinite(d->qpos[i])) return false;
    for (int i = 0; i < m->nv; ++i)
      if (!std::isfinite(d->qvel[i]) || std::abs(d->qvel[i]) > cfg_.blow_up_speed) return false;
    return d->warning[mjWARN_BADQACC].number == 0;
  }

  // terrain force on each robot body, world frame: the contact frame's first row is the normal
  // from geom1 to geom2, and the force acts on geom2 (opposite on geom1)
  static void accumulate_contacts(const mjModel* m, const mjData* d,
                                  Eigen::Ref<VecX<double>> out) {
    for (int i = 0; i < d->ncon; ++i) {
      const mjContact& c = d->contact[i];
      if (c.efc_address < 0) continue;
      mjtNum f[6];
      mj_contactForce(m, d, i, f);
      Vec3<double> w = Vec3<double>::Zero();
      for (int r = 0; r < 3; ++r)
        w += f[r] * Vec3<double>(c.frame[3 * r], c.frame[3 * r + 1], c.frame[3 * r + 2]);
      const int b1 = m->geom_bodyid[c.geom1], b2 = m->geom_bodyid[c.geom2];
      if (b2 > 0) out.segment<3>(3 * (b2 - 1)) += w;
      if (b1 > 0) out.segment<3>(3 * (b1 - 1)) -= w;
    }
  }

  void publish(Index e) {
    const auto ue = static_cast<std::size_t>(e);
    if (blown_[ue]) return;
    const mjModel* m = models_[ue];
    const mjData* d = datas_[ue];
    const Quat<double> q(d->qpos[3], d->qpos[4], d->qpos[5], d->qpos[6]);
    const Mat3<double> r = q.normalized().toRotationMatrix();
    base_pos_.col(e) << d->qpos[0], d->qpos[1], d->qpos[2];
    base_quat_.col(e) << d->qpos[3], d->qpos[4], d->qpos[5], d->qpos[6];
    lin_world_.col(e) << d->qvel[0], d->qvel[1], d->qvel[2];
    ang_base_.col(e) << d->qvel[3], d->qvel[4], d->qvel[5];
    ang_world_.col(e) = r * ang_base_.col(e);
    lin_base_.col(e) = r.transpose() * lin_world_.col(e);
    for (Index j = 0; j < num_joints(); ++j) {
      joint_pos_(j, e) = d->qpos[qadr_[std::size_t(j)]];
      joint_vel_(j, e) = d->qvel[vadr_[std::size_t(j)]];
    }
    joint_torque_.col(e) = applied_.col(e);
    for (int b = 1; b < m->nbody; ++b) {
      for (int c = 0; c < 3; ++c) body_pos_(3 * (b - 1) + c, e) = d->xpos[3 * b + c];
      for (int c = 0; c < 4; ++c) body_quat_(4 * (b - 1) + c, e) = d->xquat[4 * b + c];
    }
    time_[e] = d->time;
  }
};

static_assert(env::RobotSim<MujocoSim>);

}  // namespace wmloco::mujoco_example
