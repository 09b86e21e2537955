// The reward stage of one control step for the paper's batch (4096 envs): the whole Stairs and
// Stones schedules through the RewardManager, and six of the simplest terms through the manager
// against the same arithmetic fused by hand into one loop over envs (the anchor, same run).
// Figures are per env-step; the goal is a negligible share of an env step (≪ 1 µs per env).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <string>

#include "support/bench.hpp"
#include <wmloco/core/rng.hpp>
#include <wmloco/rewards/manager.hpp>

using namespace wmloco;
using S = float;

namespace {

constexpr Index envs = 4096;
constexpr Index joints = 12;
constexpr Index regions = 10;
constexpr Index stones = 32;

// a plausible walking step: random states in their physical ranges
rewards::StepInputs<S> make_inputs(core::Rng& rng) {
  rewards::StepInputs<S> in;
  const auto u = [&](Index rows, S lo, S hi) {
    MatX<S> m(rows, envs);
    for (Index i = 0; i < m.size(); ++i) m.data()[i] = rng.uniform(lo, hi);
    return m;
  };
  const auto flags = [&](Index rows, S p) {
    MatX<S> m(rows, envs);
    for (Index i = 0; i < m.size(); ++i) m.data()[i] = rng.uniform<S>() < p ? S(1) : S(0);
    return m;
  };
  in.base_lin_vel = u(3, -1, 1);
  in.base_ang_vel = u(3, -1, 1);
  in.projected_gravity = u(3, -0.1f, 0.1f);
  in.projected_gravity.row(2).setConstant(-0.99f);
  in.torso_projected_gravity = in.projected_gravity;
  in.base_yaw = u(1, -3, 3);
  in.target_heading = u(1, -3, 3);
  in.command = u(3, -1, 1);
  in.joint_pos = u(joints, -1, 1);
  in.joint_vel = u(joints, -5, 5);
  in.joint_vel_prev = u(joints, -5, 5);
  in.joint_torque = u(joints, -80, 80);
  in.default_joint_pos = VecX<S>::Zero(joints);
  in.joint_pos_lower = VecX<S>::Constant(joints, -1.2f);
  in.joint_pos_upper = VecX<S>::Constant(joints, 1.2f);
  in.joint_vel_limit = VecX<S>::Constant(joints, 20);
  in.torque_limit = VecX<S>::Constant(joints, 88);
  in.action = u(joints, -1, 1);
  in.prev_action = u(joints, -1, 1);
  in.foot_contact = flags(2, 0.6f);
  in.foot_force = u(2, 0, 600);
  in.foot_vel = u(6, -1, 1);
  in.foot_projected_gravity = u(6, -0.1f, 0.1f);
  in.foot_support_ratio = u(2, 0, 1);
  in.foot_pos = u(6, -0.3f, 0.3f);
  in.foot_height = u(2, 0, 0.2f);
  in.base_height = u(1, 0.6f, 0.9f);
  in.boundary_points = u(1, 0, 3).array().floor().matrix();
  in.riser_points = u(1, 0, 3).array().floor().matrix();
  // each foot overlaps one tread and one stone, as a real foot does
  in.tread_ratio = MatX<S>::Zero(2 * regions, envs);
  in.stone_ratio = MatX<S>::Zero(2 * stones, envs);
  for (Index j = 0; j < envs; ++j)
    for (Index f = 0; f < 2; ++f) {
      in.tread_ratio(2 * static_cast<Index>(rng.below(regions)) + f, j) = rng.uniform<S>();
      in.stone_ratio(2 * static_cast<Index>(rng.below(stones)) + f, j) = rng.uniform<S>();
    }
  in.tread_depth = MatX<S>::Constant(regions, envs, 0.27f);
  in.stone_plateau_ratio = u(2 * stones, 0, 1);
  in.stone_lane = u(stones, -1, 2).array().floor().matrix();
  in.pillar_contacts = flags(1, 0.05f);
  in.undesired_contacts = flags(1, 0.05f);
  in.terminated = flags(1, 0.01f);
  in.timed_out = flags(1, 0.001f);
  in.episode_time = u(1, 0, 20);
  in.dt = 0.02f;
  return in;
}

// the six simplest terms, weights as in both schedules
const rewards::Schedule simple = {"simple",
                                  {{"tracking_lin_vel", 3.0},
                                   {"alive", 0.5},
                                   {"ang_vel_xy_l2", -0.05},
                                   {"lin_vel_z_l2", -2.0},
                                   {"joint_torque_l2", -1.5e-7},
                                   {"joint_vel_l2", -1e-4}}};

// the anchor: the same six terms, weighted and dt-scaled, fused into one pass over the envs
void fused_simple(const rewards::StepInputs<S>& in, RowVecX<S>& total) {
  const S dt = in.dt;
  const S w_lin = S(3.0) * dt, w_alive = S(0.5) * dt, w_ang = S(-0.05) * dt;
  const S w_vz = S(-2.0) * dt, w_tau = S(-1.5e-7) * dt, w_qd = S(-1e-4) * dt;
  for (Index j = 0; j < envs; ++j) {
    const S* v = in.base_lin_vel.col(j).data();
    const S* w = in.base_ang_vel.col(j).data();
    const S* c = in.command.col(j).data();
    const S ex = c[0] - v[0], ey = c[1] - v[1];
    S tau2 = 0, qd2 = 0;
    const S* tau = in.joint_torque.col(j).data();
    const S* qd = in.joint_vel.col(j).data();
    for (Index k = 0; k < joints; ++k) {
      tau2 += tau[k] * tau[k];
      qd2 += qd[k] * qd[k];
    }
    total[j] = w_lin * std::exp(-(ex * ex + ey * ey) / S(0.25)) + w_alive +
               w_ang * (w[0] * w[0] + w[1] * w[1]) + w_vz * v[2] * v[2] + w_tau * tau2 +
               w_qd * qd2;
  }
}

// best-of-7 thread CPU time per call: less sensitive than wall time to other processes on a
// shared machine (printed next to the wall-clock figures, not as a JSON comparison)
template <class Fn>
double cpu_seconds_per_call(Fn&& fn, int calls = 50) {
  const auto now = [] {
    timespec ts{};
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
    return double(ts.tv_sec) + 1e-9 * double(ts.tv_nsec);
  };
  fn();
  double best = 1e30;
  for (int r = 0; r < 7; ++r) {
    const double t0 = now();
    for (int i = 0; i < calls; ++i) fn();
    best = std::min(best, (now() - t0) / calls);
  }
  return best;
}

}  // namespace

