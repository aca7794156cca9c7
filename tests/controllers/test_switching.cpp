// Switching between every pair of controllers (hold, joint_pd, computed_torque,
// hybrid_force_position in free air, nullspace) in both directions while a goal is under way,
// and the refusals of issue 5. Expectations: the torque-rate limit of robot.yaml (1 N·m per
// 1 ms cycle) checked on the commands the HAL received, the supervisor status, the tip pose
// from the test's own model.
#include <gtest/gtest.h>

#include <cmath>

#include "controllers/task_space_rig.h"

namespace torquelab::testing {
namespace {

constexpr double kRateStep = 1.0 + 1e-9;  // N·m per cycle, robot.yaml torque_rate_limit × 1 ms

// A goal that sets the arm moving under controller `name` (sign alternates to stay near home).
void start_motion(Stack& stack, const std::string& robot, const std::string& name, double sign) {
  const StateSample s = stack.states().back();
  if (name == "hold") return;  // hold takes no goals: it holds where it took over
  Stack::Reply r{true, ""};
  if (name == "joint_pd") {
    std::vector<double> q = s.q;
    q[0] += sign * 0.15;
    q[3] += sign * 0.1;
    r = stack.goal(setpoint_t::JOINT, q, 0.8);
  } else {
    const TipTrack tr = tip_track(robot, {s});
    const Eigen::Vector3d p = tr.p[0] + Eigen::Vector3d(0, sign * 0.04, sign * 0.02);
    const Eigen::Quaterniond q(tr.R[0]);
    r = stack.goal(setpoint_t::POSE, {p.x(), p.y(), p.z(), q.w(), q.x(), q.y(), q.z()}, 0.8);
  }
  EXPECT_TRUE(r.ok) << name << ": " << r.message;
}

TEST(Switching, EveryOrderDuringMotionStaysWithinTorqueRateLimit) {
  const std::string robot = "iiwa14";
  const std::vector<std::string> names = {"hold", "joint_pd", "computed_torque", "hybrid_force_position", "nullspace"};
  // An Eulerian circuit of the complete directed graph on the five controllers: every ordered
  // pair (a → b, a ≠ b) exactly once, 20 switches.
  const std::vector<int> order = {0, 4, 3, 4, 2, 4, 1, 4, 0, 3, 2, 3, 1, 3, 0, 2, 1, 2, 0, 1, 0};
  Stack stack(robot_path(robot), 7910);
  ASSERT_TRUE(enable_settled(stack)) << stack.logs();
  stack.run_until(stack.now() + 0.1);
  std::vector<bool> seen(25, false);
  double sign = 1;
  std::vector<double> ts, steps;
  int hard_cut = 0;  // hard switches whose step the limiter cut: the detector below can see a cut
  for (size_t k = 1; k < order.size(); ++k) {
    const std::string& from = names[order[k - 1]];
    const std::string& to = names[order[k]];
    seen[order[k - 1] * 5 + order[k]] = true;
    start_motion(stack, robot, from, sign);
    sign = -sign;
    stack.run_until(stack.now() + 0.25);       // mid-goal: the arm is moving
    const double blend = (k % 2) ? 0.0 : 0.1;  // a hard switch and a cross-fade, alternately
    const double t_switch = stack.now();
    const auto r = stack.switch_to(to, blend);
    ASSERT_TRUE(r.ok) << from << " -> " << to << ": " << r.message;
    stack.run_until(t_switch + 0.15);
    double at = 0;
    const double step = max_command_step(stack, t_switch - 0.005, t_switch + 0.15, &at);
    ts.push_back(t_switch);
    steps.push_back(step);
    EXPECT_LE(step, kRateStep) << from << " -> " << to << " (blend " << blend << " s): |Δτ| " << step
                               << " N·m at t = " << at;
    // The bound above holds by construction (the supervisor's limiter clamps every command to
    // it). A cross-fade must not need the limiter at all: no command step reaches the limit,
    // where a cut cycle's step sits exactly.
    if (blend == 0 && step >= kRateStep - 1e-6) ++hard_cut;
    if (blend > 0) {
      EXPECT_LT(step, kRateStep - 1e-6) << from << " -> " << to << ": the cross-fade reached the torque-rate limit "
                                        << "(the limiter cut) at t = " << at;
    }
    const auto st = stack.supervisor_status();
    // The status is published at a wall-clock rate: a cross-fade may still show as under way.
    EXPECT_TRUE(st.active == to || st.blending_to == to) << from << " -> " << to << ": active " << st.active;
    EXPECT_EQ(st.fallback_reason, "") << from << " -> " << to;
    EXPECT_TRUE(st.commanding);
  }
  for (int a = 0; a < 5; ++a)
    for (int b = 0; b < 5; ++b)
      if (a != b) {
        EXPECT_TRUE(seen[a * 5 + b]) << names[a] << " -> " << names[b] << " not exercised";
      }
  EXPECT_GT(hard_cut, 0) << "no hard switch reached the limit: a cut would not be seen either";
  // Over the whole run, not just the switch windows.
  EXPECT_LE(max_command_step(stack, 0, stack.now()), kRateStep);
  EXPECT_EQ(stack.hal_status().watchdog_trips, 0);
  plot("switch_torque_steps", "largest per-cycle torque change in the 150 ms after each switch", "N*m",
       {"t (s)", "max |dtau|"}, {ts, steps});
}

// Refusals: a clear message, and the arm stays held by what was in control.
struct Held {
  double max_tip_move = 0, max_joint_move = 0;
};
Held held_since(Stack& stack, const std::string& robot, double t0) {
  const auto states = stack.states();
  std::vector<StateSample> after;
  for (const auto& s : states)
    if (s.t >= t0) after.push_back(s);
  Held h;
  if (after.empty()) return h;
  const TipTrack tr = tip_track(robot, after);
  for (size_t i = 0; i < after.size(); ++i) {
    h.max_tip_move = std::max(h.max_tip_move, (tr.p[i] - tr.p[0]).norm());
    for (size_t j = 0; j < after[i].q.size(); ++j)
      h.max_joint_move = std::max(h.max_joint_move, std::abs(after[i].q[j] - after[0].q[j]));
  }
  return h;
}

TEST(Refusals, HybridWithoutForceSensor) {
  Stack stack(robot_path("planar2"), 7920);
  ASSERT_TRUE(enable_settled(stack)) << stack.logs();
  stack.run_until(stack.now() + 0.1);
  const double t0 = stack.now();
  const auto r = stack.switch_to("hybrid_force_position");
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.message.find("F/T sensor"), std::string::npos) << r.message;
  EXPECT_NE(r.message.find("planar2"), std::string::npos) << r.message;
  stack.run_until(t0 + 0.3);
  const auto st = stack.supervisor_status();
  EXPECT_EQ(st.active, "hold");
  EXPECT_TRUE(st.commanding);
  EXPECT_LE(held_since(stack, "planar2", t0).max_joint_move, 1e-3);
}

TEST(Refusals, NullspaceOnNonRedundantArm) {
  Stack stack(robot_path("iiwa14_6dof"), 7921);
  ASSERT_TRUE(enable_settled(stack)) << stack.logs();
  ASSERT_TRUE(stack.switch_to("computed_torque", 0.05).ok);
  stack.run_until(stack.now() + 0.1);
  const double t0 = stack.now();
  const auto r = stack.switch_to("nullspace");
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.message.find("redundant"), std::string::npos) << r.message;
  EXPECT_NE(r.message.find("n = 6"), std::string::npos) << r.message;
  stack.run_until(t0 + 0.3);
  const auto st = stack.supervisor_status();
  EXPECT_EQ(st.active, "computed_torque");
  EXPECT_TRUE(st.commanding);
  EXPECT_LE(held_since(stack, "iiwa14_6dof", t0).max_tip_move, 1e-3);
}

