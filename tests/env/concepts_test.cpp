#include <catch2/catch.hpp>

#include <array>
#include <vector>

#include <wmloco/env/concepts.hpp>

using namespace wmloco;

namespace {

// The smallest type that models env::RobotSim: every member exists, with the documented
// shapes, and nothing else. Generic code instantiated with it can use nothing beyond the
// concept.
struct RobotSimArchetype {
  static constexpr env::SimCapabilities capabilities{};
  Index n = 2, j = 3;
  std::array<std::string, 3> joints{"a", "b", "c"};
  std::array<std::string, 2> bodies{"pelvis", "foot"};
  MatX<double> m3 = MatX<double>::Zero(3, 2), m4 = MatX<double>::Zero(4, 2);
  MatX<double> mj = MatX<double>::Zero(3, 2), mb3 = MatX<double>::Zero(6, 2);
  MatX<double> mb4 = MatX<double>::Zero(8, 2);
  VecX<double> t = VecX<double>::Zero(2);
  std::vector<std::uint8_t> flags = std::vector<std::uint8_t>(2, 0);
  int steps = 0;

  Index num_envs() const { return n; }
  Index num_joints() const { return j; }
  double physics_dt() const { return 0.005; }
  int decimation() const { return 4; }
  std::span<const std::string> joint_names() const { return joints; }
  std::span<const std::string> body_names() const { return bodies; }
  void load_terrain(std::span<const core::Aabb<double>>, double) {}
  void reset(std::span<const Index> envs, const ConstMatRef<double>& pose,
             const ConstMatRef<double>&) {
    for (std::size_t k = 0; k < envs.size(); ++k) {
      m3.col(envs[k]) = pose.col(Index(k)).head<3>();
      t[envs[k]] = 0;
    }
  }
  void step(const ConstMatRef<double>&) {
    ++steps;
    t.array() += 0.02;
  }
  void set_friction(Index, double) {}
  void set_added_base_mass(Index, double) {}
  void push(Index, const Vec3<double>&) {}
  const MatX<double>& base_position() const { return m3; }
  const MatX<double>& base_orientation() const { return m4; }
  const MatX<double>& base_lin_vel_world() const { return m3; }
  const MatX<double>& base_ang_vel_world() const { return m3; }
  const MatX<double>& base_lin_vel_base() const { return m3; }
  const MatX<double>& base_ang_vel_base() const { return m3; }
  const MatX<double>& joint_pos() const { return mj; }
  const MatX<double>& joint_vel() const { return mj; }
  const MatX<double>& joint_torque() const { return mj; }
  const MatX<double>& body_positions() const { return mb3; }
  const MatX<double>& body_orientations() const { return mb4; }
  const MatX<double>& contact_forces() const { return mb3; }
  const VecX<double>& time() const { return t; }
  std::span<const std::uint8_t> blown_up() const { return flags; }
};

// generic code of the kind the task writes: reset everyone, hold the current joint positions
// for a while, report the mean base height of the envs that did not blow up
template <env::RobotSim Sim>
double hold_and_measure(Sim& sim, double height, int control_steps) {
  const Index n = sim.num_envs();
  std::vector<Index> envs;
  MatX<double> pose = MatX<double>::Zero(7, n);
  for (Index e = 0; e < n; ++e) {
    envs.push_back(e);
    pose(2, e) = height;
    pose(3, e) = 1;
  }
  const MatX<double> joints = MatX<double>::Zero(sim.num_joints(), n);
  sim.reset(envs, pose, joints);
  MatX<double> targets = sim.joint_pos();
  for (int k = 0; k < control_steps; ++k) sim.step(targets);
  double sum = 0;
  int alive = 0;
  const auto flags = std::span<const std::uint8_t>(sim.blown_up());
  const ConstMatRef<double> base = sim.base_position();
  for (Index e = 0; e < n; ++e)
    if (!flags[std::size_t(e)]) {
      sum += base(2, e);
      ++alive;
    }
  return alive ? sum / alive : 0;
}

}  // namespace

static_assert(env::RobotSim<RobotSimArchetype>);
static_assert(!env::RobotSim<int>);

TEST_CASE("generic RobotSim code runs on the archetype", "[env][concepts]") {
  RobotSimArchetype sim;
  CHECK(hold_and_measure(sim, 0.78, 10) == 0.78);
  CHECK(sim.steps == 10);
  CHECK(sim.time()[1] == Approx(0.2));
  CHECK(env::body_index(sim, "foot") == 1);
  CHECK(env::body_index(sim, "hand") == -1);
}