int main() {
  core::Rng rng(7, 0);
  const auto in = make_inputs(rng);
  RowVecX<S> total(envs), anchor(envs);

  rewards::RewardManager<S> small({}, simple, envs);
  small.compute(in, total);
  fused_simple(in, anchor);
  const double diff = (total - anchor).cwiseAbs().maxCoeff();
  std::printf("simple terms: manager vs fused max |difference| = %.3g\n", diff);

  const double t_anchor = bench::seconds_per_call([&] {
    fused_simple(in, anchor);
    bench::keep(anchor);
  });
  const double t_small = bench::seconds_per_call([&] {
    small.compute(in, total);
    bench::keep(total);
  });
  const double per = 1e9 / double(envs);
  bench::report("rewards_compose", "6 simplest terms, N=4096", t_small * per, t_anchor * per,
                "fused_loop_6_terms", "ns/env-step");
  const double c_anchor = cpu_seconds_per_call([&] {
    fused_simple(in, anchor);
    bench::keep(anchor);
  });
  const double c_small = cpu_seconds_per_call([&] {
    small.compute(in, total);
    bench::keep(total);
  });
  std::printf("cpu time: fused 6 terms %.2f ns/env-step, manager 6 terms %.2f ns/env-step\n",
              c_anchor * per, c_small * per);

  for (const char* label : {"stairs", "stones"}) {
    const auto schedule = rewards::builtin_schedule(label);
    rewards::RewardManager<S> m({}, schedule, envs);
    const double t = bench::seconds_per_call([&] {
      m.compute(in, total);
      bench::keep(total);
    });
    const std::string name = std::string(label) + " schedule (" +
                             std::to_string(schedule.entries.size()) + " terms), N=4096";
    bench::report("rewards_compose", name, t * per, t_anchor * per, "fused_loop_6_terms",
                  "ns/env-step");
    rewards::RewardManager<S> unchecked({.check_finite = false}, schedule, envs);
    const double tu = bench::seconds_per_call([&] {
      unchecked.compute(in, total);
      bench::keep(total);
    });
    bench::report("rewards_compose", std::string(label) + " without finite guard, N=4096",
                  tu * per, t_anchor * per, "fused_loop_6_terms", "ns/env-step");
    const double c = cpu_seconds_per_call([&] {
      m.compute(in, total);
      bench::keep(total);
    });
    std::printf("%s: %.3g env-steps/s through the whole schedule (wall); cpu time %.2f "
                "ns/env-step\n", label, 1.0 / (t / envs), c * per);
  }
  return 0;
}
