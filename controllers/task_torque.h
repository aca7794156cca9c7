// The task-space law's joint torque τ = Jᵀ(Λ a + μ + p + F_extra) + Nᵀ τ₀, with the damped form
// near a singularity (TaskGuard). Allocation-free after its scratch is sized.
#pragma once

#include <algorithm>
#include <Eigen/Cholesky>

#include "controllers/controller.h"
#include "controllers/task_guard.h"
#include "controllers/task_reference.h"

namespace torquelab {

/// Scratch of task_torque, sized in configure() (allocation-free afterwards).
struct TaskTorqueScratch {
  MatrixT mobility, inertia;
  MatrixNT Minv_Jt;
  VectorT force, jdot_qd;
  VectorN tmp;
};

/// The task-space law's torque τ = Jᵀ(Λ a + μ + p + F_extra) + Nᵀ τ₀ (a: the commanded task
/// acceleration, F_extra: task forces applied as they are, τ₀: the null-space torque, which for
/// the plugins contains c + g: docs/architecture.md §1). With σ_min(J_task) ≥ guard.singular_margin exactly
/// that. Below, in the algebraically equal form τ = Jᵀ Λ_d (a − J̇q̇) + Jᵀ F_extra + c + g
/// + N_dᵀ (τ₀ − c − g) with Λ_d damped (TaskGuard) and N_dᵀ = I − Jᵀ Λ_d J M⁻¹. Allocation-free.
inline void task_torque(const ModelData& m, const TaskSpace& task, const TaskGuard& guard, const VectorT& a,
                        const VectorT* F_extra, const VectorN& tau0, TaskTorqueScratch& s, VectorN& tau) {
  const double sigma = m.task_min_singular_value;
  if (!m.task_singular && sigma >= guard.singular_margin) {
    s.force.noalias() = m.task_inertia * a;
    s.force += m.task_coriolis + m.task_gravity;
    if (F_extra) s.force += *F_extra;
    tau.noalias() = m.J_task.transpose() * s.force;
    tau.noalias() += m.nullspace_projector * tau0;
    return;
  }
  const int dim = task.m;
  const double ratio = guard.singular_margin > 0 ? sigma / guard.singular_margin : 0.0;
  const double lambda2 = std::max(0.0, 1 - ratio * ratio) / guard.max_task_mass;
  s.Minv_Jt.noalias() = m.M_inv * m.J_task.transpose();
  s.mobility.noalias() = m.J_task * s.Minv_Jt;
  s.mobility.diagonal().array() += lambda2;
  s.inertia.setIdentity(dim, dim);
  Eigen::LLT<MatrixT> llt(s.mobility);
  llt.solveInPlace(s.inertia);
  task.select(m.Jdot_qd, s.jdot_qd);
  s.force.noalias() = s.inertia * (a - s.jdot_qd);
  if (F_extra) s.force += *F_extra;
  tau.noalias() = m.J_task.transpose() * s.force;
  tau += m.c + m.g;
  s.tmp = tau0 - m.c - m.g;  // N_dᵀ s.tmp = s.tmp − Jᵀ Λ_d J M⁻¹ s.tmp
  tau += s.tmp;
  s.force.noalias() = s.Minv_Jt.transpose() * s.tmp;
  s.jdot_qd.noalias() = s.inertia * s.force;
  tau.noalias() -= m.J_task.transpose() * s.jdot_qd;
}

}  // namespace torquelab
