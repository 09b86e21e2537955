#pragma once
/// \file `sim::ReferenceSim`: N envs of one floating-base robot on the reference stepper,
/// satisfying `env::RobotSim`. Envs run in parallel on a `core::ThreadPool`. An env owns only
/// what it carries from one step to the next (`EnvState`: configuration, velocities, time, warm
/// start, base mass); the stepper's scratch (`Data`: kinematics, Jacobian rows, the Delassus
/// matrix, …, rewritten by every step) is kept once per worker thread, so one copy stays in
/// cache however many envs there are; the `Model` is one, shared and never written (an env's
/// randomised base mass enters the step through `Data::root_mass`). A step reads nothing of the
/// scratch it did not write, so results are bit-identical for any thread count.

#include <algorithm>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include <wmloco/core/check.hpp>
#include <wmloco/core/state_file.hpp>
#include <wmloco/core/geometry.hpp>
#include <wmloco/core/thread_pool.hpp>
#include <wmloco/env/concepts.hpp>
#include <wmloco/env/readback.hpp>
#include <wmloco/sim/g1.hpp>
#include <wmloco/sim/model.hpp>
#include <wmloco/sim/pd.hpp>
#include <wmloco/sim/step.hpp>

namespace wmloco::sim {

/// Batch settings.
struct ReferenceSimConfig {
  Index num_envs = 1;   ///< N
  int decimation = 4;   ///< physics steps per control step (dt 0.005 → 50 Hz)
  int threads = 1;      ///< worker threads including the caller
};

class ReferenceSim : public env::SimReadback {
 public:
  /// What one env carries from one step to the next.
  struct EnvState {
    VecX<double> q;                        ///< positions (nq)
    VecX<double> v;                        ///< velocities (nv)
    double time = 0;                       ///< simulated time [s]
    double base_mass = 0;                  ///< the base's mass, randomised addition included [kg]
    int warm_contact_count = 0;            ///< contacts of the last step (the warm start)
    std::vector<Contact> warm_contacts;    ///< capacity max_contacts
    VecX<double> warm_contact_lambda;      ///< their impulses (3 per contact)
    VecX<double> warm_dry_lambda;          ///< the dry-friction impulses per dof (nv)
  };

  /// Friction, added base mass and pushes are all supported.
  static constexpr env::SimCapabilities capabilities{true, true, true};

  /// \param model robot with a free joint on body 0 and one motor per controlled hinge
  /// \param kp, kd PD gains per actuator
  ReferenceSim(const Model& model, const VecX<double>& kp, const VecX<double>& kd,
               const ReferenceSimConfig& cfg = {})
      : cfg_(cfg), pool_(core::ThreadPool::shared(cfg.threads)), kp_(kp), kd_(kd) {
    WMLOCO_REQUIRE(cfg.num_envs >= 1, "ReferenceSimConfig.num_envs must be >= 1, got ",
                   cfg.num_envs);
    WMLOCO_REQUIRE(cfg.decimation >= 1, "ReferenceSimConfig.decimation must be >= 1, got ",
                   cfg.decimation);
    WMLOCO_REQUIRE(model.floating(), "ReferenceSim: model '", model.name,
                   "' needs a free joint on body 0");
    const auto nj = static_cast<Index>(model.actuators.size());
    WMLOCO_REQUIRE(kp.size() == nj && kd.size() == nj, "ReferenceSim: kp/kd need ", nj,
                   " entries, got ", kp.size(), "/", kd.size());
    for (const auto& a : model.actuators) joint_names_.push_back(
        model.bodies[static_cast<std::size_t>(a.body)].joint_name);
    for (const auto& b : model.bodies) body_names_.push_back(b.name);
    model_ = model;
    const auto n = static_cast<std::size_t>(cfg.num_envs);
    for (int t = 0; t < pool_->size(); ++t) work_.emplace_back(model);
    const Data& fresh = work_[0];
    EnvState s{fresh.q, fresh.v, fresh.time, fresh.root_mass, 0, fresh.warm_contacts,
               fresh.warm_contact_lambda, fresh.warm_dry_lambda};
    states_.assign(n, s);
    friction_.assign(n, 1.0);
    friction_set_.assign(n, 0);
    const Index nb = model.body_count(), ne = cfg.num_envs;
    resize_readback(ne, nj, nb);
    applied_ = MatX<double>::Zero(nj, ne);
    for (Index e = 0; e < ne; ++e) publish(e);
  }

