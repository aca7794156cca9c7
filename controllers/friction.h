// Compensation of the modelled joint viscous friction b q̇ (robot.yaml viscous_friction), as the
// task-space plugins apply it under their `friction_comp` parameter. Allocation-free.
#pragma once

#include "controllers/controller.h"

namespace torquelab {

/// The joints' modelled viscous friction coefficients b (N·m·s/rad, robot.yaml
/// viscous_friction) into `b`, for add_viscous_friction. Call in configure() (sizes `b`).
/// Compensation matters most on the task's orientation axes: the wrist joints' inertia is tiny,
/// so even 0.5 N·m·s/rad is a large unmodelled force there.
inline void load_viscous_friction(const ControllerContext& ctx, VectorN& b) {
  b = Eigen::Map<const Eigen::VectorXd>(ctx.robot.config.viscous_friction.data(), ctx.num_joints);
}

/// Adds the modelled joint viscous friction b q̇ to the law's torque τ, scaled by `scale`
/// (the plugins' `friction_comp`: 0 = the theory's law unchanged, at most 1: above it the net
/// joint damping b (1 − scale) is negative), averaged over the coming hold interval: the drive holds τ
/// for dt while the plant's damper acts on the continuous q̇(t) ≈ q̇ + q̈ t, so the torque that
/// cancels it on average is b (q̇ + ½ dt q̈), with q̈ = M⁻¹(τ − c − g) the acceleration the law
/// commands (friction cancelled). Without the lead the mismatch b q̈ dt/2 on the light wrist
/// joints bends a 0.3 rad orientation step by ~2 % into the other axes. Allocation-free.
/// In contact, pass the measured τ_ext = Jᵀ F_ext (F_ext: the wrench the tool applies to the
/// environment, so the plant feels −τ_ext): then q̈ = M⁻¹(τ − τ_ext − c − g).
inline void add_viscous_friction(const VectorN& b, double scale, const ModelData& m, double dt, VectorN& tau,
                                 const VectorN* tau_ext = nullptr) {
  if (scale == 0) return;
  VectorN net = tau - m.c - m.g;  // fixed capacity: no heap
  if (tau_ext) net -= *tau_ext;
  VectorN qdd(tau.size());
  qdd.noalias() = m.M_inv * net;
  tau += scale * b.cwiseProduct(m.qd + 0.5 * dt * qdd);
}

}  // namespace torquelab
