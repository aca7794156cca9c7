// What keeps a task-space law sane near a singularity and near the joints' limits: a bounded task
// error, a reference clock that slows before a limit, and the damped task inertia's parameters.
// Header-only, allocation-free on the control path.
#pragma once

#include <algorithm>
#include <cmath>
#include <span>

#include "controllers/controller.h"

namespace torquelab {

/// The joints' limits as TaskGuard::rate needs them (robot.yaml: velocity; position minus
/// soft_limit_margin, where the HAL holds). Call configure() in the plugin's configure().
struct JointHeadroom {
  VectorN velocity, lower, upper;
  void configure(const ControllerContext& ctx) {
    const RobotConfig& c = ctx.robot.config;
    velocity.resize(ctx.num_joints), lower.resize(ctx.num_joints), upper.resize(ctx.num_joints);
    for (int i = 0; i < ctx.num_joints; ++i) {
      velocity[i] = c.joints[i].velocity;
      lower[i] = c.joints[i].position_min + c.soft_limit_margin;
      upper[i] = c.joints[i].position_max - c.soft_limit_margin;
    }
  }
};

/// Near a singularity, as the task-space plugins meet it (docs/architecture.md §1: x = f(q) is one-to-one only
/// away from singularities). A goal can ask for more than the arm can give: near the stretched
/// arm J loses rank, Λ = (J M⁻¹ Jᵀ)⁻¹ grows without bound, and following the reference needs joint
/// velocities beyond their limits (the HAL would hold). Refusing such goals would need the
/// joint path, i.e. inverse kinematics the plugins do not have; so the plugins slow instead:
///  - time scaling: the reference clock (PoseGoal::advance) runs at rate 1 while every joint is
///    below `slow_down_at` of its velocity limit and away from its soft position limits, falling
///    to 0 near them: the arm slows before a limit, and stops short of a goal it cannot reach;
///  - damped task inertia (Nakamura–Hanafusa damped least squares of the mobility matrix):
///    below `singular_margin` (σ_min of J_task) Λ is replaced by Λ_d = (J M⁻¹ Jᵀ + λ² I)⁻¹ with
///    λ² = (1 − σ²/margin²) / max_task_mass, so the task force stays bounded through the
///    singularity. Away from it the law is exactly the theory's (task_torque below);
///  - a bounded task error (`max_error_pos`, `max_error_rot`, norms): a goal the arm cannot reach
///    leaves a constant, bounded push, not one growing with the distance.
struct TaskGuard {
  double slow_down_at = 0.75, singular_margin = 0.05, max_task_mass = 200, max_error_pos = 0.1, max_error_rot = 0.5;
  static TaskGuard from(std::span<const double> params) {
    const size_t n = params.size();
    return {params[n - 5], params[n - 4], params[n - 3], params[n - 2], params[n - 1]};
  }
  /// e = [position; orientation] with each part's norm bounded (direction kept).
  void bound(Vector6& e) const {
    const double p = e.head<3>().norm(), r = e.tail<3>().norm();
    if (p > max_error_pos) e.head<3>() *= max_error_pos / p;
    if (r > max_error_rot) e.tail<3>() *= max_error_rot / r;
  }
  /// Reference rate from the joints' headroom: velocity (below `slow_down_at` of the limit: 1,
  /// 0 at + 0.2) and position: a joint moving toward its soft limit needs the room to brake,
  /// need = 0.05 rad + q̇²/(2 a) with a = v_max / 0.25 s (full speed to rest in 0.25 s); the rate
  /// is 1 with 0.1 rad more room than that, 0 with none (a slow joint near its limit is no
  /// reason to slow, a fast one is).
  double rate(const VectorN& q, const VectorN& qd, const JointHeadroom& h) const {
    if (slow_down_at >= 1) return 1;
    double r = 1;
    for (int i = 0; i < qd.size(); ++i) {
      r = std::min(r, 1 - (std::abs(qd[i]) / h.velocity[i] - slow_down_at) / 0.2);
      const double room = qd[i] > 0 ? h.upper[i] - q[i] : qd[i] < 0 ? q[i] - h.lower[i] : 1e9;
      const double need = 0.05 + qd[i] * qd[i] / (2 * h.velocity[i] / 0.25);
      r = std::min(r, (room - need) / 0.1);
    }
    return std::clamp(r, 0.0, 1.0);
  }
};

}  // namespace torquelab
