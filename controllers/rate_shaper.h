// A task-space law within the torque-rate limit, by slowing its task acceleration rather than
// clipping its joint torque. Allocation-free after configure().
#pragma once

#include <algorithm>

#include "controllers/controller.h"

namespace torquelab {

/// Keeps a task-space law's torque change within the torque-rate limit by slowing its task
/// acceleration command, not its joint torque. τ(a) is affine in the task acceleration a (at
/// one state), so τ(a_prev + β (a − a_prev)) = τ(a_prev) + β (τ(a) − τ(a_prev)) exactly; the
/// largest β ∈ [0, 1] whose torque stays within `margin` × the per-cycle limit of the previous
/// output is applied, and a_prev moves on by β. Every torque applied is then the law's own for
/// the current state with a slowed acceleration: each task axis keeps its own (orientation
/// stays decoupled from a position step), where the supervisor's limiter, scaling the joint
/// torque change, keeps a share of the previous configuration's Jᵀ F, g(q), μ and couples the
/// axes while it binds (tests/controllers/test_task_space.cpp, per cm of step). When even τ(a_prev)
/// is out of reach (the state changed faster than the limit allows) β = 0 and the supervisor's
/// limiter takes the rest. Allocation-free after configure().
struct RateShaper {
  double step = 0;      // N·m per cycle the output may change (robot.yaml torque_rate_limit × period × margin)
  bool primed = false;  // a previous output exists
  VectorT a_prev;       // the task acceleration applied last cycle
  VectorN tau_prev, tau_keep;

  void configure(const ControllerContext& ctx, double margin = 0.95) {
    step = ctx.robot.config.torque_rate_limit * ctx.period * margin;
    a_prev.setZero(ctx.task_dim);
    tau_prev.setZero(ctx.num_joints);
    tau_keep.setZero(ctx.num_joints);
    primed = false;
  }
  /// On start: the law begins from rest (a = 0) and its first output is the reference.
  void reset() {
    primed = false;
    a_prev.setZero();
  }
  /// `tau_full` = τ(a); `torque_at(a_prev, tau_keep)` must write τ(a_prev). Returns β and
  /// leaves the shaped torque in `tau_full`.
  template <typename TorqueAt>
  double shape(const VectorT& a, VectorN& tau_full, TorqueAt torque_at) {
    double beta = 1;
    if (primed && step > 0 && (tau_full - tau_prev).cwiseAbs().maxCoeff() > step) {
      torque_at(a_prev, tau_keep);
      beta = (tau_keep - tau_prev).cwiseAbs().maxCoeff() > step ? 0.0 : 1.0;
      for (int i = 0; i < tau_full.size() && beta > 0; ++i) {
        const double k = tau_keep[i] - tau_prev[i], d = tau_full[i] - tau_keep[i];
        if (d > 0)
          beta = std::min(beta, (step - k) / d);
        else if (d < 0)
          beta = std::min(beta, (-step - k) / d);
      }
      beta = std::clamp(beta, 0.0, 1.0);
      tau_full = tau_keep + beta * (tau_full - tau_keep);
      a_prev += beta * (a - a_prev);
    } else {
      a_prev = a;
    }
    tau_prev = tau_full;
    primed = true;
    return beta;
  }
};

}  // namespace torquelab
