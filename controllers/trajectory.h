// Smooth set-point profiles shared by the controller plugins (header-only, allocation-free).
#pragma once

#include <algorithm>
#include <cmath>

#include "controllers/controller.h"

namespace torquelab {

/// Quintic time scaling s(u) = 10u³ − 15u⁴ + 6u⁵ on u ∈ [0, 1] (u clamped): s(0) = 0, s(1) = 1,
/// zero first and second derivatives at both ends. Returns s and ds/du.
struct QuinticScaling {
  double s, ds_du;
};
inline QuinticScaling quintic(double u) {
  u = std::clamp(u, 0.0, 1.0);
  const double u2 = u * u, u3 = u2 * u;
  return {u3 * (10 - 15 * u + 6 * u2), 30 * u2 * (1 - 2 * u + u2)};
}
/// Peak of ds/du of the quintic (at u = ½): the peak velocity is this × distance / duration.
inline constexpr double kQuinticPeakRate = 1.875;
/// d²s/du² of the quintic s(u) = 10u³ − 15u⁴ + 6u⁵ (u clamped to [0, 1]).
inline double quintic_accel(double u) {
  if (u <= 0 || u >= 1) return 0;
  return 60 * u - 180 * u * u + 120 * u * u * u;
}

/// A joint-space goal q_d(t): from q0 at t0 to q1 at t0 + T along the quintic. Checked
/// against the joint limits (position, and the profile's peak velocity) when set.
class JointGoal {
 public:
  void configure(const RobotConfig& robot) {
    const int n = robot.num_joints();
    lo_.resize(n), hi_.resize(n), vmax_.resize(n), q0_.resize(n), q1_.resize(n);
    for (int i = 0; i < n; ++i) {
      lo_[i] = robot.joints[i].position_min + robot.soft_limit_margin;
      hi_[i] = robot.joints[i].position_max - robot.soft_limit_margin;
      vmax_[i] = robot.joints[i].velocity;
    }
  }
  /// Hold q from t on.
  void hold(const VectorN& q, double t) { q0_ = q, q1_ = q, t0_ = t, T_ = 0; }
  /// Accept a JOINT set-point at time t, starting from the current desired position.
  bool set(const Setpoint& sp, double t, Message& why) {
    const int n = static_cast<int>(q0_.size());
    if (sp.kind != Setpoint::Kind::Joint) return why.set("only joint goals are accepted"), false;
    if (sp.num_values != n) return why.set("joint goal has %d values, expected %d", sp.num_values, n), false;
    if (!std::isfinite(sp.duration) || sp.duration < 0)
      return why.set("goal duration %g s is not a finite non-negative number", sp.duration), false;
    VectorN now(n), ignored(n);
    sample(t, now, ignored);
    for (int i = 0; i < n; ++i) {
      const double v = sp.values[i];
      if (!std::isfinite(v) || v < lo_[i] || v > hi_[i])
        return why.set("joint %d goal %g rad outside the soft limits [%g, %g]", i + 1, v, lo_[i], hi_[i]), false;
      const double peak = kQuinticPeakRate * std::abs(v - now[i]) / std::max(sp.duration, 1e-9);
      if (peak > vmax_[i])
        return why.set("joint %d would peak at %.3g rad/s > limit %.3g rad/s: use a longer duration", i + 1, peak,
                       vmax_[i]),
               false;
    }
    q0_ = now, q1_ = sp.vector(), t0_ = t, T_ = sp.duration;
    return true;
  }
  /// Desired position and velocity at t.
  void sample(double t, VectorN& q, VectorN& qd) const {
    if (T_ <= 0) {
      q = q1_, qd.setZero(q1_.size());
      return;
    }
    const QuinticScaling s = quintic((t - t0_) / T_);
    const double rate = (t - t0_) >= T_ ? 0.0 : s.ds_du / T_;
    q = q0_ + s.s * (q1_ - q0_);
    qd = rate * (q1_ - q0_);
  }
  bool finished(double t) const { return t >= t0_ + T_; }

 private:
  VectorN lo_, hi_, vmax_, q0_, q1_;
  double t0_ = 0, T_ = 0;
};

}  // namespace torquelab