  /// The G1 with its training gains (scaled by `G1Config::gain_scale`).
  explicit ReferenceSim(const G1& g1, const ReferenceSimConfig& cfg = {})
      : ReferenceSim(g1.model, g1.kp, g1.kd, cfg) {}

  Index num_envs() const { return cfg_.num_envs; }
  Index num_joints() const { return static_cast<Index>(joint_names_.size()); }
  double physics_dt() const { return model_.dt; }
  int decimation() const { return cfg_.decimation; }
  std::span<const std::string> joint_names() const { return joint_names_; }
  std::span<const std::string> body_names() const { return body_names_; }

  /// Replaces the terrain. \param boxes world boxes \param friction Coulomb μ ≥ 0, used by
  /// every env that has no `set_friction` override
  void load_terrain(std::span<const core::Aabb<double>> boxes, double friction) {
    WMLOCO_REQUIRE(friction >= 0 && std::isfinite(friction),
                   "ReferenceSim::load_terrain: friction must be finite and >= 0, got ",
                   friction);
    terrain_ = BoxTerrain(std::vector<core::Aabb<double>>(boxes.begin(), boxes.end()), friction);
  }

  /// Resets the listed envs (see `env::RobotSim`).
  void reset(std::span<const Index> envs, const ConstMatRef<double>& base_pose,
             const ConstMatRef<double>& joint_pos) {
    const auto k = static_cast<Index>(envs.size());
    WMLOCO_REQUIRE(base_pose.rows() == 7 && base_pose.cols() == k,
                   "ReferenceSim::reset: base_pose must be 7 x ", k, ", got ", base_pose.rows(),
                   " x ", base_pose.cols());
    WMLOCO_REQUIRE(joint_pos.rows() == num_joints() && joint_pos.cols() == k,
                   "ReferenceSim::reset: joint_pos must be ", num_joints(), " x ", k, ", got ",
                   joint_pos.rows(), " x ", joint_pos.cols());
    WMLOCO_REQUIRE(base_pose.allFinite() && joint_pos.allFinite(),
                   "ReferenceSim::reset: non-finite pose");
    for (Index i = 0; i < k; ++i) {
      const Index e = envs[static_cast<std::size_t>(i)];
      WMLOCO_REQUIRE(e >= 0 && e < num_envs(), "ReferenceSim::reset: env ", e, " out of range");
      const auto ue = static_cast<std::size_t>(e);
      const Model& m = model_;
      EnvState& st = states_[ue];
      st.q = m.q0;
      st.q.head<3>() = base_pose.col(i).head<3>();
      const Vec4<double> quat = base_pose.col(i).tail<4>();
      WMLOCO_REQUIRE(quat.norm() > 1e-9, "ReferenceSim::reset: zero quaternion for env ", e);
      st.q.segment<4>(3) = quat.normalized();
      for (Index j = 0; j < num_joints(); ++j)
        st.q[m.bodies[static_cast<std::size_t>(m.actuators[static_cast<std::size_t>(j)].body)]
                 .q_index] = joint_pos(j, i);
      st.v.setZero();
      st.time = 0;
      st.warm_contact_count = 0;  // a reset env behaves like a fresh one
      st.warm_dry_lambda.setZero();
      applied_.col(e).setZero();
      contact_.col(e).setZero();
      blown_[ue] = 0;
      publish(e);
    }
  }

