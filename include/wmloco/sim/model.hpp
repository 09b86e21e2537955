#pragma once
/// \file `sim::Model` (constant description of a robot) and `sim::Data` (its state and every
/// scratch buffer, sized once from the model), in the Pinocchio / MuJoCo style.
///
/// Generalised coordinates: a free joint takes 7 position coordinates (position [m], unit
/// quaternion w x y z) and 6 velocity coordinates [ω; v] expressed in the body frame (angular
/// velocity [rad/s], velocity of the body origin [m/s]); a hinge takes one of each (rad, rad/s);
/// a fixed (welded) body takes none. Bodies are stored parents first.

#include <cmath>
#include <limits>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Cholesky>

#include <wmloco/core/check.hpp>
#include <wmloco/core/eigen.hpp>
#include <wmloco/sim/spatial.hpp>

namespace wmloco::sim {

/// Joint of a body to its parent.
enum class JointType { free, hinge, fixed };

/// Collision primitive. MJCF cylinders load as capsules of the same radius and half-length (an
/// approximation: the caps are rounded).
enum class GeomType { sphere, box, capsule };

/// One rigid body and the joint that attaches it to its parent.
struct Body {
  std::string name;                          ///< body name
  int parent = -1;                           ///< parent body index, −1 for the world
  Vec3d pos = Vec3d::Zero();                 ///< origin in the parent frame at q = 0 [m]
  Quatd quat = Quatd::Identity();            ///< orientation in the parent frame at q = 0
  RigidInertia inertia;                      ///< inertia in the body frame
  JointType joint = JointType::fixed;        ///< joint to the parent
  std::string joint_name;                    ///< joint name (empty for fixed)
  Vec3d axis = Vec3d::UnitZ();               ///< hinge axis, unit, body frame
  int q_index = -1;                          ///< first position coordinate (−1: none)
  int v_index = -1;                          ///< first velocity coordinate (−1: none)
  bool limited = false;                      ///< hinge range enforced
  double lower = -std::numeric_limits<double>::infinity();  ///< hinge lower limit [rad]
  double upper = std::numeric_limits<double>::infinity();   ///< hinge upper limit [rad]
  double armature = 0;                       ///< rotor inertia added to the joint [kg·m²]
  double damping = 0;                        ///< viscous joint damping [N·m·s/rad], implicit
  double frictionloss = 0;                   ///< dry joint friction [N·m]
  // derived by add_body, for the kinematics: with K = [axis]×, the body's rotation in its
  // parent at joint angle θ is R0 (I + sin θ K + (1 − cos θ) K²) (Rodrigues)
  Mat3d rotation = Mat3d::Identity();        ///< R0, `quat` as a matrix
  Mat3d rotation_sin = Mat3d::Zero();        ///< R0 K (hinge)
  Mat3d rotation_versin = Mat3d::Zero();     ///< R0 K² (hinge)
};

/// A collision shape attached to a body.
struct Geom {
  std::string name;                          ///< geom name (may be empty)
  int body = 0;                              ///< owning body
  GeomType type = GeomType::sphere;          ///< shape
  double radius = 0;                         ///< sphere / capsule radius [m]
  double half_length = 0;                    ///< capsule half-length along its local z [m]
  Vec3d half_size = Vec3d::Zero();           ///< box half-extents [m]
  Vec3d pos = Vec3d::Zero();                 ///< centre in the body frame [m]
  Quatd quat = Quatd::Identity();            ///< orientation in the body frame
  bool contact = true;                       ///< collides with the terrain
};

/// A torque motor on a hinge: τ = gear · u, |τ| ≤ torque_limit.
struct Actuator {
  std::string name;                                             ///< actuator name
  int body = -1;                                                ///< body of the driven hinge
  double gear = 1;                                              ///< transmission ratio
  double torque_limit = std::numeric_limits<double>::infinity();  ///< [N·m]
};

/// Contact and constraint solver settings (soft velocity-level constraints, projected
/// Gauss-Seidel with momentum). Defaults are tuned for dt = 5 ms: with momentum, 15 sweeps are
/// more accurate than 30 without (sim/README.md).
struct ContactConfig {
  double margin = 0.005;         ///< contacts are created within this gap [m]
  double erp = 0.2;              ///< fraction of a penetration removed per step
  double regularisation = 1e-4;  ///< constraint softness relative to the Delassus diagonal
  int iterations = 15;           ///< maximum Gauss-Seidel sweeps
  double tolerance = 1e-6;       ///< stop when no impulse changes more than this [N·s]
  bool momentum = true;          ///< Nesterov momentum between sweeps (restarted on ascent)
  int max_contacts = 64;         ///< capacity of the contact buffer per step
};

/// The constant description of a multibody system.
struct Model {
  std::vector<Body> bodies;          ///< parents first; body 0 is attached to the world
  std::vector<Geom> geoms;           ///< collision shapes
  std::vector<Actuator> actuators;   ///< motors, in control order
  int nq = 0;                        ///< position coordinates
  int nv = 0;                        ///< velocity coordinates
  double dt = 0.005;                 ///< physics time step [s]
  Vec3d gravity{0, 0, -9.81};        ///< [m/s²], world frame
  ContactConfig contact;             ///< solver settings
  double max_speed = 1e3;            ///< |v|∞ above this flags a blow-up [rad/s, m/s]
  VecX<double> q0;                   ///< reference configuration (nq)
  std::string name;                  ///< model name

