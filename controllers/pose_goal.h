// A task-space goal: the pose the tip should reach, interpolated by the controller itself (the
// supervisor hands a plugin the goal as it was sent; the plugin's update() samples it). The
// joint-space counterpart, JointGoal, is in controllers/trajectory.h. Allocation-free after
// configure().
#pragma once

#include <algorithm>
#include <cmath>

#include "controllers/controller.h"
#include "controllers/so3.h"
#include "controllers/task_reference.h"
#include "controllers/trajectory.h"
#include "controllers/workspace.h"

namespace torquelab {

using Eigen::Matrix3d;
using Eigen::Vector3d;

/// A pose goal interpolated along the quintic: position on a straight line, orientation by
/// rotation about the fixed axis of R_1 R_0ᵀ (both in the base frame). Duration 0 = a step
/// (streamed poses: one per cycle). On a position-only task space the goal holds the values of
/// the declared axes; the other coordinates keep the current reference.
class PoseGoal {
 public:
  void configure(const RobotDescription& robot, const TaskSpace& task = {}) {
    workspace_.configure(robot);
    task_ = task;
  }
  const TaskSpace& task() const { return task_; }
  const Workspace& workspace() const { return workspace_; }

  void hold(const Vector3d& p, const Matrix3d& R, double t) {
    p0_ = p1_ = p;
    R0_ = R1_ = R;
    rot_.setZero();
    t0_ = t;
    T_ = 0;
    local_t_ = last_t_ = t;
    rate_ = 1;
    rate_dot_ = 0;
  }
  /// The reference runs on its own clock, which advances at a rate r ∈ [0, 1] times the state's
  /// time (1: the goal's own timing; the plugins slow it near a joint limit: TaskGuard). r follows
  /// `target` through a critically damped second-order filter (kRateOmega, 30 rad/s: 95 % of a
  /// step in 0.16 s) with ṙ bounded — down at most 1/0.15 s, up 1/0.5 s — so slowing cannot set
  /// up a limit cycle with the joint velocity it reacts to. The sampled twist is r ẋ_d and the
  /// acceleration r² ẍ_d + ṙ ẋ_d (chain rule), so the reference stays consistent; ṙ is
  /// continuous, so that acceleration does not step when slowing begins (a first-order slew made
  /// ṙ jump to its bound at once: a step of ṙ ẋ_d in the task acceleration, and with a target
  /// computed from a measured q̇, which is noisy on a real arm, it flipped between its bounds
  /// every cycle: a torque chattering at the rate limit).
  static constexpr double kRateOmega = 30;  // rad/s
  double rate() const { return rate_; }
  double rate_dot() const { return rate_dot_; }
  void advance(double t, double target) {
    const double dt = t - last_t_;
    local_t_ = local_time(t);
    last_t_ = t;
    if (!(dt > 0)) return;
    const double w = kRateOmega, goal = std::clamp(target, 0.0, 1.0);
    // Semi-implicit Euler of r̈ = ω²(goal − r) − 2ω ṙ, exact enough at ω dt = 0.03.
    rate_dot_ = std::clamp(rate_dot_ + dt * (w * w * (goal - rate_) - 2 * w * rate_dot_), -1 / 0.15, 1 / 0.5);
    rate_ += dt * rate_dot_;
    if (rate_ >= 1) rate_ = 1, rate_dot_ = std::min(rate_dot_, 0.0);
    if (rate_ <= 0) rate_ = 0, rate_dot_ = std::max(rate_dot_, 0.0);
  }
  /// Six axes: POSE [x y z qw qx qy qz] or POSE_RPY [x y z roll pitch yaw]; position-only: POSE
  /// with the declared axes' values. Starts from the current reference. Refuses a wrong value
  /// count (naming the axes), a non-unit quaternion, β = ±90°, a position outside the workspace.
  bool set(const Setpoint& sp, double t, Message& why) {
    if (sp.kind != Setpoint::Kind::Pose && sp.kind != Setpoint::Kind::PoseRpy)
      return why.set("expected a pose goal"), false;
    if (!std::isfinite(sp.duration) || sp.duration < 0)
      return why.set("goal duration %g s is not a finite non-negative number", sp.duration), false;
    TaskReference now;
    sample(t, now);
    const double start = local_time(t);
    Vector3d p = now.p;
    Matrix3d R = now.R;
    if (!task_.full) {
      if (sp.kind != Setpoint::Kind::Pose || sp.num_values != task_.m)
        return why.set("pose goal has %d values%s, expected %d: the task axes %s (no orientation)", sp.num_values,
                       sp.kind == Setpoint::Kind::PoseRpy ? " with RPY" : "", task_.m, task_.label),
               false;
      for (int i = 0; i < task_.m; ++i) {
        if (!std::isfinite(sp.values[i])) return why.set("pose goal value %d is not finite", i), false;
        p[task_.axes[i]] = sp.values[i];
      }
    } else if (!parse_full(sp, p, R, why)) {
      return false;
    }
    if (!workspace_.contains(p))
      return why.set(
                 "goal position (%.3f, %.3f, %.3f) m is outside the workspace (%.3f m from the shoulder, "
                 "reach %.3f m)",
                 p.x(), p.y(), p.z(), (p - workspace_.centre).norm(), workspace_.radius),
             false;
    p0_ = now.p;
    R0_ = now.R;
    p1_ = p;
    R1_ = R;
    rot_ = rotation_log(R1_ * R0_.transpose());
    t0_ = local_t_ = start;
    last_t_ = t;
    T_ = sp.duration;
    return true;
  }
  void sample(double t_state, TaskReference& ref) const {
    const double t = local_time(t_state);
    if (T_ <= 0 || t >= t0_ + T_) {
      ref.p = p1_;
      ref.R = R1_;
      ref.twist.setZero();
      ref.accel.setZero();
      return;
    }
    const double u = (t - t0_) / T_;
    const QuinticScaling s = quintic(u);
    const double sd = s.ds_du / T_, sdd = quintic_accel(u) / (T_ * T_);
    const Vector3d dp = p1_ - p0_;
    ref.p = p0_ + s.s * dp;
    ref.R = rotation_exp(s.s * rot_) * R0_;
    ref.twist << rate_ * sd * dp, rate_ * sd * rot_;
    const double a = rate_ * rate_ * sdd + rate_dot_ * sd;
    ref.accel << a * dp, a * rot_;
  }
  bool finished(double t) const { return local_time(t) >= t0_ + T_; }