  /// One control step of every env that has not blown up (see `env::RobotSim`).
  void step(const ConstMatRef<double>& targets) {
    WMLOCO_REQUIRE(targets.rows() == num_joints() && targets.cols() == num_envs(),
                   "ReferenceSim::step: targets must be ", num_joints(), " x ", num_envs(),
                   ", got ", targets.rows(), " x ", targets.cols());
    if (!targets.allFinite()) {
      for (Index e = 0; e < targets.cols(); ++e)
        for (Index j = 0; j < targets.rows(); ++j)
          WMLOCO_REQUIRE(std::isfinite(targets(j, e)), "ReferenceSim::step: target of joint '",
                         joint_names_[static_cast<std::size_t>(j)], "' in env ", e, " is ",
                         targets(j, e));
    }
    pool_->parallel_for_balanced(num_envs(), [&](Index begin, Index end, int thread) {
      for (Index e = begin; e < end; ++e) step_env(e, targets.col(e), thread);
    });
  }

  /// Overrides the terrain's Coulomb coefficient for env `env`.
  void set_friction(Index env, double mu) {
    check_env(env, "set_friction");
    WMLOCO_REQUIRE(mu >= 0 && std::isfinite(mu), "ReferenceSim::set_friction: mu = ", mu);
    friction_[static_cast<std::size_t>(env)] = mu;
    friction_set_[static_cast<std::size_t>(env)] = 1;
  }
  /// Adds `kg` at the base's centre of mass of env `env` (replaces any earlier addition).
  void set_added_base_mass(Index env, double kg) {
    check_env(env, "set_added_base_mass");
    const double nominal = model_.bodies[0].inertia.mass;
    WMLOCO_REQUIRE(nominal + kg > 0 && std::isfinite(kg),
                   "ReferenceSim::set_added_base_mass: base mass would be ", nominal + kg);
    states_[static_cast<std::size_t>(env)].base_mass = nominal + kg;
  }
  /// Changes env `env`'s base linear velocity by `dv` (world frame) [m/s].
  void push(Index env, const Vec3<double>& dv) {
    check_env(env, "push");
    WMLOCO_REQUIRE(dv.allFinite(), "ReferenceSim::push: non-finite velocity change");
    EnvState& st = states_[static_cast<std::size_t>(env)];
    const Quatd rot(st.q[3], st.q[4], st.q[5], st.q[6]);
    st.v.segment<3>(3) += rot.normalized().conjugate() * dv;
    publish(env);
  }

  /// The complete mutable state (see core/state_file.hpp): every env's configuration,
  /// velocities, time, warm start, randomised friction and base mass, the blow-up flags and the
  /// read-backs (a blown-up env keeps its last good read-back, which its state cannot give).
  template <class Archive>
  void state_fields(Archive& a) {
    a.field("sim/friction", friction_);
    a.field("sim/friction_set", friction_set_);
    readback_fields(a);
    a.field("sim/applied", applied_);
    std::vector<int> warm_pairs;  // (geom, box) of the warm-start contacts
    for (std::size_t e = 0; e < states_.size(); ++e) {
      EnvState& d = states_[e];
      core::PrefixedArchive<Archive> p{a, "sim/env" + std::to_string(e) + "/"};
      p.field("q", d.q);
      p.field("v", d.v);
      p.field("time", d.time);
      p.field("base_mass", d.base_mass);
      p.field("warm_count", d.warm_contact_count);
      warm_pairs.resize(2 * d.warm_contacts.size());
      for (std::size_t k = 0; k < d.warm_contacts.size(); ++k) {
        warm_pairs[2 * k] = d.warm_contacts[k].geom;
        warm_pairs[2 * k + 1] = d.warm_contacts[k].box;
      }
      p.field("warm_pairs", warm_pairs);
      for (std::size_t k = 0; k < d.warm_contacts.size(); ++k) {
        d.warm_contacts[k].geom = warm_pairs[2 * k];
        d.warm_contacts[k].box = warm_pairs[2 * k + 1];
      }
      p.field("warm_lambda", d.warm_contact_lambda);
      p.field("warm_dry_lambda", d.warm_dry_lambda);
    }
  }

  /// What env `env` carries from one step to the next (for tests and tools).
  const EnvState& state(Index env) const { return states_[static_cast<std::size_t>(env)]; }

 private:
  ReferenceSimConfig cfg_;
  std::shared_ptr<core::ThreadPool> pool_;  // shared with the other users of this thread count
  VecX<double> kp_, kd_;
  std::vector<std::string> joint_names_, body_names_;
  std::vector<EnvState> states_;
  Model model_;
  std::vector<Data> work_;     // one per thread
  std::vector<double> friction_;
  std::vector<std::uint8_t> friction_set_;
  BoxTerrain terrain_;
  MatX<double> applied_;  ///< torques of the last step (the read-back's joint_torque source)

