#pragma once
/// \file The eight Gymnasium MuJoCo v4 tasks (Hopper, Walker2d, HalfCheetah, Ant, Humanoid,
/// InvertedPendulum, InvertedDoublePendulum, Swimmer) as one `gym::ArchivableTask`,
/// `MujocoTask`, on MuJoCo 2.2.2. Example code, not a library header: it needs
/// `<mujoco/mujoco.h>` and links `mujoco::mujoco`.
///
/// Semantics are those of `gymnasium/envs/mujoco/<task>_v4.py` with their default arguments
/// (`exclude_current_positions_from_observation=True`, Ant's `use_contact_forces=False`,
/// `terminate_when_unhealthy=True`) over `mujoco_env.py`: a step writes the action to `ctrl`,
/// runs `mj_step` frame_skip times, then `mj_rnePostConstraint`, and reads the observation and
/// the reward terms from `mjData`; a reset is `mj_resetData`, qpos0 + noise, zero + noise,
/// `mj_forward`. As in Gymnasium, the healthy reward is paid on every step, the terminating one
/// included (`healthy_reward` is `float(is_healthy or terminate_when_unhealthy) * weight`).
/// The reset noise goes on every qpos, a free joint's quaternion included (Ant, Humanoid);
/// `mj_forward` then normalises that quaternion in place, so the first observation holds a unit
/// quaternion, as Gymnasium's does on MuJoCo 2.2.
///
/// cfrc_ext (Humanoid's last 84 observations). Since MuJoCo 2.0, `mj_step` fills `cacc`,
/// `cfrc_int` and `cfrc_ext` only when a sensor needs them (`mj_sensorAcc` then calls
/// `mj_rnePostConstraint`); none of these models has a sensor, so after plain `mj_step`s
/// `cfrc_ext` is zero (the mujoco-py ≥ 2.0 "contact forces are always 0" bug of the v2/v3
/// envs). Gymnasium's v4 `MujocoEnv._step_mujoco_simulation` calls `mj_rnePostConstraint` after
/// the frame_skip steps, so the v4 Humanoid observes real contact forces; we do the same. At a
/// reset, `mj_resetData` zeroes `cfrc_ext` and `mj_forward` (no sensors) leaves it zero, so the
/// first observation's contact forces are 0 in both (checked on MuJoCo 2.2.2).
///
/// Lag. What Gymnasium reads from mjData besides qpos/qvel after `mj_step` — Ant's torso
/// `xpos`, Humanoid's mass centre from `xipos`, its `cinert`, `cvel`, `qfrc_actuator`,
/// `cfrc_ext`, InvertedDoublePendulum's `site_xpos` and `qfrc_constraint` — is what the last
/// forward evaluation inside the last `mj_step` computed, not a function of the returned qpos.
/// We read the same fields at the same moments, so the lag is reproduced; the x position that a
/// step's forward reward differences against is cached from the previous step (or reset), so a
/// resumed run does not need those derived fields.
///
/// Models: `models/gymnasium/*.xml` (MIT, Gymnasium's assets). hopper.xml and walker2d.xml are
/// Gymnasium's local-coordinate rewrites of the v4 files (which used `coordinate="global"`); on
/// MuJoCo 2.2.2 they compile to bit-identical physics arrays and trajectories as the originals.
///
/// Each task owns its mjModel and mjData, so tasks step in parallel on different threads;
/// loading (`mj_loadXML`) is not thread-safe and happens in the factories only.

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include <mujoco/mujoco.h>

#include <wmloco/core/check.hpp>
#include <wmloco/core/eigen.hpp>
#include <wmloco/core/file.hpp>
#include <wmloco/core/rng.hpp>

#include "task.hpp"

