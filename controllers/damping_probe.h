#pragma once
// The damping a control law puts on each joint, measured from outside the law, and the
// discrete-time bound it must stay under (docs/sdk.md, "Gains that a 1 kHz loop can take").
//
// A joint of inverse inertia M⁻¹_jj, commanded every dt with a damping b, changes its velocity by
// the factor 1 − a per cycle, a = b · dt · M⁻¹_jj: stable for a < 2, for a < 1 with the one cycle
// of delay a real drive adds, and without ringing for a < 0.5. The law's damping matrix is
// measured as B = −∂τ/∂q̇ by finite differences at one pose; a_j = dt · (M⁻¹ B)_jj.
//
// Used by `torquelab check-plugin` (at the robot's home pose, the parameters' defaults) and by
// the supervisor's answer to `torquelab param` (at the measured pose, the values in force), each
// on an instance of the controller of its own: the probe updates it 2n + 1 times.
#include <cstdio>
#include <string>

#include "controllers/controller.h"
#include "model/model.h"

namespace torquelab {

struct JointDamping {
  double worst_a = 0;  // the largest a_j
  int joint = -1;      // its joint, 0-based (-1: no joint is damped)
  double m_inv = 0;    // M⁻¹_jj of that joint, 1/(kg·m²)
  static constexpr double kRingsAbove = 0.5;
};

/// Measures −∂τ/∂q̇ of a started controller at `q` (at rest: q̇ = 0) with `in`'s other inputs.
/// `d` is `model`'s data; left computed at (q, 0). The controller's last update is at rest.
inline JointDamping measure_joint_damping(Controller& c, Model& model, const VectorN& q, ControlInput in,
                                          ModelData& d) {
  const int n = model.num_joints();
  const double eps = 1e-3;  // rad/s: small against any gain's range, large against rounding
  VectorN rest = VectorN::Zero(n), qd = VectorN::Zero(n);
  ControlOutput out;
  out.tau = VectorN::Zero(n);
  in.model = &d;
  model.compute(q, rest, d);
  c.update(in, out);
  const VectorN tau0 = out.tau;
  MatrixN B(n, n);
  for (int j = 0; j < n; ++j) {
    qd.setZero();
    qd[j] = eps;
    model.compute(q, qd, d);
    c.update(in, out);
    B.col(j) = -(out.tau - tau0) / eps;
    model.compute(q, rest, d);
    c.update(in, out);  // back at rest
  }
  const MatrixN MinvB = d.M_inv * B;
  JointDamping r;
  for (int j = 0; j < n; ++j) {
    const double a = in.dt * MinvB(j, j);
    if (a > r.worst_a) r.worst_a = a, r.joint = j, r.m_inv = d.M_inv(j, j);
  }
  return r;
}

/// "" when the damping is below kRingsAbove; else a warning naming the joint, `a` and what to do.
inline std::string damping_warning(const JointDamping& r, double dt, const std::string& where) {
  if (r.joint < 0 || r.worst_a <= JointDamping::kRingsAbove) return "";
  char buf[400];
  std::snprintf(buf, sizeof buf,
                "joint %d is damped with a = %.3g %s (a = dt M^-1 b, dt %.3g s, M^-1 %.4g 1/(kg m^2)): above 0.5 it "
                "rings, above 1 a real drive's cycle of delay makes it oscillate at the cycle rate; lower the "
                "damping this joint sees",
                r.joint + 1, r.worst_a, where.c_str(), dt, r.m_inv);
  return buf;
}

}  // namespace torquelab
