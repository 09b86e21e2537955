#pragma once
/// \file Joint PD actuation evaluated at the physics rate, with the motors' torque limits.

#include <algorithm>

#include <wmloco/core/check.hpp>
#include <wmloco/sim/model.hpp>

namespace wmloco::sim {

/// τ = clamp(kp (q* − q) − kd q̇, ±torque_limit) for every actuator, written into `data.tau`
/// (other dofs get 0). The kd of an unsaturated actuator is also made implicit
/// (`data.implicit_damping`), which keeps stiff low-inertia joints (ankles) stable at 5 ms.
/// \param kp, kd gains per actuator [N·m/rad, N·m·s/rad]
/// \param targets joint position targets per actuator [rad]
/// \param applied output: the applied (clamped) torque per actuator [N·m]
inline void apply_pd(const Model& model, Data& data, const ConstVecRef<double>& kp,
                     const ConstVecRef<double>& kd, const ConstVecRef<double>& targets,
                     VecRef<double> applied) {
  const auto na = static_cast<Index>(model.actuators.size());
  WMLOCO_CHECK_SIZE(kp.size(), na, "apply_pd kp");
  WMLOCO_CHECK_SIZE(kd.size(), na, "apply_pd kd");
  WMLOCO_CHECK_SIZE(targets.size(), na, "apply_pd targets");
  WMLOCO_CHECK_SIZE(applied.size(), na, "apply_pd applied");
  data.tau.setZero();
  data.implicit_damping.setZero();
  for (Index i = 0; i < na; ++i) {
    const Actuator& a = model.actuators[static_cast<std::size_t>(i)];
    const Body& b = model.bodies[static_cast<std::size_t>(a.body)];
    const double raw = kp[i] * (targets[i] - data.q[b.q_index]) - kd[i] * data.v[b.v_index];
    const double tau = std::clamp(raw, -a.torque_limit, a.torque_limit);
    applied[i] = tau;
    data.tau[b.v_index] += tau;
    if (tau == raw) data.implicit_damping[b.v_index] += kd[i];
  }
}

}  // namespace wmloco::sim