namespace wmloco::gym {

/// The library's Gymnasium MJCF folder (`core::data_file`: the source tree or the installed
/// prefix).
inline std::string default_model_dir() { return core::data_file("models/gymnasium"); }

/// Which of the eight tasks (selects the observation, reward and termination rules).
enum class MujocoKind {
  hopper,
  walker2d,
  half_cheetah,
  ant,
  humanoid,
  inverted_pendulum,
  inverted_double_pendulum,
  swimmer
};

/// What differs between the tasks: the v4 constructor defaults and constants.
struct MujocoTaskDef {
  const char* id;    ///< Gymnasium id
  const char* file;  ///< MJCF file in the model folder
  MujocoKind kind;
  int frame_skip;                ///< mj_steps per task step
  Index observation;             ///< observation size
  Index action;                  ///< action size (= nu)
  int position_skip;             ///< leading qpos left out of the observation (x, or x and y)
  double velocity_clip;          ///< |qvel| bound in the observation (∞: not clipped)
  double forward_reward_weight;  ///< × x velocity [m/s]
  double ctrl_cost_weight;       ///< × Σ action²
  double healthy_reward;         ///< per step (InvertedPendulum: the reward; IDP: alive bonus)
  double reset_noise_scale;      ///< qpos += U(±scale); qvel += U(±scale) or N(0, scale²)
  bool normal_velocity_noise;    ///< qvel noise is N(0, scale²) (HalfCheetah, Ant, IDP)
};

inline constexpr double no_clip = std::numeric_limits<double>::infinity();

/// The eight v4 definitions, in Gymnasium's documentation order.
inline constexpr std::array<MujocoTaskDef, 8> mujoco_task_defs{{
    {"Hopper-v4", "hopper.xml", MujocoKind::hopper, 4, 11, 3, 1, 10.0, 1.0, 1e-3, 1.0, 5e-3, false},
    {"Walker2d-v4", "walker2d.xml", MujocoKind::walker2d, 4, 17, 6, 1, 10.0, 1.0, 1e-3, 1.0, 5e-3,
     false},
    {"HalfCheetah-v4", "half_cheetah.xml", MujocoKind::half_cheetah, 5, 17, 6, 1, no_clip, 1.0, 0.1,
     0.0, 0.1, true},
    {"Ant-v4", "ant.xml", MujocoKind::ant, 5, 27, 8, 2, no_clip, 1.0, 0.5, 1.0, 0.1, true},
    {"Humanoid-v4", "humanoid.xml", MujocoKind::humanoid, 5, 376, 17, 2, no_clip, 1.25, 0.1, 5.0,
     1e-2, false},
    {"InvertedPendulum-v4", "inverted_pendulum.xml", MujocoKind::inverted_pendulum, 2, 4, 1, 0,
     no_clip, 0.0, 0.0, 1.0, 0.01, false},
    {"InvertedDoublePendulum-v4", "inverted_double_pendulum.xml",
     MujocoKind::inverted_double_pendulum, 5, 11, 1, 0, 10.0, 0.0, 0.0, 10.0, 0.1, true},
    {"Swimmer-v4", "swimmer.xml", MujocoKind::swimmer, 4, 8, 2, 2, no_clip, 1.0, 1e-4, 0.0, 0.1,
     false},
}};

/// The eight Gymnasium ids.
inline std::vector<std::string> mujoco_task_ids() {
  std::vector<std::string> ids;
  for (const auto& d : mujoco_task_defs) ids.emplace_back(d.id);
  return ids;
}

namespace detail {
struct MjModelDeleter {
  void operator()(mjModel* m) const { mj_deleteModel(m); }
};
struct MjDataDeleter {
  void operator()(mjData* d) const { mj_deleteData(d); }
};
}  // namespace detail

using MjModelPtr = std::unique_ptr<mjModel, detail::MjModelDeleter>;
using MjDataPtr = std::unique_ptr<mjData, detail::MjDataDeleter>;

/// One env instance of a v4 task (see the file comment). Movable, not copyable.
class MujocoTask {
 public:
  /// Takes ownership of `model` (already checked against `def` by the factory).
  MujocoTask(const MujocoTaskDef& def, MjModelPtr model)
      : def_(def), model_(std::move(model)), data_(mj_makeData(model_.get())) {
    WMLOCO_REQUIRE(data_ != nullptr, def_.id, ": mj_makeData failed");
    const mjModel* m = model_.get();
    spec_.name = def_.id;
    spec_.observation = def_.observation;
    spec_.action = m->nu;
    spec_.action_low.resize(m->nu);
    spec_.action_high.resize(m->nu);
    for (int u = 0; u < m->nu; ++u) {
      spec_.action_low[u] = m->actuator_ctrlrange[2 * u];
      spec_.action_high[u] = m->actuator_ctrlrange[2 * u + 1];
    }
    spec_.max_episode_steps = 1000;  // every v4 id is registered with a 1000-step TimeLimit
    spec_.dt = m->opt.timestep * def_.frame_skip;
    if (def_.kind == MujocoKind::ant) torso_ = mj_name2id(m, mjOBJ_BODY, "torso");
    for (int b = 0; b < m->nbody; ++b) total_mass_ += m->body_mass[b];
  }

