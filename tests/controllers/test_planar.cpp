// Task-space control on the task space a robot declares (issue 13), where the theory can be
// checked by hand: the planar arms' task is the tip position (x, y), m = 2. planar2 (n = 2) is
// square; planar3 (n = 3) is redundant, with a one-dimensional null space. Through the real HAL
// (lockstep) and supervisor; every expectation is computed here: the closed form of
// ë + D ė + K e = 0 (K = 100, D = 20, the shipped gains), the tip from the recorded joint states
// by the test's own model.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "controllers/moore_penrose_plugin.h"
#include "controllers/task_space_rig.h"

namespace torquelab::testing {
namespace {

struct PlanarCase {
  const char* robot;
  int port;
};

class PlanarComputedTorque : public ::testing::TestWithParam<PlanarCase> {};

TEST_P(PlanarComputedTorque, PositionStepFollowsTheClosedForm) {
  const std::string robot = GetParam().robot;
  Stack stack(robot_path(robot), GetParam().port);
  ASSERT_TRUE(enable_settled(stack)) << stack.logs();
  auto r = stack.switch_to("computed_torque");
  ASSERT_TRUE(r.ok) << r.message;
  stack.run_until(stack.now() + 0.5);
  const Eigen::Vector3d p0 = tip_track(robot, {stack.states().back()}).p[0];
  const double step = 0.03;
  const Eigen::Vector3d u = Eigen::Vector3d(1, -1, 0).normalized();
  const Eigen::Vector3d goal = p0 + step * u;
  // A goal with the orientation of a six-axis task is refused, naming the declared axes.
  r = stack.goal(setpoint_t::POSE, {goal.x(), goal.y(), 0.0, 1, 0, 0, 0}, 0.0);
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.message.find("expected 2: the task axes x, y"), std::string::npos) << r.message;
  const double t_goal = stack.now();
  r = stack.goal(setpoint_t::POSE, {goal.x(), goal.y()}, 0.0);
  ASSERT_TRUE(r.ok) << r.message;
  stack.run_until(t_goal + 1.5);
  const double t0 = effect_time(stack, t_goal - 0.01, 1e-4);
  ASSERT_GT(t0, 0);
  const TipTrack tr = tip_track(robot, stack.states());
  double sq = 0, max_other = 0;
  int count = 0;
  std::vector<double> ts, meas, ref;
  for (size_t i = 0; i < tr.t.size(); ++i) {
    const double t = tr.t[i] - t0;
    if (t < 0 || t > 1.2) continue;
    const Eigen::Vector3d e = goal - tr.p[i];
    const double a = e.dot(u), cf = closed_form(100, 20, step, t);
    sq += (a - cf) * (a - cf);
    ++count;
    max_other = std::max(max_other, (e - a * u).head<2>().norm());
    ts.push_back(t);
    meas.push_back(a);
    ref.push_back(cf);
  }
  plot("ct_step_" + robot, robot + ": task error after a 3 cm step (x, y task)", "error (m)",
       {"t (s)", "measured", "closed form"}, {ts, meas, ref});
  const double rms = std::sqrt(sq / std::max(count, 1));
  std::printf("%s x-y step: RMS deviation from the closed form %.3f %% of the step, cross-axis max %.3f %%\n",
              robot.c_str(), 100 * rms / step, 100 * max_other / step);
  ASSERT_GT(count, 1000);
  EXPECT_LE(rms, 0.002 * step) << "measured 0.05 % (planar2), 0.03 % (planar3)";
  EXPECT_LE(max_other, 0.001 * step) << "measured 0.008 %, 0.001 %";
  const auto st = stack.supervisor_status();
  EXPECT_EQ(st.active, "computed_torque");
  EXPECT_EQ(st.fallback_reason, "");
}

INSTANTIATE_TEST_SUITE_P(Planar, PlanarComputedTorque,
                         ::testing::Values(PlanarCase{"planar2", 7962}, PlanarCase{"planar3", 7963}),
                         [](const auto& info) { return std::string(info.param.robot); });

struct SelfMotion {
  double joint_moved = 0, tip_dev = 0;
};

/// nullspace on planar3: a posture goal that bends joint 3 by +0.8 rad over 1.5 s; the
/// largest joint-3 travel and the largest tip deviation from where it was.
SelfMotion posture_move(int port, bool moore_penrose) {
  const std::string robot = "planar3";
  Stack stack(robot_path(robot), port);
  EXPECT_TRUE(enable_settled(stack)) << stack.logs();
  const std::string law = moore_penrose ? load_moore_penrose(stack) : "nullspace";
  EXPECT_TRUE(stack.switch_to(law, 0.05).ok);
  stack.run_until(stack.now() + 0.5);
  const auto before = stack.states().back();
  const Eigen::Vector3d p0 = tip_track(robot, {before}).p[0];
  std::vector<double> q = before.q;
  q[2] += 0.8;
  const double t0 = stack.now();
  const auto r = stack.goal(setpoint_t::POSTURE, q, 1.5);
  EXPECT_TRUE(r.ok) << r.message;
  stack.run_until(t0 + 2.0);
  SelfMotion out;
  std::vector<double> ts, dev, q3;
  for (const auto& s : stack.states()) {
    // While the HAL applies the law (Moore–Penrose may drive a joint into its limit: the hold
    // that follows is not the projector's doing).
    if (s.t < t0 || s.hal_state != hal_status_t::STATE_ENABLED) continue;
    const double d = (tip_track(robot, {s}).p[0] - p0).head<2>().norm();
    out.tip_dev = std::max(out.tip_dev, d);
    out.joint_moved = std::max(out.joint_moved, std::abs(s.q[2] - before.q[2]));
    ts.push_back(s.t - t0);
    dev.push_back(d * 1e3);
    q3.push_back(s.q[2] - before.q[2]);
  }
  plot(std::string("nullspace_planar3_") + (moore_penrose ? "moore_penrose" : "dyn_consistent"),
       std::string("planar3 posture move, ") +
           (moore_penrose ? "Moore-Penrose projector" : "N^T (dynamically consistent)"),
       "mm | rad", {"t (s)", "tip deviation (mm)", "q3 - q3(0) (rad)"}, {ts, dev, q3});
  if (!moore_penrose) {
    EXPECT_EQ(stack.supervisor_status().fallback_reason, "");
  }
  return out;
}

TEST(PlanarNullspace, PostureMovesTheElbowTheTipStaysAndMoorePenroseDoesNot) {
  const SelfMotion dc = posture_move(7964, false);
  const SelfMotion mp = posture_move(7965, true);
  std::printf(
      "planar3 posture move: N^T joint 3 %.3f rad, tip deviation %.4f mm; Moore-Penrose joint 3 %.3f rad, tip "
      "deviation %.3f mm\n",
      dc.joint_moved, dc.tip_dev * 1e3, mp.joint_moved, mp.tip_dev * 1e3);
  EXPECT_GE(dc.joint_moved, 0.3) << "the posture moved through the null space";
  EXPECT_LE(dc.tip_dev, 0.5e-3) << "N^T: the tip stays";
  EXPECT_GE(mp.joint_moved, 0.2);
  EXPECT_GE(mp.tip_dev, 5 * dc.tip_dev) << "Moore-Penrose disturbs the task visibly more";
  EXPECT_GE(mp.tip_dev, 1e-3);
}

}  // namespace
}  // namespace torquelab::testing
