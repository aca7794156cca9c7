// The task-space plugins' guard near singularities and joint limits (controllers/task_guard.h: TaskGuard,
// task_torque), in process against the model: away from a singularity task_torque is the
// theory's law to rounding; its damped form is the same law when the damping vanishes; at the
// singularity itself the task force stays within the declared bound; the reference rate falls
// to zero at the joint-velocity and soft position limits, and only toward them.
#include <gtest/gtest.h>

#include <random>

#include "controllers/pose_goal.h"
#include "controllers/rate_shaper.h"
#include "controllers/task_guard.h"
#include "controllers/task_reference.h"
#include "controllers/task_torque.h"
#include "controllers/task_space_rig.h"

namespace torquelab::testing {
namespace {

struct Law {
  RobotDescription robot = robot_description("iiwa14");
  Model model{robot};
  ModelData d = model.make_data();
  TaskSpace task = TaskSpace::from(robot.config, "test");
  TaskTorqueScratch scratch;
  /// The theory's law: τ = Jᵀ(Λ a + μ + p) + Nᵀ τ₀.
  VectorN plain(const VectorT& a, const VectorN& tau0) const {
    const VectorT F = d.task_inertia * a + d.task_coriolis + d.task_gravity;
    return d.J_task.transpose() * F + d.nullspace_projector * tau0;
  }
};

TEST(TaskTorque, IsTheLawAwayFromSingularitiesAndItsDampedFormIsTooWhenTheDampingVanishes) {
  Law L;
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-1, 1);
  for (int k = 0; k < 50; ++k) {
    VectorN q(7), qd(7), tau0(7), tau(7);
    for (int i = 0; i < 7; ++i) q[i] = L.robot.config.home[i] + 0.5 * u(rng), qd[i] = u(rng), tau0[i] = 5 * u(rng);
    L.model.compute(q, qd, L.d);
    VectorT a(6);
    for (int i = 0; i < 6; ++i) a[i] = 3 * u(rng);
    const VectorN want = L.plain(a, tau0);
    TaskGuard guard;
    ASSERT_GT(L.d.task_min_singular_value, guard.singular_margin);
    task_torque(L.d, L.task, guard, a, nullptr, tau0, L.scratch, tau);
    EXPECT_LT((tau - want).cwiseAbs().maxCoeff(), 1e-12) << "k " << k;
    // The damped branch (margin above σ) with λ² → 0: the rewritten form of the same law.
    guard.singular_margin = 10;
    guard.max_task_mass = 1e12;
    task_torque(L.d, L.task, guard, a, nullptr, tau0, L.scratch, tau);
    EXPECT_LT((tau - want).cwiseAbs().maxCoeff(), 1e-6 * (1 + want.cwiseAbs().maxCoeff())) << "k " << k;
  }
}

TEST(TaskTorque, AtTheStretchedArmTheTaskForceStaysWithinTheDeclaredBound) {
  Law L;
  VectorN q = VectorN::Zero(7), qd = VectorN::Zero(7), tau(7);  // all joints 0: the arm straight up
  L.model.compute(q, qd, L.d);
  EXPECT_TRUE(L.d.task_singular || L.d.task_min_singular_value < 1e-6) << L.d.task_min_singular_value;
  VectorT a(6);
  a << 0.5, 0.5, 0.5, 0, 0, 0;  // m/s² along every axis, the singular one (vertical) included
  TaskGuard guard;
  task_torque(L.d, L.task, guard, a, nullptr, L.d.c + L.d.g, L.scratch, tau);
  ASSERT_TRUE(tau.allFinite());
  // The task force Λ_d (a − J̇q̇) with λ² = 1/max_task_mass has |F| ≤ max_task_mass |a|.
  const VectorN task_part = tau - (L.d.c + L.d.g);
  const Eigen::VectorXd F = L.d.J_task.transpose().completeOrthogonalDecomposition().solve(Eigen::VectorXd(task_part));
  EXPECT_LE(F.norm(), guard.max_task_mass * a.norm() * (1 + 1e-6)) << F.transpose();
}

TEST(TaskGuardRate, FallsToZeroAtTheLimitsAndOnlyTowardThem) {
  const RobotDescription robot = robot_description("planar2");
  Model model(robot);
  ControllerContext ctx{robot, model};
  ctx.num_joints = 2;
  JointHeadroom h;
  h.configure(ctx);
  TaskGuard g;  // slow_down_at 0.75; velocity limit 5 rad/s; soft limits ±(3.1 − 0.05)
  const Eigen::Vector2d q0(0, 0);
  EXPECT_DOUBLE_EQ(g.rate(q0, Eigen::Vector2d(0.74 * 5, 0), h), 1.0);
  EXPECT_NEAR(g.rate(q0, Eigen::Vector2d(0.85 * 5, 0), h), 0.5, 1e-12);
  EXPECT_NEAR(g.rate(q0, Eigen::Vector2d(0, -0.95 * 5), h), 0.0, 1e-12);
  EXPECT_DOUBLE_EQ(g.rate(q0, Eigen::Vector2d(0, -0.99 * 5), h), 0.0);
  const double upper = 3.1 - 0.05;
  // Toward the upper soft limit at 0.1 rad/s: braking room 0.05 + 0.01/(2 · 20) = 0.05025 rad
  // (a = 5 rad/s / 0.25 s).
  EXPECT_DOUBLE_EQ(g.rate(Eigen::Vector2d(upper - 0.16, 0), Eigen::Vector2d(0.1, 0), h), 1.0);
  EXPECT_NEAR(g.rate(Eigen::Vector2d(upper - 0.10025, 0), Eigen::Vector2d(0.1, 0), h), 0.5, 1e-9);
  EXPECT_DOUBLE_EQ(g.rate(Eigen::Vector2d(upper - 0.04, 0), Eigen::Vector2d(0.1, 0), h), 0.0);
  // At 3 rad/s 0.2 rad of room is not enough: 0.05 + 9/40 = 0.275 rad are needed.
  EXPECT_DOUBLE_EQ(g.rate(Eigen::Vector2d(upper - 0.2, 0), Eigen::Vector2d(3.0, 0), h), 0.0);
  EXPECT_DOUBLE_EQ(g.rate(Eigen::Vector2d(upper - 0.04, 0), Eigen::Vector2d(-0.1, 0), h), 1.0) << "moving away";
  g.slow_down_at = 1;
  EXPECT_DOUBLE_EQ(g.rate(Eigen::Vector2d(upper - 0.04, 0), Eigen::Vector2d(5, 0), h), 1.0) << "off";
}

// The reference clock's rate (PoseGoal::advance) follows its target through a critically damped
// filter: against the closed form r(t) = g + Δ(1 + ωt)e^{−ωt} for a step of the target from 1 to
// g, ṙ is continuous (its change per cycle at most ω²Δ·dt, where the first-order slew it replaces
// jumped to −1/0.15 s⁻¹ at once: a step of ṙ·ẋ_d in the task acceleration), and a target that
// flips ±0.02 every cycle (one computed from a noisy q̇) moves ṙ by a few 0.01 s⁻¹, not between
// its bounds.
TEST(PoseGoalRate, FollowsItsTargetSmoothlyAndFiltersANoisyOne) {
  PoseGoal goal;
  const double dt = 1e-3, w = PoseGoal::kRateOmega;
  goal.hold(Eigen::Vector3d::Zero(), Eigen::Matrix3d::Identity(), 0);
  const double g = 0.5, delta = 1 - g;
  double prev_dot = 0, largest_change = 0, worst_error = 0;
  for (int k = 1; k <= 400; ++k) {
    goal.advance(k * dt, g);
    const double t = k * dt;
    worst_error = std::max(worst_error, std::abs(goal.rate() - (g + delta * (1 + w * t) * std::exp(-w * t))));
    largest_change = std::max(largest_change, std::abs(goal.rate_dot() - prev_dot));
    prev_dot = goal.rate_dot();
  }
  EXPECT_LT(worst_error, 0.02 * delta) << "the filter's discretisation (ω dt = 0.03)";
  EXPECT_LE(largest_change, w * w * delta * dt * (1 + 1e-9));
  EXPECT_NEAR(goal.rate(), g, 1e-3);
  // Down at most 1/0.15 s⁻¹: a step to 0 is ṙ-bounded, and within 1 % of 0 after 0.3 s.
  PoseGoal stop;
  stop.hold(Eigen::Vector3d::Zero(), Eigen::Matrix3d::Identity(), 0);
  double fastest = 0;
  for (int k = 1; k <= 300; ++k) {
    stop.advance(k * dt, 0.0);
    fastest = std::min(fastest, stop.rate_dot());
  }
  EXPECT_GE(fastest, -1 / 0.15 - 1e-12);
  EXPECT_LT(stop.rate(), 0.01);

  PoseGoal noisy;
  noisy.hold(Eigen::Vector3d::Zero(), Eigen::Matrix3d::Identity(), 0);
  for (int k = 1; k <= 500; ++k) noisy.advance(k * dt, 0.8);  // settle near 0.8
  double lo = 1e9, hi = -1e9;
  for (int k = 501; k <= 1000; ++k) {
    noisy.advance(k * dt, 0.8 + (k % 2 ? 0.02 : -0.02));
    lo = std::min(lo, noisy.rate_dot()), hi = std::max(hi, noisy.rate_dot());
  }
  EXPECT_LT(hi - lo, 0.05) << "ṙ swings by " << hi - lo << " s⁻¹";
}

}  // namespace
}  // namespace torquelab::testing