  const TaskSpec& spec() const { return spec_; }
  const MujocoTaskDef& definition() const { return def_; }
  /// The simulator (tests re-derive observations and rewards from it).
  const mjModel& model() const { return *model_; }
  const mjData& data() const { return *data_; }

  /// `mj_resetData`, qpos0 + U(±s) (all nq), qvel + U(±s) or N(0, s²) (all nv), `mj_forward`.
  void reset(core::Rng& rng, std::span<double> observation) {
    const mjModel* m = model_.get();
    mjData* d = data_.get();
    const double s = def_.reset_noise_scale;
    mj_resetData(m, d);
    for (int i = 0; i < m->nq; ++i) d->qpos[i] = m->qpos0[i] + rng.uniform(-s, s);
    for (int i = 0; i < m->nv; ++i)
      d->qvel[i] = def_.normal_velocity_noise ? s * rng.normal<double>() : rng.uniform(-s, s);
    mj_forward(m, d);
    x_before_ = tracked_x();
    write_observation(observation);
  }

  /// One v4 step: ctrl = action, frame_skip × `mj_step`, `mj_rnePostConstraint`, then the
  /// observation, reward and termination of the task. Does not allocate.
  TaskStep step(std::span<const double> action, std::span<double> observation) {
    const mjModel* m = model_.get();
    mjData* d = data_.get();
    WMLOCO_CHECK_SIZE(static_cast<int>(action.size()), m->nu, "MujocoTask::step action");
    double ctrl_sq = 0;
    for (int u = 0; u < m->nu; ++u) {
      d->ctrl[u] = action[static_cast<std::size_t>(u)];
      ctrl_sq += action[static_cast<std::size_t>(u)] * action[static_cast<std::size_t>(u)];
    }
    for (int k = 0; k < def_.frame_skip; ++k) mj_step(m, d);
    mj_rnePostConstraint(m, d);
    const double x_after = tracked_x();
    const double x_velocity = (x_after - x_before_) / spec_.dt;
    x_before_ = x_after;
    write_observation(observation);

    TaskStep r;
    const double ctrl_cost = def_.ctrl_cost_weight * ctrl_sq;
    switch (def_.kind) {
      case MujocoKind::hopper:
      case MujocoKind::walker2d:
      case MujocoKind::ant:
      case MujocoKind::humanoid:
        r.reward = def_.forward_reward_weight * x_velocity + def_.healthy_reward - ctrl_cost;
        r.terminated = !healthy();
        break;
      case MujocoKind::half_cheetah:
      case MujocoKind::swimmer:
        r.reward = def_.forward_reward_weight * x_velocity - ctrl_cost;
        break;
      case MujocoKind::inverted_pendulum: {
        r.reward = def_.healthy_reward;
        bool finite = true;
        for (std::size_t i = 0; i < observation.size(); ++i)
          finite = finite && std::isfinite(observation[i]);
        r.terminated = !finite || std::abs(observation[1]) > 0.2;
        break;
      }
      case MujocoKind::inverted_double_pendulum: {
        // the tip site: x and z (Gymnasium's `x, _, y = site_xpos[0]`)
        const double x = d->site_xpos[0], y = d->site_xpos[2];
        const double dist_penalty = 0.01 * x * x + (y - 2) * (y - 2);
        const double v1 = d->qvel[1], v2 = d->qvel[2];
        const double vel_penalty = 1e-3 * v1 * v1 + 5e-3 * v2 * v2;
        r.reward = def_.healthy_reward - dist_penalty - vel_penalty;
        r.terminated = y <= 1;
        break;
      }
    }
    return r;
  }

  /// qpos, qvel, act, ctrl, qacc_warmstart (the solver's warm start), time and the cached x
  /// position: everything the next step depends on. Derived mjData fields are not restored by
  /// a load; they are recomputed by the next step.
  template <class Archive>
  void state_fields(Archive& a) {
    mjData* d = data_.get();
    const mjModel* m = model_.get();
    array_field(a, "qpos", d->qpos, m->nq);
    array_field(a, "qvel", d->qvel, m->nv);
    array_field(a, "act", d->act, m->na);
    array_field(a, "ctrl", d->ctrl, m->nu);
    array_field(a, "qacc_warmstart", d->qacc_warmstart, m->nv);
    a.field("time", d->time);
    a.field("x_before", x_before_);
  }