  /// Index of the body called `name`; throws when there is none.
  int body_id(std::string_view body_name) const {
    for (std::size_t i = 0; i < bodies.size(); ++i)
      if (bodies[i].name == body_name) return static_cast<int>(i);
    WMLOCO_REQUIRE(false, "sim::Model: no body named '", body_name, "'");
    return -1;
  }
  /// Index of the body whose joint is called `joint`; throws when there is none.
  int joint_body(std::string_view joint) const {
    for (std::size_t i = 0; i < bodies.size(); ++i)
      if (bodies[i].joint_name == joint) return static_cast<int>(i);
    WMLOCO_REQUIRE(false, "sim::Model: no joint named '", joint, "'");
    return -1;
  }
  /// Sum of all body masses [kg].
  double total_mass() const {
    double m = 0;
    for (const auto& b : bodies) m += b.inertia.mass;
    return m;
  }
  int body_count() const { return static_cast<int>(bodies.size()); }
  /// True when body 0 has a free joint (a floating base).
  bool floating() const { return !bodies.empty() && bodies[0].joint == JointType::free; }
};

/// Appends a body and assigns its coordinates; returns its index.
/// \pre `body.parent` < current body count (parents first); a free joint only on a root body.
inline int add_body(Model& model, Body body) {
  const int index = model.body_count();
  WMLOCO_REQUIRE(body.parent < index, "sim::add_body: parent ", body.parent, " of body '",
                 body.name, "' must come before it");
  WMLOCO_REQUIRE(body.joint != JointType::free || body.parent == -1,
                 "sim::add_body: free joint of body '", body.name, "' must attach to the world");
  WMLOCO_REQUIRE(body.inertia.mass >= 0, "sim::add_body: mass of '", body.name, "' is ",
                 body.inertia.mass);
  const int nq = body.joint == JointType::free ? 7 : body.joint == JointType::hinge ? 1 : 0;
  const int nv = body.joint == JointType::free ? 6 : body.joint == JointType::hinge ? 1 : 0;
  body.q_index = nq ? model.nq : -1;
  body.v_index = nv ? model.nv : -1;
  if (body.joint == JointType::hinge) {
    WMLOCO_REQUIRE(body.axis.norm() > 0, "sim::add_body: zero hinge axis on '", body.name, "'");
    body.axis.normalize();
  }
  body.rotation = body.quat.normalized().toRotationMatrix();
  if (body.joint == JointType::hinge) {
    const Mat3d k = skew(body.axis);
    body.rotation_sin = body.rotation * k;
    body.rotation_versin = body.rotation_sin * k;
  }
  VecX<double> q0(model.nq + nq);
  q0.head(model.nq) = model.q0;
  if (body.joint == JointType::free) {
    q0.segment<3>(model.nq) = body.pos;
    q0.segment<4>(model.nq + 3) << body.quat.w(), body.quat.x(), body.quat.y(), body.quat.z();
  } else if (body.joint == JointType::hinge) {
    q0[model.nq] = 0;
  }
  model.q0 = q0;
  model.nq += nq;
  model.nv += nv;
  model.bodies.push_back(std::move(body));
  return index;
}

/// One contact between a robot geom and a terrain box, found by the collision pass.
struct Contact {
  int geom = -1;                  ///< robot geom
  int box = -1;                   ///< terrain box
  Vec3d point = Vec3d::Zero();    ///< contact point, world [m]
  Vec3d normal = Vec3d::UnitZ();  ///< unit normal from the terrain towards the robot
  double distance = 0;            ///< signed gap [m], negative when penetrating
};

/// State and scratch of one model, sized once (`Data(model)`); no step reallocates it.
struct Data {
  explicit Data(const Model& model) {
    const auto nb = static_cast<std::size_t>(model.body_count());
    const int nv = model.nv;
    q = model.q0;
    v = VecX<double>::Zero(nv);
    root_mass = model.bodies.empty() ? 0.0 : model.bodies[0].inertia.mass;
    tau = VecX<double>::Zero(nv);
    qacc = VecX<double>::Zero(nv);
    body_rotation.assign(nb, Mat3d::Identity());
    body_position.assign(nb, Vec3d::Zero());
    body_velocity.assign(nb, Vec6::Zero());
    body_acceleration.assign(nb, Vec6::Zero());
    body_force.assign(nb, Vec6::Zero());
    body_inertia.assign(nb, RigidInertia{});
    composite.assign(nb, RigidInertia{});
    external_force.assign(nb, Vec6::Zero());
    contact_force.assign(nb, Vec3d::Zero());
    motion_subspace = Eigen::Matrix<double, 6, Eigen::Dynamic>::Zero(6, nv);
    mass_matrix = MatX<double>::Zero(nv, nv);
    bias = VecX<double>::Zero(nv);
    implicit_damping = VecX<double>::Zero(nv);
    rhs = VecX<double>::Zero(nv);
    v_free = VecX<double>::Zero(nv);
    // sized by factoring the identity, which also sets its status: Eigen leaves an unfactored
    // LLT's status uninitialised, and copying one (as this assignment and a Data copy do) reads it
    llt.compute(MatX<double>::Identity(nv, nv));
    aba_inertia.assign(nb, Mat6::Zero());
    aba_bias.assign(nb, Vec6::Zero());
    aba_c.assign(nb, Vec6::Zero());
    aba_u = Eigen::Matrix<double, 6, Eigen::Dynamic>::Zero(6, nv);
    aba_dinv = VecX<double>::Zero(nv);
    aba_uu = VecX<double>::Zero(nv);
    const int max_rows = 3 * model.contact.max_contacts + 2 * nv;
    contacts.resize(static_cast<std::size_t>(model.contact.max_contacts));
    box_candidates.reserve(256);
    // whole 16-row blocks for the solver's kernels
    const int padded_rows = (max_rows + 15) / 16 * 16;
    jac = MatX<double>::Zero(padded_rows, nv);
    scaled_jac = MatX<double>::Zero(padded_rows, nv);
    // one spare column: the sweep's look-ahead reads up to three entries past A's last one
    delassus = MatX<double>::Zero(padded_rows, padded_rows + 1);
    row_target = VecX<double>::Zero(max_rows);
    row_lambda = VecX<double>::Zero(max_rows);
    // the sweep updates whole 8-row chunks and reads 3 past the last row
    row_velocity = VecX<double>::Zero(padded_rows + 4);
    row_bound = VecX<double>::Zero(max_rows);
    row_inv_diag = VecX<double>::Zero(max_rows);
    row_softness = VecX<double>::Zero(max_rows);
    row_kind.assign(static_cast<std::size_t>(max_rows), 0);
    row_owner.assign(static_cast<std::size_t>(max_rows), 0);
    row_free_velocity = VecX<double>::Zero(max_rows);
    momentum_lambda = VecX<double>::Zero(max_rows);
    momentum_w = VecX<double>::Zero(max_rows);
    warm_contacts.resize(contacts.size());
    warm_contact_lambda = VecX<double>::Zero(3 * model.contact.max_contacts);
    warm_dry_lambda = VecX<double>::Zero(nv);
  }