TEST(Refusals, RpyGoalAtPitchSingularityAndGoalOutsideWorkspace) {
  const std::string robot = "iiwa14";
  Stack stack(robot_path(robot), 7922);
  ASSERT_TRUE(enable_settled(stack)) << stack.logs();
  ASSERT_TRUE(stack.switch_to("computed_torque", 0.05).ok);
  stack.run_until(stack.now() + 0.1);
  const double t0 = stack.now();
  const TipTrack tr = tip_track(robot, {stack.states().back()});
  const Eigen::Vector3d p = tr.p[0];
  auto r = stack.goal(setpoint_t::POSE_RPY, {p.x(), p.y(), p.z(), 0.1, M_PI / 2, 0.2}, 1.0);
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.message.find("singularity"), std::string::npos) << r.message;
  r = stack.goal(setpoint_t::POSE_RPY, {p.x(), p.y(), p.z(), 0.1, -M_PI / 2 + 1e-5, 0.2}, 1.0);
  EXPECT_FALSE(r.ok) << "pitch -90 deg (within 1e-5 rad)";
  const Eigen::Quaterniond q(tr.R[0]);
  r = stack.goal(setpoint_t::POSE, {1.5, 0.0, 0.5, q.w(), q.x(), q.y(), q.z()}, 1.0);
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.message.find("outside the workspace"), std::string::npos) << r.message;
  // The same refusals from the other task-space controllers (shared PoseGoal).
  ASSERT_TRUE(stack.switch_to("nullspace", 0.05).ok);
  stack.run_until(stack.now() + 0.1);
  r = stack.goal(setpoint_t::POSE, {0.0, 0.0, 1.6, q.w(), q.x(), q.y(), q.z()}, 1.0);
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.message.find("outside the workspace"), std::string::npos) << r.message;
  stack.run_until(stack.now() + 0.2);
  const auto st = stack.supervisor_status();
  EXPECT_EQ(st.active, "nullspace");
  EXPECT_EQ(st.fallback_reason, "");
  EXPECT_TRUE(st.commanding);
  EXPECT_LE(held_since(stack, robot, t0).max_tip_move, 1e-3) << "the arm held its pose through the refusals";
  // A reachable goal is still taken afterwards: the refusals left the controller usable.
  r = stack.goal(setpoint_t::POSE, {p.x(), p.y() + 0.01, p.z(), q.w(), q.x(), q.y(), q.z()}, 0.3);
  EXPECT_TRUE(r.ok) << r.message;
}

}  // namespace
}  // namespace torquelab::testing