  void check_env(Index env, const char* what) const {
    WMLOCO_REQUIRE(env >= 0 && env < num_envs(), "ReferenceSim::", what, ": env ", env,
                   " out of range [0, ", num_envs(), ")");
  }

  // the fields an env carries, from its EnvState into a Data or back (both name them alike)
  template <class From, class To>
  static void copy_carried(const From& from, To& to) {
    const int k = from.warm_contact_count;
    to.q = from.q;
    to.v = from.v;
    to.time = from.time;
    to.warm_contact_count = k;
    std::copy_n(from.warm_contacts.begin(), k, to.warm_contacts.begin());
    to.warm_contact_lambda.head(3 * k) = from.warm_contact_lambda.head(3 * k);
    to.warm_dry_lambda = from.warm_dry_lambda;
  }

  // env e's state into a thread's model and scratch
  Data& load(Index e, int thread) {
    const EnvState& st = states_[static_cast<std::size_t>(e)];
    const auto t = static_cast<std::size_t>(thread);
    work_[t].root_mass = st.base_mass;
    copy_carried(st, work_[t]);
    return work_[t];
  }

  void store(const Data& d, Index e) { copy_carried(d, states_[static_cast<std::size_t>(e)]); }

  void step_env(Index e, const ConstVecRef<double>& targets, int thread) {
    const auto ue = static_cast<std::size_t>(e);
    if (blown_[ue]) return;
    const Model& m = model_;
    Data& d = load(e, thread);
    const double mu = friction_set_[ue] ? friction_[ue] : terrain_.friction();
    auto contact = contact_.col(e);
    contact.setZero();
    for (int s = 0; s < cfg_.decimation; ++s) {
      apply_pd(m, d, kp_, kd_, targets, applied_.col(e));
      if (sim::step(m, d, terrain_, mu) != StepStatus::ok) {
        blown_[ue] = 1;
        break;
      }
      for (int b = 0; b < m.body_count(); ++b)
        contact.segment<3>(3 * b) += d.contact_force[static_cast<std::size_t>(b)];
    }
    contact /= cfg_.decimation;
    store(d, e);
    publish(e, m, d);
  }

  // copies one env's state into the read-back matrices (outside a step: through thread 0's
  // scratch)
  void publish(Index e) {
    if (!blown_[static_cast<std::size_t>(e)]) publish(e, model_, load(e, 0));
  }
  void publish(Index e, const Model& m, Data& d) {
    if (blown_[static_cast<std::size_t>(e)]) return;  // keep the last good read-back
    body_poses(m, d, d.q);
    const Mat3d& r = d.body_rotation[0];
    base_pos_.col(e) = d.q.head<3>();
    base_quat_.col(e) = d.q.segment<4>(3);
    ang_base_.col(e) = d.v.head<3>();
    lin_base_.col(e) = d.v.segment<3>(3);
    ang_world_.col(e) = r * d.v.head<3>();
    lin_world_.col(e) = r * d.v.segment<3>(3);
    for (Index j = 0; j < num_joints(); ++j) {
      const Body& b =
          m.bodies[static_cast<std::size_t>(m.actuators[static_cast<std::size_t>(j)].body)];
      joint_pos_(j, e) = d.q[b.q_index];
      joint_vel_(j, e) = d.v[b.v_index];
    }
    joint_torque_.col(e) = applied_.col(e);
    for (int b = 0; b < m.body_count(); ++b) {
      const auto ub = static_cast<std::size_t>(b);
      body_pos_.col(e).segment<3>(3 * b) = d.body_position[ub];
      const Quatd q(d.body_rotation[ub]);
      body_quat_.col(e).segment<4>(4 * b) << q.w(), q.x(), q.y(), q.z();
    }
    time_[e] = d.time;
  }
};

static_assert(env::RobotSim<ReferenceSim>);

}  // namespace wmloco::sim