  // state
  VecX<double> q;                          ///< positions (nq)
  VecX<double> v;                          ///< velocities (nv)
  double time = 0;                         ///< simulated time [s]
  /// The root body's mass this state steps with [kg]: the model's, set by `Data(model)`; a
  /// per-episode randomisation (added base mass) changes it here and never in the `Model`.
  double root_mass = 0;
  // inputs
  VecX<double> tau;                        ///< applied generalised forces (nv) [N·m or N]
  std::vector<Vec6> external_force;        ///< world-frame spatial force on each body
  VecX<double> implicit_damping;           ///< extra implicit damping per dof (nv), e.g. PD kd
  // kinematics (forward_kinematics)
  std::vector<Mat3d> body_rotation;        ///< body → world rotation
  std::vector<Vec3d> body_position;        ///< body origin, world [m]
  std::vector<Vec6> body_velocity;         ///< spatial velocity, world coordinates
  std::vector<RigidInertia> body_inertia;  ///< inertia in world coordinates
  Eigen::Matrix<double, 6, Eigen::Dynamic> motion_subspace;  ///< 6 × nv, world coordinates
  // dynamics
  VecX<double> qacc;                       ///< accelerations (nv), output of aba / step
  std::vector<Vec6> body_acceleration;     ///< spatial accelerations (rnea scratch)
  std::vector<Vec6> body_force;            ///< spatial forces (rnea scratch)
  std::vector<RigidInertia> composite;     ///< composite inertias (crba scratch)
  MatX<double> mass_matrix;                ///< H(q) (nv × nv), output of crba
  VecX<double> bias;                       ///< C(q, v) incl. gravity (nv)
  Eigen::LLT<MatX<double>> llt;            ///< factor of the step's H + armature + dt·damping
  VecX<double> rhs;                        ///< step scratch (nv)
  VecX<double> v_free;                     ///< velocity before constraints (nv)
  std::vector<Mat6> aba_inertia;           ///< articulated inertias (aba scratch)
  std::vector<Vec6> aba_bias;              ///< articulated bias forces (aba scratch)
  std::vector<Vec6> aba_c;                 ///< velocity-product accelerations (aba scratch)
  Eigen::Matrix<double, 6, Eigen::Dynamic> aba_u;  ///< U = IA·S (aba scratch)
  VecX<double> aba_dinv;                   ///< 1 / D for hinges (aba scratch)
  VecX<double> aba_uu;                     ///< u = τ − Sᵀp (aba scratch)
  // contacts and constraints
  std::vector<Contact> contacts;           ///< capacity max_contacts
  int contact_count = 0;                   ///< live contacts after the last step
  std::vector<int> box_candidates;         ///< broad-phase scratch (terrain box indices)
  bool contact_overflow = false;           ///< more contacts than capacity in the last step
  std::vector<Vec3d> contact_force;        ///< terrain force on each body, world [N]
  MatX<double> jac;                        ///< constraint Jacobian rows
  MatX<double> scaled_jac;                 ///< X = J L⁻ᵀ with L Lᵀ the step's factor
  MatX<double> delassus;                   ///< buffer; J M̃⁻¹ Jᵀ at its front, leading dim ⌈m⌉₈
  VecX<double> row_target;                 ///< desired row velocity
  VecX<double> row_lambda;                 ///< row impulse [N·s]
  VecX<double> row_velocity;               ///< row velocity during the solve
  VecX<double> row_bound;                  ///< friction coefficient or impulse bound
  VecX<double> row_inv_diag;               ///< 1 / the regularised Delassus diagonal
  VecX<double> row_softness;               ///< regularisation · Delassus diagonal
  std::vector<int> row_kind;               ///< 0 normal, 1 tangent, 2 limit, 3 dry friction
  std::vector<int> row_owner;              ///< contact index (normal/tangent rows)
  int row_count = 0;                       ///< live rows
  int solver_sweeps = 0;                   ///< Gauss-Seidel sweeps of the last step
  VecX<double> row_free_velocity;          ///< J v_free: the row velocity without impulses
  VecX<double> momentum_lambda;            ///< solver scratch: the previous sweep's impulses
  VecX<double> momentum_w;                 ///< solver scratch: the previous sweep's velocities
  // warm start: the last step's impulses, matched by (geom, box) and by joint
  std::vector<Contact> warm_contacts;      ///< contacts of the previous step
  int warm_contact_count = 0;              ///< 0 forgets the warm start (e.g. on reset)
  VecX<double> warm_contact_lambda;        ///< their (normal, t1, t2) impulses
  VecX<double> warm_dry_lambda;            ///< dry-friction impulse per dof
};

}  // namespace wmloco::sim
