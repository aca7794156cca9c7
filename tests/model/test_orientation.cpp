// Orientation maps of docs/architecture.md §1 against finite differences of the RPY angles and the
// quaternion along a rotation with known angular velocity, and the RPY convention against
// urdfdom's own (R = Rz(yaw) Ry(pitch) Rx(roll)).
#include <gtest/gtest.h>
#include <urdf_model/pose.h>

#include <random>

#include "model/model.h"

namespace torquelab {
namespace {

Eigen::Matrix3d exp_so3(const Eigen::Vector3d& w) {
  const double a = w.norm();
  return a < 1e-15 ? Eigen::Matrix3d::Identity() : Eigen::AngleAxisd(a, w / a).toRotationMatrix();
}

TEST(Orientation, RpyConventionMatchesUrdf) {
  std::mt19937 rng(1);
  std::uniform_real_distribution<double> u(-3, 3), p(-1.5, 1.5);
  for (int k = 0; k < 100; ++k) {
    const Eigen::Vector3d rpy(u(rng), p(rng), u(rng));
    urdf::Rotation r;
    r.setFromRPY(rpy[0], rpy[1], rpy[2]);
    double x, y, z, w;
    r.getQuaternion(x, y, z, w);
    const Eigen::Matrix3d R_urdf = Eigen::Quaterniond(w, x, y, z).toRotationMatrix();
    EXPECT_LT((rotation_from_rpy(rpy) - R_urdf).cwiseAbs().maxCoeff(), 1e-12);
    EXPECT_LT((rpy_from_rotation(R_urdf) - rpy).cwiseAbs().maxCoeff(), 1e-9);
  }
}

TEST(Orientation, RpyRateMapMatchesFiniteDifference) {
  std::mt19937 rng(2);
  std::uniform_real_distribution<double> u(-3, 3), p(-1.4, 1.4), w(-2, 2);
  for (int k = 0; k < 100; ++k) {
    const Eigen::Vector3d rpy(u(rng), p(rng), u(rng)), omega(w(rng), w(rng), w(rng));
    const Eigen::Matrix3d R0 = rotation_from_rpy(rpy);
    const double h = 1e-6;  // R(t) = exp([ω] t) R0: ω in the base frame
    Eigen::Vector3d fd =
        (rpy_from_rotation(exp_so3(omega * h) * R0) - rpy_from_rotation(exp_so3(-omega * h) * R0)) / (2 * h);
    Eigen::Matrix3d J_R;
    ASSERT_TRUE(rpy_rate_map(rpy, J_R));
    EXPECT_LT((J_R * omega - fd).norm(), 1e-6 * std::max(1.0, fd.norm()));
  }
}

TEST(Orientation, RpyRateMapRefusesPitchNinetyDegrees) {
  Eigen::Matrix3d J_R = Eigen::Matrix3d::Zero();
  EXPECT_FALSE(rpy_rate_map(Eigen::Vector3d(0.2, M_PI / 2, -0.4), J_R));
  EXPECT_FALSE(rpy_rate_map(Eigen::Vector3d(0.2, -M_PI / 2, -0.4), J_R));
  EXPECT_TRUE(J_R.isZero());
  EXPECT_TRUE(rpy_rate_map(Eigen::Vector3d(0.2, M_PI / 2 - 1e-3, -0.4), J_R));
}

TEST(Orientation, QuaternionRateMapMatchesFiniteDifference) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> w(-2, 2);
  for (int k = 0; k < 100; ++k) {
    const Eigen::Quaterniond q0 = Eigen::Quaterniond::UnitRandom();
    const Eigen::Vector3d omega(w(rng), w(rng), w(rng));
    const double h = 1e-6;
    const Eigen::Quaterniond qp(exp_so3(omega * h) * q0.toRotationMatrix());
    Eigen::Quaterniond qm(exp_so3(-omega * h) * q0.toRotationMatrix());
    // Same hemisphere as q0 (q and −q are the same rotation).
    Eigen::Vector4d vp(qp.w(), qp.x(), qp.y(), qp.z()), vm(qm.w(), qm.x(), qm.y(), qm.z()),
        v0(q0.w(), q0.x(), q0.y(), q0.z());
    if (vp.dot(v0) < 0) vp = -vp;
    if (vm.dot(v0) < 0) vm = -vm;
    const Eigen::Vector4d fd = (vp - vm) / (2 * h);
    EXPECT_LT((quaternion_rate_map(q0) * omega - fd).norm(), 1e-6);
  }
}

}  // namespace
}  // namespace torquelab
