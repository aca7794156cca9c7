// Near a singularity (issue 13): a pose goal at 86 % of the reach the workspace check allows,
// with the tool pointing up (0.08, 0, 1.22, identity orientation) from the home pose: the path
// ends at the stretched arm, where J loses rank and Λ = (J M⁻¹ Jᵀ)⁻¹ grows without bound. The
// claim: the goal is reached or the arm stops short, with no HAL limit trip and no fallback —
// judged on the recorded channels, the singular value from the test's own model.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "controllers/task_space_rig.h"

namespace torquelab::testing {
namespace {

TEST(Singularity, StretchedArmGoalIsReachedOrStoppedShortWithoutALimitTrip) {
  const std::string robot = "iiwa14";
  Stack stack(robot_path(robot), 7975);
  ASSERT_TRUE(enable_settled(stack)) << stack.logs();
  ASSERT_TRUE(stack.switch_to("computed_torque", 0.2).ok);
  stack.run_until(stack.now() + 0.3);
  const double t0 = stack.now();
  const Eigen::Vector3d goal(0.08, 0, 1.22);
  auto r = stack.goal(setpoint_t::POSE, {goal.x(), goal.y(), goal.z(), 1, 0, 0, 0}, 3.0);
  ASSERT_TRUE(r.ok) << r.message;  // inside the workspace sphere: accepted
  stack.run_until(t0 + 5.0);
  const auto states = stack.states();
  const RobotDescription desc = robot_description(robot);
  Model model(desc);
  ModelData d = model.make_data();
  double sigma_min = 1e9, vmax_ratio = 0, end_speed = 0;
  int n = desc.config.num_joints();
  bool left_enabled = false;
  for (const auto& s : states) {
    if (s.t < t0) continue;
    left_enabled = left_enabled || s.hal_state != hal_status_t::STATE_ENABLED;
    const Eigen::Map<const Eigen::VectorXd> q(s.q.data(), n), qd(s.qd.data(), n);
    model.compute(q, qd, d);
    sigma_min = std::min(sigma_min, d.task_min_singular_value);
    for (int i = 0; i < n; ++i) vmax_ratio = std::max(vmax_ratio, std::abs(s.qd[i]) / desc.config.joints[i].velocity);
    if (s.t > t0 + 4.5) end_speed = std::max(end_speed, qd.cwiseAbs().maxCoeff());
  }
  const Eigen::Vector3d end = tip_track(robot, {states.back()}).p[0];
  const auto st = stack.supervisor_status();
  const auto hal = stack.hal_status();
  std::printf(
      "singular goal: end %.1f mm from the goal, smallest singular value of J %.4f, peak |qd|/limit %.2f, "
      "end |qd| max %.4f rad/s, HAL %s, supervisor %s '%s'\n",
      (end - goal).norm() * 1e3, sigma_min, vmax_ratio, end_speed, hal.state_reason.c_str(), st.active.c_str(),
      st.fallback_reason.c_str());
  EXPECT_FALSE(left_enabled) << "the HAL left ENABLED: " << hal.state_reason;
  EXPECT_EQ(hal.limit_trips, 0);
  EXPECT_EQ(st.fallback_reason, "");
  EXPECT_EQ(st.active, "computed_torque");
  EXPECT_LT(vmax_ratio, 1.0);
  const bool reached = (end - goal).norm() < 0.01;
  EXPECT_TRUE(reached || end_speed < 0.05) << "neither reached nor stopped";
}

}  // namespace
}  // namespace torquelab::testing
