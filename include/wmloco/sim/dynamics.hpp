#pragma once
/// \file Floating-base rigid-body dynamics in generalised coordinates, in absolute (world)
/// coordinates (Featherstone, "Rigid Body Dynamics Algorithms", 2008, ch. 5–7):
/// forward kinematics, RNEA (inverse dynamics), CRBA (joint-space inertia) and ABA (forward
/// dynamics). Equation of motion: H(q)·q̈ + C(q, q̇) = τ + Σ Jᵢᵀ fᵢ, where H includes the joint
/// armature and C includes gravity, velocity products and `Data::external_force`.
/// None of these allocates.

#include <wmloco/core/check.hpp>
#include <wmloco/sim/model.hpp>
#include <wmloco/sim/spatial.hpp>

namespace wmloco::sim {

/// Number of velocity coordinates of a body's joint.
inline int joint_dofs(const Body& b) {
  return b.joint == JointType::free ? 6 : b.joint == JointType::hinge ? 1 : 0;
}

namespace detail {

// body i's pose (rotation, origin) from its parent's and its joint's q
inline void body_pose(const Model& model, Data& data, int i, const ConstVecRef<double>& q) {
  const auto ui = static_cast<std::size_t>(i);
  const Body& b = model.bodies[ui];
  Mat3d& r = data.body_rotation[ui];
  Vec3d& p = data.body_position[ui];
  if (b.joint == JointType::free) {
    p = q.segment<3>(b.q_index);
    r = Quatd(q[b.q_index + 3], q[b.q_index + 4], q[b.q_index + 5], q[b.q_index + 6])
            .normalized()
            .toRotationMatrix();
    return;
  }
  const Mat3d& rp = b.parent < 0 ? Mat3d::Identity().eval()
                                 : data.body_rotation[static_cast<std::size_t>(b.parent)];
  const Vec3d pp =
      b.parent < 0 ? Vec3d::Zero() : data.body_position[static_cast<std::size_t>(b.parent)];
  p = pp + rp * b.pos;
  if (b.joint == JointType::hinge) {
    // Rodrigues on the rotations add_body derived: one 3 × 3 product, not three and a
    // quaternion and an angle-axis conversion
    const double angle = q[b.q_index];
    r.noalias() = rp * (b.rotation + std::sin(angle) * b.rotation_sin +
                        (1 - std::cos(angle)) * b.rotation_versin);
  } else {
    r.noalias() = rp * b.rotation;
  }
}

}  // namespace detail

/// Body poses only (`data.body_rotation`, `data.body_position`) for q: what a read-back of
/// the state needs, without the velocities and inertias of `forward_kinematics`.
inline void body_poses(const Model& model, Data& data, const ConstVecRef<double>& q) {
  WMLOCO_CHECK_SIZE(q.size(), model.nq, "body_poses q");
  for (int i = 0; i < model.body_count(); ++i) detail::body_pose(model, data, i, q);
}

/// Body poses, spatial velocities, world inertias and motion subspaces for (q, v).
/// \param q positions (nq); free-joint quaternions are normalised on the fly
/// \param v velocities (nv)
/// \post data.body_rotation / body_position / body_velocity / body_inertia / motion_subspace
inline void forward_kinematics(const Model& model, Data& data, const ConstVecRef<double>& q,
                               const ConstVecRef<double>& v) {
  WMLOCO_CHECK_SIZE(q.size(), model.nq, "forward_kinematics q");
  WMLOCO_CHECK_SIZE(v.size(), model.nv, "forward_kinematics v");
  for (int i = 0; i < model.body_count(); ++i) {
    const auto ui = static_cast<std::size_t>(i);
    const Body& b = model.bodies[ui];
    detail::body_pose(model, data, i, q);
    const Mat3d& r = data.body_rotation[ui];
    const Vec3d& p = data.body_position[ui];
    Vec6 vel = b.parent < 0 ? Vec6::Zero() : data.body_velocity[static_cast<std::size_t>(b.parent)];
    if (b.joint == JointType::free) {
      for (int k = 0; k < 3; ++k) {
        const Vec3d axis = r.col(k);
        auto sw = data.motion_subspace.col(b.v_index + k);
        sw.head<3>() = axis;
        sw.tail<3>() = p.cross(axis);
        auto sv = data.motion_subspace.col(b.v_index + 3 + k);
        sv.head<3>().setZero();
        sv.tail<3>() = axis;
      }
      vel += data.motion_subspace.middleCols<6>(b.v_index) * v.segment<6>(b.v_index);
    } else if (b.joint == JointType::hinge) {
      const Vec3d axis = r * b.axis;
      auto s = data.motion_subspace.col(b.v_index);
      s.head<3>() = axis;
      s.tail<3>() = p.cross(axis);
      vel += s * v[b.v_index];
    }
    data.body_velocity[ui] = vel;
    data.body_inertia[ui] = b.inertia.transformed(r, p);
  }
  // mass added at the root's centre of mass leaves its rotational inertia about it unchanged
  if (!data.body_inertia.empty()) data.body_inertia[0].mass = data.root_mass;
}

/// Velocity [m/s] (world) of a point `p` (world) fixed to body `body`, from the last kinematics.
inline Vec3d point_velocity(const Data& data, int body, const Vec3d& p) {
  const Vec6& v = data.body_velocity[static_cast<std::size_t>(body)];
  return v.tail<3>() + v.head<3>().cross(p);
}

/// The rows Dᵀ·J_p(q) (K × nv): velocity of world point `p` on `body` along each of the K world
/// directions in the rows of `directions`, in one walk up the chain.
/// \param rows output, K × nv; entries of dofs that do not move the point are set to 0
template <int K, class Rows>
void point_directions_jacobian(const Model& model, const Data& data, int body, const Vec3d& p,
                               const Eigen::Matrix<double, K, 3>& directions, Rows&& rows) {
  rows.setZero();
  for (int j = body; j >= 0; j = model.bodies[static_cast<std::size_t>(j)].parent) {
    const Body& b = model.bodies[static_cast<std::size_t>(j)];
    for (int k = 0; k < joint_dofs(b); ++k) {
      const auto s = data.motion_subspace.col(b.v_index + k);
      // the point's linear velocity per unit dof velocity: v_o + ω × p
      const Vec3d jp = s.tail<3>() + s.head<3>().cross(p);
      rows.col(b.v_index + k) = directions * jp;
    }
  }
}

/// The row dᵀ·J_p(q) (1 × nv): velocity of world point `p` on `body` along world direction `d`.
/// \param row output, nv entries; entries of dofs that do not move the point are set to 0
template <class Row>
void point_direction_jacobian(const Model& model, const Data& data, int body, const Vec3d& p,
                              const Vec3d& d, Row&& row) {
  point_directions_jacobian<1>(model, data, body, p, d.transpose(), row);
}

namespace detail {

inline Vec6 gravity_acceleration(const Model& model) {
  Vec6 a = Vec6::Zero();
  a.tail<3>() = -model.gravity;
  return a;
}

// rnea over fresh kinematics: τ = H q̈ + C (armature included)
inline void rnea_from_kinematics(const Model& model, Data& data, const ConstVecRef<double>& v,
                                 const ConstVecRef<double>& a, VecRef<double> tau) {
  const Vec6 a0 = gravity_acceleration(model);
  const int nb = model.body_count();
  for (int i = 0; i < nb; ++i) {
    const auto ui = static_cast<std::size_t>(i);
    const Body& b = model.bodies[ui];
    Vec6 acc = b.parent < 0 ? a0 : data.body_acceleration[static_cast<std::size_t>(b.parent)];
    // at the joint's fixed size: through a dynamic-width block, Eigen dispatches a GEMV
    if (b.joint == JointType::hinge) {
      const auto s = data.motion_subspace.col(b.v_index);
      const Vec6 vj = s * v[b.v_index];
      acc += s * a[b.v_index] + cross_motion(data.body_velocity[ui], vj);
    } else if (b.joint == JointType::free) {
      const auto s = data.motion_subspace.middleCols<6>(b.v_index);
      const Vec6 vj = s * v.segment<6>(b.v_index);
      acc += s * a.segment<6>(b.v_index) + cross_motion(data.body_velocity[ui], vj);
    }
    data.body_acceleration[ui] = acc;
    const RigidInertia& in = data.body_inertia[ui];
    data.body_force[ui] = in.apply(acc) +
                          cross_force(data.body_velocity[ui], in.apply(data.body_velocity[ui])) -
                          data.external_force[ui];
  }
  for (int i = nb - 1; i >= 0; --i) {
    const auto ui = static_cast<std::size_t>(i);
    const Body& b = model.bodies[ui];
    if (b.joint == JointType::hinge) {
      tau[b.v_index] =
          data.motion_subspace.col(b.v_index).dot(data.body_force[ui]) + b.armature * a[b.v_index];
    } else if (b.joint == JointType::free) {
      tau.segment<6>(b.v_index) =
          data.motion_subspace.middleCols<6>(b.v_index).transpose() * data.body_force[ui];
    }
    if (b.parent >= 0) data.body_force[static_cast<std::size_t>(b.parent)] += data.body_force[ui];
  }
}

// crba over fresh kinematics: H (armature on the hinge diagonal)
inline void crba_from_kinematics(const Model& model, Data& data) {
  const int nb = model.body_count();
  for (int i = 0; i < nb; ++i)
    data.composite[static_cast<std::size_t>(i)] = data.body_inertia[static_cast<std::size_t>(i)];
  for (int i = nb - 1; i > 0; --i) {
    const int parent = model.bodies[static_cast<std::size_t>(i)].parent;
    const auto ui = static_cast<std::size_t>(i);
    if (parent >= 0) data.composite[static_cast<std::size_t>(parent)].add(data.composite[ui]);
  }
  auto& h = data.mass_matrix;
  for (int i = 0; i < nb; ++i) {
    const Body& b = model.bodies[static_cast<std::size_t>(i)];
    const int n = joint_dofs(b);
    for (int k = 0; k < n; ++k) {
      const int col = b.v_index + k;
      const Vec6 f =
          data.composite[static_cast<std::size_t>(i)].apply(data.motion_subspace.col(col));
      for (int j = i; j >= 0; j = model.bodies[static_cast<std::size_t>(j)].parent) {
        const Body& bj = model.bodies[static_cast<std::size_t>(j)];
        for (int l = 0; l < joint_dofs(bj); ++l) {
          const int row = bj.v_index + l;
          if (j == i && row > col) continue;
          const double hv = data.motion_subspace.col(row).dot(f);
          h(row, col) = hv;
          h(col, row) = hv;
        }
      }
    }
    if (b.joint == JointType::hinge) h(b.v_index, b.v_index) += b.armature;
  }
}

}  // namespace detail

/// Inverse dynamics (RNEA, Featherstone Table 5.1): τ = H(q)·q̈ + C(q, q̇), with gravity and
/// `data.external_force` (world spatial forces on the bodies) in C.
/// \param q (nq), v (nv), a (nv) \param tau output (nv) [N·m, N]
inline void rnea(const Model& model, Data& data, const ConstVecRef<double>& q,
                 const ConstVecRef<double>& v, const ConstVecRef<double>& a, VecRef<double> tau) {
  WMLOCO_CHECK_SIZE(a.size(), model.nv, "rnea a");
  WMLOCO_CHECK_SIZE(tau.size(), model.nv, "rnea tau");
  forward_kinematics(model, data, q, v);
  detail::rnea_from_kinematics(model, data, v, a, tau);
}

/// Joint-space inertia matrix H(q) (CRBA, Featherstone Table 6.2), armature included; written
/// to `data.mass_matrix` (nv × nv, both triangles). Velocities are taken as zero.
inline const MatX<double>& crba(const Model& model, Data& data, const ConstVecRef<double>& q) {
  data.rhs.setZero();
  forward_kinematics(model, data, q, data.rhs);
  detail::crba_from_kinematics(model, data);
  return data.mass_matrix;
}

/// Forward dynamics q̈ = H⁻¹(τ − C) by the articulated-body algorithm (Featherstone Table 7.1,
/// in absolute coordinates); written to `data.qacc`.
/// \param q (nq), v (nv), tau (nv) applied generalised forces
inline const VecX<double>& aba(const Model& model, Data& data, const ConstVecRef<double>& q,
                               const ConstVecRef<double>& v, const ConstVecRef<double>& tau) {
  WMLOCO_CHECK_SIZE(tau.size(), model.nv, "aba tau");
  forward_kinematics(model, data, q, v);
  const int nb = model.body_count();
  for (int i = 0; i < nb; ++i) {
    const auto ui = static_cast<std::size_t>(i);
    const Body& b = model.bodies[ui];
    const int n = joint_dofs(b);
    const RigidInertia& in = data.body_inertia[ui];
    data.aba_inertia[ui] = in.matrix();
    data.aba_bias[ui] = cross_force(data.body_velocity[ui], in.apply(data.body_velocity[ui])) -
                        data.external_force[ui];
    data.aba_c[ui].setZero();
    if (n > 0) {
      const Vec6 vj = data.motion_subspace.middleCols(b.v_index, n) * v.segment(b.v_index, n);
      data.aba_c[ui] = cross_motion(data.body_velocity[ui], vj);
    }
  }
  for (int i = nb - 1; i >= 0; --i) {
    const auto ui = static_cast<std::size_t>(i);
    const Body& b = model.bodies[ui];
    const Mat6& ia = data.aba_inertia[ui];
    const Vec6& pa = data.aba_bias[ui];
    if (b.joint == JointType::free) {
      const auto s = data.motion_subspace.middleCols<6>(b.v_index);
      data.aba_u.middleCols<6>(b.v_index) = ia * s;
      data.aba_uu.segment<6>(b.v_index) = tau.segment<6>(b.v_index) - s.transpose() * pa;
      continue;  // a free joint sits on a root: nothing to pass up
    }
    Mat6 ia_up = ia;
    Vec6 pa_up = pa + ia * data.aba_c[ui];
    if (b.joint == JointType::hinge) {
      const Vec6 s = data.motion_subspace.col(b.v_index);
      const Vec6 u = ia * s;
      const double d = s.dot(u) + b.armature;
      const double uu = tau[b.v_index] - s.dot(pa);
      data.aba_u.col(b.v_index) = u;
      data.aba_dinv[b.v_index] = 1 / d;
      data.aba_uu[b.v_index] = uu;
      ia_up.noalias() -= u * u.transpose() / d;
      pa_up = pa + ia_up * data.aba_c[ui] + u * (uu / d);
    }
    if (b.parent >= 0) {
      data.aba_inertia[static_cast<std::size_t>(b.parent)] += ia_up;
      data.aba_bias[static_cast<std::size_t>(b.parent)] += pa_up;
    }
  }
  const Vec6 a0 = detail::gravity_acceleration(model);
  for (int i = 0; i < nb; ++i) {
    const auto ui = static_cast<std::size_t>(i);
    const Body& b = model.bodies[ui];
    const Vec6 a_in =
        (b.parent < 0 ? a0 : data.body_acceleration[static_cast<std::size_t>(b.parent)]) +
        data.aba_c[ui];
    Vec6 acc = a_in;
    if (b.joint == JointType::free) {
      const auto s = data.motion_subspace.middleCols<6>(b.v_index);
      const auto u = data.aba_u.middleCols<6>(b.v_index);
      const Mat6 d = s.transpose() * u;
      const Vec6 rhs = data.aba_uu.segment<6>(b.v_index) - u.transpose() * a_in;
      const Vec6 qdd = d.llt().solve(rhs);
      data.qacc.segment<6>(b.v_index) = qdd;
      acc += s * qdd;
    } else if (b.joint == JointType::hinge) {
      const double qdd = data.aba_dinv[b.v_index] *
                         (data.aba_uu[b.v_index] - data.aba_u.col(b.v_index).dot(a_in));
      data.qacc[b.v_index] = qdd;
      acc += data.motion_subspace.col(b.v_index) * qdd;
    }
    data.body_acceleration[ui] = acc;
  }
  return data.qacc;
}

/// Kinetic energy ½ q̇ᵀ H q̇ [J] of the last kinematics (armature included).
inline double kinetic_energy(const Model& model, const Data& data, const ConstVecRef<double>& v) {
  double e = 0;
  for (int i = 0; i < model.body_count(); ++i) {
    const auto ui = static_cast<std::size_t>(i);
    const Body& b = model.bodies[ui];
    e += 0.5 * data.body_velocity[ui].dot(data.body_inertia[ui].apply(data.body_velocity[ui]));
    if (b.joint == JointType::hinge) e += 0.5 * b.armature * v[b.v_index] * v[b.v_index];
  }
  return e;
}

/// Total momentum [angular about the world origin; linear] (world) of the last kinematics.
inline Vec6 momentum(const Model& model, const Data& data) {
  Vec6 h = Vec6::Zero();
  for (int i = 0; i < model.body_count(); ++i)
    h += data.body_inertia[static_cast<std::size_t>(i)].apply(
        data.body_velocity[static_cast<std::size_t>(i)]);
  return h;
}

/// Gravitational potential energy −Σ mᵢ g·cᵢ [J] of the last kinematics.
inline double potential_energy(const Model& model, const Data& data) {
  double e = 0;
  for (int i = 0; i < model.body_count(); ++i) {
    const auto& in = data.body_inertia[static_cast<std::size_t>(i)];
    e -= in.mass * model.gravity.dot(in.com);
  }
  return e;
}

}  // namespace wmloco::sim