 private:
  /// POSE [x y z qw qx qy qz] or POSE_RPY [x y z roll pitch yaw] of the six-axis task space.
  static bool parse_full(const Setpoint& sp, Vector3d& p, Matrix3d& R, Message& why) {
    const int want = sp.kind == Setpoint::Kind::Pose ? 7 : 6;
    if (sp.num_values != want) return why.set("pose goal has %d values, expected %d", sp.num_values, want), false;
    for (int i = 0; i < want; ++i)
      if (!std::isfinite(sp.values[i])) return why.set("pose goal value %d is not finite", i), false;
    p = Vector3d(sp.values[0], sp.values[1], sp.values[2]);
    if (sp.kind == Setpoint::Kind::Pose) {
      Eigen::Quaterniond q(sp.values[3], sp.values[4], sp.values[5], sp.values[6]);
      if (std::abs(q.norm() - 1) > 1e-3)
        return why.set("quaternion (w x y z) has norm %.4f, expected a unit quaternion", q.norm()), false;
      R = q.normalized().toRotationMatrix();
      return true;
    }
    const Vector3d rpy(sp.values[3], sp.values[4], sp.values[5]);
    Matrix3d J_R;
    if (!rpy_rate_map(rpy, J_R, 1e-3))
      return why.set(
                 "RPY goal with pitch %.4f rad is at the RPY singularity (pitch = ±90°): "
                 "give the orientation as a quaternion",
                 rpy[1]),
             false;
    R = rotation_from_rpy(rpy);
    return true;
  }

  double local_time(double t) const { return local_t_ + rate_ * (t - last_t_); }

  TaskSpace task_;
  Workspace workspace_;
  double local_t_ = 0, last_t_ = 0, rate_ = 1, rate_dot_ = 0;  // the reference clock (advance)
  Vector3d p0_ = Vector3d::Zero(), p1_ = Vector3d::Zero(), rot_ = Vector3d::Zero();
  Matrix3d R0_ = Matrix3d::Identity(), R1_ = Matrix3d::Identity();
  double t0_ = 0, T_ = 0;
};

}  // namespace torquelab
