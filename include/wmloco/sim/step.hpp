#pragma once
/// \file One physics step: semi-implicit Euler with implicit joint damping and armature, and
/// soft velocity-level constraints (terrain contacts with Coulomb cone friction, joint limits,
/// joint dry friction) solved by projected Gauss-Seidel on the Delassus operator, with Nesterov
/// momentum between sweeps.
///
/// With M̃ = H + dt·diag(damping + implicit_damping) the step solves
///   M̃ (v⁺ − v) = dt (τ − C − damping∘v) + Jᵀλ,
/// with impulses λ: normal λₙ ≥ 0 against a target separating velocity (a gap g > 0 may close
/// in one step, −erp·g/dt pushes a penetration out), tangential ‖λₜ‖ ≤ μ λₙ, limits λ ≥ 0, dry
/// friction |λ| ≤ frictionloss·dt. Then q⁺ = q ⊕ dt·v⁺.

#include <cmath>
#include <limits>

#include <wmloco/core/check.hpp>
#include <wmloco/sim/contact.hpp>
#include <wmloco/sim/dynamics.hpp>
#include <wmloco/sim/model.hpp>

namespace wmloco::sim {

/// Outcome of a step.
enum class StepStatus {
  ok,        ///< state finite and within `Model::max_speed`
  blown_up,  ///< NaN / Inf or |v|∞ > max_speed: the state is unusable until a reset
};

/// Configuration-space integration q ⊕ dt·v: hinges add, a free joint moves by its body-frame
/// velocity and rotates by exp(ω dt) on the right. `q_out` may alias `q`.
inline void integrate(const Model& model, const ConstVecRef<double>& q,
                      const ConstVecRef<double>& v, double dt, VecRef<double> q_out) {
  for (const Body& b : model.bodies) {
    if (b.joint == JointType::hinge) {
      q_out[b.q_index] = q[b.q_index] + dt * v[b.v_index];
    } else if (b.joint == JointType::free) {
      const Quatd rot =
          Quatd(q[b.q_index + 3], q[b.q_index + 4], q[b.q_index + 5], q[b.q_index + 6])
              .normalized();
      const Vec3d w = v.segment<3>(b.v_index);
      const Vec3d p = q.segment<3>(b.q_index) + dt * (rot * v.segment<3>(b.v_index + 3));
      const Vec3d turn = w * dt;
      const double angle = turn.norm();
      Quatd dq = Quatd::Identity();
      if (angle > 0) dq = Quatd(Eigen::AngleAxis<double>(angle, turn / angle));
      const Quatd next = (rot * dq).normalized();
      q_out.segment<3>(b.q_index) = p;
      q_out.segment<4>(b.q_index + 3) << next.w(), next.x(), next.y(), next.z();
    }
  }
}

namespace detail {

inline void tangent_basis(const Vec3d& n, Vec3d& t1, Vec3d& t2) {
  t1 = std::abs(n.x()) < 0.9 ? n.cross(Vec3d::UnitX()) : n.cross(Vec3d::UnitY());
  t1.normalize();
  t2 = n.cross(t1);
}

enum RowKind { normal_row = 0, tangent_row = 1, limit_row = 2, dry_friction_row = 3 };

// the separating-velocity target of a unilateral row with signed gap s
inline double gap_target(double s, double erp, double dt) {
  return s > 0 ? -s / dt : -erp * s / dt;
}

inline void add_row(Data& data, int kind, int owner, double target, double bound) {
  const auto r = static_cast<std::size_t>(data.row_count);
  data.row_kind[r] = kind;
  data.row_owner[r] = owner;
  data.row_target[data.row_count] = target;
  data.row_bound[data.row_count] = bound;
  ++data.row_count;
}

inline void build_rows(const Model& model, Data& data, double friction) {
  const double dt = model.dt, erp = model.contact.erp;
  data.row_count = 0;
  for (int k = 0; k < data.contact_count; ++k) {
    const Contact& c = data.contacts[static_cast<std::size_t>(k)];
    const int body = model.geoms[static_cast<std::size_t>(c.geom)].body;
    Vec3d t1, t2;
    tangent_basis(c.normal, t1, t2);
    const int r = data.row_count;
    Mat3d directions;
    directions << c.normal.transpose(), t1.transpose(), t2.transpose();
    point_directions_jacobian<3>(model, data, body, c.point, directions, data.jac.middleRows<3>(r));
    add_row(data, normal_row, k, gap_target(c.distance, erp, dt), friction);
    add_row(data, tangent_row, k, 0, friction);
    add_row(data, tangent_row, k, 0, friction);
    data.row_lambda.segment<3>(r).setZero();
    for (int j = 0; j < data.warm_contact_count; ++j) {
      Contact& w = data.warm_contacts[static_cast<std::size_t>(j)];
      if (w.geom == c.geom && w.box == c.box) {
        data.row_lambda.segment<3>(r) = data.warm_contact_lambda.segment<3>(3 * j);
        w.geom = -1;  // used
        break;
      }
    }
  }
  const double limit_margin = 0.05;  // rad: rows exist a little before the stop
  for (const Body& b : model.bodies) {
    if (b.joint != JointType::hinge) continue;
    const double q = data.q[b.q_index];
    if (b.limited && q - b.lower < limit_margin) {
      data.jac.row(data.row_count).setZero();
      data.jac(data.row_count, b.v_index) = 1;
      data.row_lambda[data.row_count] = 0;
      add_row(data, limit_row, -1, gap_target(q - b.lower, erp, dt), 0);
    }
    if (b.limited && b.upper - q < limit_margin) {
      data.jac.row(data.row_count).setZero();
      data.jac(data.row_count, b.v_index) = -1;
      data.row_lambda[data.row_count] = 0;
      add_row(data, limit_row, -1, gap_target(b.upper - q, erp, dt), 0);
    }
    if (b.frictionloss > 0) {
      data.jac.row(data.row_count).setZero();
      data.jac(data.row_count, b.v_index) = 1;
      data.row_lambda[data.row_count] = data.warm_dry_lambda[b.v_index];
      add_row(data, dry_friction_row, b.v_index, 0, b.frictionloss * dt);
    }
  }
}

// Rows of the constraint matrices four (`Chunk`) or eight (`Wide`) at a time: fixed-size
// chunks vectorise on any SIMD width Eigen targets. The kernels that stream whole columns use
// eight, one AVX-512 register: when two threads share a core, the same products in half the
// instructions is what keeps them from slowing each other down (2-thread env step −3 % against
// four). The kernels below work on column-major m × nv matrices whose buffers hold whole 16-row
// blocks (`Data`), so chunks past the live rows stay inside them; what the kernels compute
// there is never read.
using Chunk = Eigen::Array<double, 4, 1>;
inline Chunk load_chunk(const double* p) { return Eigen::Map<const Chunk>(p); }
inline void store_chunk(double* p, const Chunk& c) { Eigen::Map<Chunk>{p} = c; }
using Wide = Eigen::Array<double, 8, 1>;
inline Wide load_wide(const double* p) { return Eigen::Map<const Wide>(p); }
inline void store_wide(double* p, const Wide& c) { Eigen::Map<Wide>{p} = c; }

// y += M x for a column-major m × n matrix M (leading dimension ld), four rows at a time
// (rows past m up to the next multiple of 4 too: the buffers are padded): at a few dozen rows
// Eigen's general GEMV spends more on its dispatch than on the products.
inline void add_product(const double* mat, Index ld, int m, Index n, const double* x, double* y) {
  for (int i = 0; i < m; i += 4) {
    Chunk even = load_chunk(y + i), odd = Chunk::Zero();
    Index k = 0;
    for (; k + 1 < n; k += 2) {
      even += load_chunk(mat + k * ld + i) * x[k];
      odd += load_chunk(mat + (k + 1) * ld + i) * x[k + 1];
    }
    if (k < n) even += load_chunk(mat + k * ld + i) * x[k];
    store_chunk(y + i, even + odd);
  }
}

// X = J L⁻ᵀ for the lower factor L (J, X: leading dimension ld). Rows are independent,
// x_k = (j_k − Σ_{i<k} L_ki x_i) / L_kk, so sixteen rows at a time run as four independent
// chains (two 8-row chunks, two partial sums each). At these sizes (nv 18, a few dozen rows) the
// column-by-column GEMVs this replaces spent more on their calls than on arithmetic.
template <class Factor>
void solve_lower_transpose_right(const Factor& l, const double* j, double* x, Index ld, int m) {
  const Index nv = l.rows();
  for (int r = 0; r < m; r += 16) {
    for (Index k = 0; k < nv; ++k) {
      Wide even[2], odd[2];
      for (int c = 0; c < 2; ++c) {
        even[c] = load_wide(j + k * ld + r + 8 * c);
        odd[c].setZero();
      }
      Index i = 0;
      for (; i + 1 < k; i += 2) {
        const double a = l(k, i), b = l(k, i + 1);
        for (int c = 0; c < 2; ++c) {
          even[c] -= a * load_wide(x + i * ld + r + 8 * c);
          odd[c] -= b * load_wide(x + (i + 1) * ld + r + 8 * c);
        }
      }
      if (i < k)
        for (int c = 0; c < 2; ++c) even[c] -= l(k, i) * load_wide(x + i * ld + r + 8 * c);
      for (int c = 0; c < 2; ++c) store_wide(x + k * ld + r + 8 * c, (even[c] + odd[c]) / l(k, k));
    }
  }
}

// the leading dimension of the Delassus matrix of m rows: whole 8-row tiles
inline Index delassus_stride(int m) { return (m + 7) / 8 * 8; }

// The Delassus matrix A = X Xᵀ (m × m, column-major at `a`, leading dimension
// delassus_stride(m), which the buffer holds squared) from X (leading dimension ld): 8 × 4
// tiles of the lower triangle, each a sum of outer products over X's nv columns in registers
// (no horizontal sums, nothing zeroed or packed first), stored as whole columns and, below the
// diagonal 8 × 8 blocks (whose columns hold their upper part too), as mirrored rows. Every
// entry is summed in the same order from either side, so A is exactly symmetric.
inline void delassus_from_scaled_jacobian(const double* x, Index ld, Index nv, int m, double* a) {
  const Index lda = delassus_stride(m);
  for (int j0 = 0; j0 < m; j0 += 4) {
    for (int i0 = j0 / 8 * 8; i0 < m; i0 += 8) {
      Wide acc[4];
      for (Wide& c : acc) c.setZero();
      for (Index k = 0; k < nv; ++k) {
        const double* col = x + k * ld;
        const Wide rows = load_wide(col + i0);
        for (int jj = 0; jj < 4; ++jj) acc[jj] += rows * col[j0 + jj];
      }
      for (int jj = 0; jj < 4; ++jj) store_wide(a + i0 + (j0 + jj) * lda, acc[jj]);
      if (i0 == j0 / 8 * 8) continue;  // a diagonal block: its columns hold its upper part
      Eigen::Matrix<double, 8, 4> tile;  // tile(ii, jj) = A(i0 + ii, j0 + jj)
      for (int jj = 0; jj < 4; ++jj) tile.col(jj) = acc[jj].matrix();
      const Eigen::Matrix<double, 4, 8> mirrored = tile.transpose();
      for (int ii = 0; ii < 8; ++ii)
        Eigen::Map<Eigen::Matrix<double, 4, 1>>{a + j0 + (i0 + ii) * lda} = mirrored.col(ii);
    }
  }
}

// the tangent pair (t0, t1) back onto the friction cone's disc of radius `limit` ≥ 0; the
// comparison is on squares, so a sticking contact (the common case) costs no square root
inline void project_on_cone(double limit, double& t0, double& t1) {
  const double norm2 = t0 * t0 + t1 * t1;
  if (norm2 > limit * limit) {
    // sqrt, not std::hypot: impulses are never near overflow, and hypot costs 5× as much
    const double s = limit / std::sqrt(norm2);
    t0 *= s;
    t1 *= s;
  }
}

// a single row's impulse back onto its bounds: a limit pushes (λ ≥ 0), dry friction |λ| ≤ bound
inline double project_single_row(int kind, double lambda, double bound) {
  return kind == limit_row ? std::max(0.0, lambda) : std::clamp(lambda, -bound, bound);
}

// projected Gauss-Seidel on (A + R) λ = target − J v_free with the row constraints
inline void solve_rows(const Model& model, Data& data) {
  const int m = data.row_count;
  const Index lda = delassus_stride(m);
  const Eigen::Map<const MatX<double>, 0, Eigen::OuterStride<>> a(data.delassus.data(), m, m,
                                                                  Eigen::OuterStride<>(lda));
  auto w = data.row_velocity.head(m);
  auto lambda = data.row_lambda.head(m);
  auto w0 = data.row_free_velocity.head(m);
  w0 = w;
  add_product(a.data(), lda, m, m, lambda.data(), w.data());  // warm start
  // the per-row constants of every sweep: divisions are off the sweep's dependency chain
  const double reg = model.contact.regularisation;
  auto inv_diag = data.row_inv_diag.head(m), soft = data.row_softness.head(m);
  soft = reg * a.diagonal();
  inv_diag = ((1 + reg) * a.diagonal().array() + 1e-12).inverse();
  // moves row r's impulse (and the contact's pair after it, for a normal row) by d; w's update
  // runs over whole chunks (the buffers are padded), without the tail handling of an Eigen
  // expression over m entries
  const auto apply = [&](int r, const double* d, int n) {
    double* wp = w.data();
    const double* col = a.data() + r * lda;
    if (n == 3) {
      for (int i = 0; i < m; i += 8)
        store_wide(wp + i, load_wide(wp + i) + load_wide(col + i) * d[0] +
                                load_wide(col + lda + i) * d[1] +
                                load_wide(col + 2 * lda + i) * d[2]);
    } else {
      for (int i = 0; i < m; i += 8)
        store_wide(wp + i, load_wide(wp + i) + load_wide(col + i) * d[0]);
    }
    for (int j = 0; j < n; ++j) lambda[r + j] += d[j];
  };
  // ½ λᵀ(A + R)λ − (target − w0)ᵀλ, using A λ = w − w0: what the sweeps descend
  // (one vectorised reduction: a scalar loop's chain of dependent adds cost 10 % of the solve)
  const auto target = data.row_target.head(m).array();
  const auto objective = [&] {
    const auto l = lambda.array();
    return (l * (0.5 * (w.array() - w0.array() + soft.array() * l) - target + w0.array())).sum();
  };
  const bool momentum = model.contact.momentum;
  auto prev_lambda = data.momentum_lambda.head(m), prev_w = data.momentum_w.head(m);
  double f_prev = 0;
  if (momentum) {
    prev_lambda = lambda;
    prev_w = w;
    f_prev = objective();
  }
  int k = 0;  // sweeps since the momentum's last restart
  data.solver_sweeps = 0;
  for (int it = 0; it < model.contact.iterations; ++it) {
    double change = 0;
    ++data.solver_sweeps;
    // The velocities of the rows after this one ride along in a register (`ahead`, four of
    // them), moved by this row's impulse change directly: the sweep's chain from one row's
    // impulse to the next row's step then skips the round trip of the whole w update through
    // memory. The chain is kept short: each row's step is split into a part free of its
    // velocity (computed off the chain) and ahead's entry times 1/A_rr; the next rows' velocities
    // are loaded one by one (a four-wide load straddling two of the last update's stores cannot
    // be forwarded from them and stalls) and moved by the new impulses less the old ones (the
    // old products are off the chain). Loads reach up to three entries past the last row: Data
    // pads w's buffer, and A's buffer has a spare column past the largest A it can hold.
    // (Sweeping the 384 solves of 64 G1 envs on stairs: 12 % faster than computing the step
    // and the update from the differences.)
    Chunk ahead = load_chunk(w.data());
    for (int r = 0; r < m;) {
      const int kind = data.row_kind[static_cast<std::size_t>(r)];
      const double free_step = lambda[r] + (data.row_target[r] - soft[r] * lambda[r]) * inv_diag[r];
      const double* wn = w.data();
      if (kind == normal_row) {
        const double normal = std::max(0.0, free_step - ahead[0] * inv_diag[r]);
        const double dn = normal - lambda[r];
        // the friction pair of this contact (seeing the new normal impulse), projected on the
        // cone ‖λₜ‖ ≤ μ λₙ; the three rows then update w together
        double t[2];
        for (int j = 0; j < 2; ++j) {
          const int rt = r + 1 + j;
          const double free_t = lambda[rt] - (ahead[1 + j] + soft[rt] * lambda[rt]) * inv_diag[rt];
          t[j] = free_t - (a(rt, r) * inv_diag[rt]) * dn;
        }
        project_on_cone(data.row_bound[r] * normal, t[0], t[1]);
        const double d[3] = {dn, t[0] - lambda[r + 1], t[1] - lambda[r + 2]};
        ahead = Chunk(wn[r + 3], wn[r + 4], wn[r + 5], wn[r + 6]);
        if (d[0] != 0 || d[1] != 0 || d[2] != 0) {
          const double* col = a.col(r).data() + r + 3;
          ahead += load_chunk(col) * dn;
          ahead -= load_chunk(col + lda) * lambda[r + 1] + load_chunk(col + 2 * lda) * lambda[r + 2];
          ahead += load_chunk(col + lda) * t[0];
          ahead += load_chunk(col + 2 * lda) * t[1];
          apply(r, d, 3);
          change = std::max({change, std::abs(d[0]), std::abs(d[1]), std::abs(d[2])});
        }
        r += 3;
      } else {
        const double next =
            project_single_row(kind, free_step - ahead[0] * inv_diag[r], data.row_bound[r]);
        const double d = next - lambda[r];
        ahead = Chunk(wn[r + 1], wn[r + 2], wn[r + 3], wn[r + 4]);
        if (d != 0) {
          const Chunk col = load_chunk(a.col(r).data() + r + 1);
          ahead -= col * lambda[r];
          ahead += col * next;
          apply(r, &d, 1);
          change = std::max(change, std::abs(d));
        }
        r += 1;
      }
    }
    if (change < model.contact.tolerance) break;
    if (!momentum) continue;
    // Nesterov momentum between sweeps, restarted whenever a sweep raised the objective; after
    // the last allowed sweep too, as the extrapolated impulses are the more accurate ones
    // (squatting G1 against a 3000-sweep solve, 15 sweeps, measured at 88435ba: 2.1e-4 m/s mean
    // velocity error and 9.8e-4 max with this step, 2.2e-4 and 1.2e-3 without)
    const double f_now = objective();
    k = f_now > f_prev ? 0 : k + 1;
    f_prev = f_now;
    const double beta = k >= 1 ? double(k - 1) / double(k + 2) : 0.0;
    for (int r = 0; r < m; ++r) {
      const double dl = beta * (lambda[r] - prev_lambda[r]), dw = beta * (w[r] - prev_w[r]);
      prev_lambda[r] = lambda[r];
      prev_w[r] = w[r];
      lambda[r] += dl;
      w[r] += dw;  // w stays w0 + A λ: both are linear in λ
    }
    if (beta == 0) continue;
    // back onto the bounds, correcting w for each row moved
    for (int r = 0; r < m; ++r) {
      const int kind = data.row_kind[static_cast<std::size_t>(r)];
      if (kind == normal_row) {
        const double n = std::max(0.0, lambda[r]);
        double t[2] = {lambda[r + 1], lambda[r + 2]};
        project_on_cone(data.row_bound[r] * n, t[0], t[1]);
        const double d[3] = {n - lambda[r], t[0] - lambda[r + 1], t[1] - lambda[r + 2]};
        if (d[0] != 0 || d[1] != 0 || d[2] != 0) apply(r, d, 3);
        r += 2;
      } else {
        const double d = project_single_row(kind, lambda[r], data.row_bound[r]) - lambda[r];
        if (d != 0) apply(r, &d, 1);
      }
    }
  }
}

// keeps this step's impulses for the next step's warm start
inline void store_warm_start(Data& data) {
  data.warm_contact_count = data.contact_count;
  for (int k = 0; k < data.contact_count; ++k) {
    data.warm_contacts[static_cast<std::size_t>(k)] = data.contacts[static_cast<std::size_t>(k)];
    data.warm_contact_lambda.segment<3>(3 * k) = data.row_lambda.segment<3>(3 * k);
  }
  data.warm_dry_lambda.setZero();
  for (int r = 3 * data.contact_count; r < data.row_count; ++r)
    if (data.row_kind[static_cast<std::size_t>(r)] == dry_friction_row)
      data.warm_dry_lambda[data.row_owner[static_cast<std::size_t>(r)]] = data.row_lambda[r];
}

}  // namespace detail

/// Advances `data` by one step of `model.dt` against `terrain`.
/// \param friction Coulomb coefficient of every contact of this step (e.g. terrain.friction(),
///        or a randomised one)
/// \pre data.tau (nv) holds the applied generalised forces; data.implicit_damping (nv) the
///      extra implicit damping (e.g. PD kd of unsaturated actuators), data.external_force
/// \post data.q, data.v, data.time advanced; data.contacts, data.contact_force (per body,
///       world [N]) and data.qacc describe the step
/// \return `StepStatus::blown_up` when the new state is non-finite or too fast
inline StepStatus step(const Model& model, Data& data, const BoxTerrain& terrain, double friction) {
  const double dt = model.dt;
  forward_kinematics(model, data, data.q, data.v);
  detail::crba_from_kinematics(model, data);
  data.qacc.setZero();
  detail::rnea_from_kinematics(model, data, data.v, data.qacc, data.bias);
  // implicit damping: H + dt·B on the left, −B v explicit on the right
  for (const Body& b : model.bodies) {
    if (b.joint != JointType::hinge) continue;
    const int i = b.v_index;
    const double damp = b.damping + data.implicit_damping[i];
    data.mass_matrix(i, i) += dt * damp;
    data.rhs[i] = -b.damping * data.v[i];
  }
  for (const Body& b : model.bodies)
    if (b.joint == JointType::free) data.rhs.segment<6>(b.v_index).setZero();
  data.rhs += data.tau - data.bias;
  data.llt.compute(data.mass_matrix);
  data.qacc = data.llt.solve(data.rhs);
  data.v_free = data.v + dt * data.qacc;

  collide(model, data, terrain);
  detail::build_rows(model, data, friction);
  for (auto& f : data.contact_force) f.setZero();
  const int m = data.row_count;
  if (m == 0) data.warm_contact_count = 0;
  if (m > 0) {
    // with M̃ = L Lᵀ: X = J L⁻ᵀ, Delassus J M̃⁻¹ Jᵀ = X Xᵀ, correction M̃⁻¹ Jᵀ λ = L⁻ᵀ (Xᵀ λ)
    auto x = data.scaled_jac.topRows(m);
    const Index ld = data.jac.rows();
    detail::solve_lower_transpose_right(data.llt.matrixLLT(), data.jac.data(),
                                        data.scaled_jac.data(), ld, m);
    // at the front of the buffer: one env's solve stays in cache
    detail::delassus_from_scaled_jacobian(data.scaled_jac.data(), ld, model.nv, m,
                                          data.delassus.data());
    data.row_velocity.head((m + 7) / 8 * 8).setZero();  // the sweeps update w 8 rows at a time
    detail::add_product(data.jac.data(), ld, m, model.nv, data.v_free.data(),
                        data.row_velocity.data());
    detail::solve_rows(model, data);
    detail::store_warm_start(data);
    data.rhs.noalias() = x.transpose() * data.row_lambda.head(m);
    data.llt.matrixU().solveInPlace(data.rhs);
    data.v_free += data.rhs;
    for (int k = 0; k < data.contact_count; ++k) {
      const Contact& c = data.contacts[static_cast<std::size_t>(k)];
      Vec3d t1, t2;
      detail::tangent_basis(c.normal, t1, t2);
      const int r = 3 * k;
      const Vec3d impulse =
          c.normal * data.row_lambda[r] + t1 * data.row_lambda[r + 1] + t2 * data.row_lambda[r + 2];
      data.contact_force[static_cast<std::size_t>(
          model.geoms[static_cast<std::size_t>(c.geom)].body)] += impulse / dt;
    }
  }
  data.qacc = (data.v_free - data.v) / dt;
  data.v = data.v_free;
  integrate(model, data.q, data.v, dt, data.q);
  data.time += dt;
  const bool finite = data.q.allFinite() && data.v.allFinite();
  if (!finite || data.v.cwiseAbs().maxCoeff() > model.max_speed) return StepStatus::blown_up;
  return StepStatus::ok;
}

}  // namespace wmloco::sim