 private:
  MujocoTaskDef def_;
  MjModelPtr model_;
  MjDataPtr data_;
  TaskSpec spec_;
  int torso_ = -1;         // Ant: the body whose xpos is differenced
  double total_mass_ = 0;  // Humanoid: Σ body_mass (world body included, mass 0)
  double x_before_ = 0;    // tracked x after the previous step or reset

  template <class Archive>
  static void array_field(Archive& a, const char* name, mjtNum* p, int n) {
    std::vector<double> v(p, p + n);
    a.field(name, v);
    std::copy(v.begin(), v.end(), p);
  }

  /// The x position whose difference over a step is the forward velocity: qpos[0] (the root
  /// slider) for the planar tasks, Ant's torso xpos (`get_body_com`), Humanoid's mass centre
  /// Σ m·xipos / Σ m.
  double tracked_x() const {
    const mjModel* m = model_.get();
    const mjData* d = data_.get();
    switch (def_.kind) {
      case MujocoKind::ant:
        return d->xpos[3 * torso_];
      case MujocoKind::humanoid: {
        double s = 0;
        for (int b = 0; b < m->nbody; ++b) s += m->body_mass[b] * d->xipos[3 * b];
        return s / total_mass_;
      }
      default:
        return d->qpos[0];
    }
  }

  /// The v4 observation; `position_skip` leading qpos dropped, qvel clipped to ±velocity_clip.
  void write_observation(std::span<double> obs) const {
    const mjModel* m = model_.get();
    const mjData* d = data_.get();
    WMLOCO_CHECK_SIZE(static_cast<Index>(obs.size()), def_.observation, "MujocoTask observation");
    std::size_t k = 0;
    const auto put = [&](double v) { obs[k++] = v; };
    const double c = def_.velocity_clip;
    if (def_.kind == MujocoKind::inverted_double_pendulum) {
      put(d->qpos[0]);
      for (int i = 1; i < m->nq; ++i) put(std::sin(d->qpos[i]));
      for (int i = 1; i < m->nq; ++i) put(std::cos(d->qpos[i]));
      for (int i = 0; i < m->nv; ++i) put(std::clamp(d->qvel[i], -c, c));
      for (int i = 0; i < m->nv; ++i) put(std::clamp(d->qfrc_constraint[i], -10.0, 10.0));
    } else {
      for (int i = def_.position_skip; i < m->nq; ++i) put(d->qpos[i]);
      for (int i = 0; i < m->nv; ++i) put(std::clamp(d->qvel[i], -c, c));
      if (def_.kind == MujocoKind::humanoid) {
        for (int i = 0; i < 10 * m->nbody; ++i) put(d->cinert[i]);
        for (int i = 0; i < 6 * m->nbody; ++i) put(d->cvel[i]);
        for (int i = 0; i < m->nv; ++i) put(d->qfrc_actuator[i]);
        for (int i = 0; i < 6 * m->nbody; ++i) put(d->cfrc_ext[i]);
      }
    }
    WMLOCO_CHECK(k == obs.size(), "observation layout wrote ", k, " of ", obs.size());
  }