// RateShaper: the shaped torque is the law's torque at a task acceleration between the last
// applied one and the commanded one (checked against a second computation of τ at that
// acceleration), within the per-cycle step of the previous output, and the largest such: one
// joint sits exactly at the step. A change within the step passes untouched.
namespace torquelab::testing {
namespace {
TEST(RateShaper, SlowsTheTaskAccelerationToTheLargestTorqueWithinTheStep) {
  Law L;
  VectorN q(7), qd = VectorN::Zero(7), tau0 = VectorN::Zero(7);
  for (int i = 0; i < 7; ++i) q[i] = L.robot.config.home[i];
  L.model.compute(q, qd, L.d);
  TaskGuard guard;
  auto torque_at = [&](const VectorT& a, VectorN& tau) {
    task_torque(L.d, L.task, guard, a, nullptr, tau0, L.scratch, tau);
  };
  RateShaper shaper;
  shaper.step = 1.0;
  shaper.a_prev.setZero(6);
  shaper.tau_prev.setZero(7);
  shaper.tau_keep.setZero(7);
  VectorT a0 = VectorT::Zero(6);
  VectorN tau(7);
  torque_at(a0, tau);
  EXPECT_EQ(shaper.shape(a0, tau, torque_at), 1.0);  // first output: the reference, as it is
  const VectorN start = tau;

  VectorT a(6);
  a << 8, 0, 0, 0, 0, 0;  // a position step's acceleration, far beyond one cycle's torque change
  torque_at(a, tau);
  ASSERT_GT((tau - start).cwiseAbs().maxCoeff(), 1.0);
  const double beta = shaper.shape(a, tau, torque_at);
  EXPECT_GT(beta, 0);
  EXPECT_LT(beta, 1);
  EXPECT_NEAR((tau - start).cwiseAbs().maxCoeff(), 1.0, 1e-9) << "the largest: one joint at the step";
  VectorN expect(7);
  torque_at(beta * a, expect);
  EXPECT_LT((tau - expect).cwiseAbs().maxCoeff(), 1e-9) << "the law's own torque at β a: no other task axis";
  EXPECT_LT((shaper.a_prev - beta * a).norm(), 1e-12);

  VectorT small = shaper.a_prev;  // within the step now: untouched
  small[0] += 1e-3;
  torque_at(small, tau);
  const VectorN want = tau;
  EXPECT_EQ(shaper.shape(small, tau, torque_at), 1.0);
  EXPECT_EQ(tau, want);
}
}  // namespace
}  // namespace torquelab::testing
