// The task on the MuJoCo binding of examples/mujoco: the same LocomotionTask code, a real
// second backend. Compiled only when MuJoCo is found (tests/env/extra.cmake).
#ifdef WMLOCO_HAVE_MUJOCO
#include <catch2/catch.hpp>

#include <cmath>

#include <wmloco/env/task.hpp>

#include "../../examples/mujoco/mujoco_sim.hpp"

using namespace wmloco;

static_assert(env::Env<env::LocomotionTask<mujoco_example::MujocoSim, float>>);

TEST_CASE("mujoco: the task runs unchanged on MuJoCo and the G1 stands", "[env][mujoco]") {
  mujoco_example::MujocoSimConfig sc;
  sc.num_envs = 2;
  mujoco_example::MujocoSim sim(sc);
  REQUIRE(sim.num_joints() == 12);
  REQUIRE(env::body_index(sim, "pelvis") == 0);
  env::Config c;
  c.num_envs = 2;
  c.randomization.push = false;
  env::LocomotionTask<mujoco_example::MujocoSim, double> task(c, sim);
  env::Observations<double> obs;
  env::StepInfo<double> info;
  task.reset_all(obs);
  CHECK(task.spec().proprio == 210);
  const MatX<double> zero = MatX<double>::Zero(12, 2);
  for (int k = 0; k < 25; ++k) {
    task.step(zero, obs, info);
    for (Index e = 0; e < 2; ++e) REQUIRE(info.reason[std::size_t(e)] == env::Termination::none);
  }
  // after 0.5 s of holding the default pose both feet carry the robot's weight
  for (Index e = 0; e < 2; ++e) {
    CHECK(info.foot_contact(0, e) == 1.0);
    CHECK(info.foot_contact(1, e) == 1.0);
    const Index lf = env::body_index(sim, "left_ankle_roll_link");
    const Index rf = env::body_index(sim, "right_ankle_roll_link");
    const double fz = sim.contact_forces()(3 * lf + 2, e) + sim.contact_forces()(3 * rf + 2, e);
    const double weight = 9.81 * (35.0 + task.added_mass_of(e));
    CHECK(fz == Approx(weight).epsilon(0.35));
    CHECK(obs.depth.col(e).minCoeff() < 1.0);  // the camera sees the ground
  }
  CHECK(obs.proprio.allFinite());
}

TEST_CASE("mujoco: a tilted start is a fall, as on the reference stepper", "[env][mujoco]") {
  mujoco_example::MujocoSimConfig sc;
  sc.num_envs = 1;
  mujoco_example::MujocoSim sim(sc);
  env::Config c;
  env::LocomotionTask<mujoco_example::MujocoSim, double> task(c, sim);
  env::Observations<double> obs;
  env::StepInfo<double> info;
  task.reset_all(obs);
  MatX<double> pose(7, 1);
  const Quat<double> q = core::quat_from_rpy(1.3, 0.0, 0.0);
  pose << 1.0, 4.0, 0.9, q.w(), q.x(), q.y(), q.z();
  const std::vector<Index> envs{0};
  MatX<double> joints = MatX<double>::Zero(12, 1);
  sim.reset(envs, pose, joints);
  task.step(MatX<double>::Zero(12, 1), obs, info);
  CHECK(info.reason[0] == env::Termination::fall);
}
#endif