  /// v4 `is_healthy` (all tasks here have terminate_when_unhealthy = True).
  bool healthy() const {
    const mjModel* m = model_.get();
    const mjData* d = data_.get();
    switch (def_.kind) {
      case MujocoKind::hopper: {
        // state_vector()[2:] = qpos[2:] and all of qvel within (-100, 100)
        for (int i = 2; i < m->nq; ++i)
          if (!(d->qpos[i] > -100.0 && d->qpos[i] < 100.0)) return false;
        for (int i = 0; i < m->nv; ++i)
          if (!(d->qvel[i] > -100.0 && d->qvel[i] < 100.0)) return false;
        const double z = d->qpos[1], angle = d->qpos[2];
        return z > 0.7 && z < std::numeric_limits<double>::infinity() && angle > -0.2 &&
               angle < 0.2;
      }
      case MujocoKind::walker2d: {
        const double z = d->qpos[1], angle = d->qpos[2];
        return z > 0.8 && z < 2.0 && angle > -1.0 && angle < 1.0;
      }
      case MujocoKind::ant: {
        for (int i = 0; i < m->nq; ++i)
          if (!std::isfinite(d->qpos[i])) return false;
        for (int i = 0; i < m->nv; ++i)
          if (!std::isfinite(d->qvel[i])) return false;
        return d->qpos[2] >= 0.2 && d->qpos[2] <= 1.0;  // closed interval in v4
      }
      case MujocoKind::humanoid:
        return d->qpos[2] > 1.0 && d->qpos[2] < 2.0;
      default:
        return true;
    }
  }
};

static_assert(ArchivableTask<MujocoTask>);

namespace detail {

inline const MujocoTaskDef& find_mujoco_task(const std::string& id) {
  for (const auto& d : mujoco_task_defs)
    if (id == d.id) return d;
  std::string valid;
  for (const auto& d : mujoco_task_defs) valid += std::string(valid.empty() ? "" : ", ") + d.id;
  WMLOCO_REQUIRE(false, "gym::make_mujoco_task: unknown id '", id, "'; valid ids: ", valid);
  return mujoco_task_defs[0];  // unreachable
}

/// Loads `def.file` from `model_dir` and checks it has the v4 sizes.
inline MjModelPtr load_mujoco_model(const MujocoTaskDef& def, const std::string& model_dir) {
  const std::string path = model_dir + "/" + def.file;
  char err[1000] = "";
  MjModelPtr m(mj_loadXML(path.c_str(), nullptr, err, sizeof err));
  WMLOCO_REQUIRE(m != nullptr, "gym::make_mujoco_task: MuJoCo could not load '", path, "' for ",
                 def.id, ": ", err);
  // the observation size the v4 layout gives for this model
  Index obs = 0;
  if (def.kind == MujocoKind::inverted_double_pendulum) {
    obs = 1 + 2 * (m->nq - 1) + 2 * m->nv;
  } else {
    obs = m->nq - def.position_skip + m->nv;
    if (def.kind == MujocoKind::humanoid) obs += 22 * m->nbody + m->nv;
  }
  WMLOCO_REQUIRE(m->nu == def.action && obs == def.observation, "gym::make_mujoco_task: '", path,
                 "' has ", m->nu, " actuators and gives ", obs, " observations; ", def.id, " has ",
                 def.action, " and ", def.observation);
  for (int u = 0; u < m->nu; ++u)
    WMLOCO_REQUIRE(m->actuator_ctrllimited[u], "gym::make_mujoco_task: '", path, "': actuator ", u,
                   " has no ctrlrange (the action bounds)");
  if (def.kind == MujocoKind::ant)
    WMLOCO_REQUIRE(mj_name2id(m.get(), mjOBJ_BODY, "torso") >= 0, "gym::make_mujoco_task: '", path,
                   "' has no body 'torso'");
  if (def.kind == MujocoKind::inverted_double_pendulum)
    WMLOCO_REQUIRE(m->nsite >= 1, "gym::make_mujoco_task: '", path, "' has no tip site");
  return m;
}

}  // namespace detail

/// One task instance of Gymnasium id `id` (one of `mujoco_task_ids()`), its model read from
/// `model_dir`/<file>. Throws `wmloco::Error` for an unknown id (listing the valid ones) or a
/// model MuJoCo refuses (naming the file and MuJoCo's message).
inline MujocoTask make_mujoco_task(const std::string& id,
                                   const std::string& model_dir = default_model_dir()) {
  const MujocoTaskDef& def = detail::find_mujoco_task(id);
  return MujocoTask(def, detail::load_mujoco_model(def, model_dir));
}

/// `count` instances of `id` (for `VecEnv`), the model parsed once and copied per instance.
inline std::vector<MujocoTask> make_mujoco_tasks(
    const std::string& id, Index count, const std::string& model_dir = default_model_dir()) {
  WMLOCO_REQUIRE(count >= 1, "gym::make_mujoco_tasks: count must be >= 1, got ", count);
  const MujocoTaskDef& def = detail::find_mujoco_task(id);
  const MjModelPtr base = detail::load_mujoco_model(def, model_dir);
  std::vector<MujocoTask> tasks;
  tasks.reserve(static_cast<std::size_t>(count));
  for (Index e = 0; e < count; ++e) {
    MjModelPtr m(mj_copyModel(nullptr, base.get()));
    WMLOCO_REQUIRE(m != nullptr, "gym::make_mujoco_tasks: mj_copyModel failed for ", id);
    tasks.emplace_back(def, std::move(m));
  }
  return tasks;
}

}  // namespace wmloco::gym
