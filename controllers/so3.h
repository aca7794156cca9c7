// Rotations as the task-space laws use them: the orientation error lives on SO(3) (axis-angle of
// R_d Rᵀ), never in subtracted Euler angles, because ω is not the derivative of any 3-vector of
// coordinates. RPY appears only as a set-point coordinate (model/model.h: rotation_from_rpy,
// rpy_rate_map, which refuses the β = ±90° singularity). Header-only, allocation-free.
#pragma once

#include <Eigen/Geometry>

namespace torquelab {

using Eigen::Matrix3d;
using Eigen::Vector3d;

/// log: SO(3) → so(3) as a 3-vector (axis × angle, angle in [0, π]).
inline Vector3d rotation_log(const Matrix3d& R) {
  const Eigen::AngleAxisd aa(R);
  return aa.angle() * aa.axis();
}
inline Matrix3d rotation_exp(const Vector3d& w) {
  const double a = w.norm();
  return a < 1e-15 ? Matrix3d::Identity() : Eigen::AngleAxisd(a, w / a).toRotationMatrix();
}

}  // namespace torquelab
