// The closed-loop claims of docs/architecture.md §1 for the task-space plugins, in the lockstep simulation,
// through the real torquelab-hal and torquelab-supervisor. Expectations are independent of the
// controllers: the closed-form solution of ë + D ė + K e = 0, the goal force, the tip pose
// recomputed from the recorded joint states with the model.
#include <gtest/gtest.h>

#include <cmath>

#include "controllers/task_space_rig.h"

namespace torquelab::testing {
namespace {

struct StepResult {
  double rms_dev, max_other;
  double max_rot = 0;        // position steps: largest orientation error (rad)
  int64_t rate_limited = 0;  // supervisor cycles whose torque step the rate limiter scaled down
  double max_step = 0;       // N·m, largest per-cycle command change over the response
};

struct Gains {
  double k = 100, d = 20;  // k_pos/k_rot, d_pos/d_rot (the plugin's defaults)
};

// A step of the pose goal along `axis` (0..2 position, 3..5 orientation about `rot_axis`) by
// `step`; the task error along the step direction is compared with the closed form.
StepResult step_response(const std::string& robot, int port, bool rotation, const Eigen::Vector3d& dir, double step,
                         const std::string& plot_name, Gains g = {}) {
  Stack stack(robot_path(robot), port);
  EXPECT_TRUE(enable_settled(stack)) << stack.logs();
  for (const char* k : {"k_pos", "k_rot"}) EXPECT_TRUE(stack.param("computed_torque", k, g.k).ok);
  for (const char* d : {"d_pos", "d_rot"}) EXPECT_TRUE(stack.param("computed_torque", d, g.d).ok);
  auto r = stack.switch_to("computed_torque");
  EXPECT_TRUE(r.ok) << r.message;
  stack.run_until(stack.now() + 0.5);
  // Goal: the current tip pose, stepped.
  TipTrack now = tip_track(robot, {stack.states().back()});
  Eigen::Vector3d p = now.p[0];
  Eigen::Matrix3d R = now.R[0];
  if (rotation)
    R = Eigen::AngleAxisd(step, dir.normalized()).toRotationMatrix() * R;
  else
    p += step * dir.normalized();
  const Eigen::Quaterniond q(R);
  const double t_goal = stack.now();
  r = stack.goal(setpoint_t::POSE, {p.x(), p.y(), p.z(), q.w(), q.x(), q.y(), q.z()}, 0.0);
  EXPECT_TRUE(r.ok) << r.message;
  const int64_t cut_before = stack.supervisor_status().rate_limited_cycles;
  stack.run_until(t_goal + 1.5);
  const double t0 = effect_time(stack, t_goal - 0.01, 0.05);
  EXPECT_EQ(stack.supervisor_status().fallback_reason, "") << "the run fell back to hold";
  EXPECT_EQ(stack.hal_status().watchdog_trips, 0) << "the HAL held a step for want of a command";
  const auto states = stack.states();
  const TipTrack tr = tip_track(robot, states);
  const double K = g.k, D = g.d;
  double sq = 0, max_other = 0, max_rot = 0;
  int count = 0;
  std::vector<double> ts, meas, ref;
  std::vector<std::vector<double>> axes(6);
  const Eigen::Vector3d u = dir.normalized();
  for (size_t i = 0; i < tr.t.size(); ++i) {
    const double t = tr.t[i] - t0;
    if (t < 0 || t > 1.2) continue;
    Vector6 e;
    e.head<3>() = p - tr.p[i];
    const Eigen::AngleAxisd aa(R * tr.R[i].transpose());
    e.tail<3>() = aa.angle() * aa.axis();
    const Eigen::Vector3d along = rotation ? Eigen::Vector3d(e.tail<3>()) : Eigen::Vector3d(e.head<3>());
    const Eigen::Vector3d other = rotation ? Eigen::Vector3d(e.head<3>()) : Eigen::Vector3d(e.tail<3>());
    const double a = along.dot(u);
    const double cf = closed_form(K, D, step, t);
    sq += (a - cf) * (a - cf);
    ++count;
    max_other = std::max({max_other, (along - a * u).norm(), other.norm()});
    if (!rotation) max_rot = std::max(max_rot, other.norm());
    ts.push_back(t);
    for (int k = 0; k < 6; ++k) axes[k].push_back(e[k]);
    meas.push_back(a);
    ref.push_back(cf);
  }
  plot(plot_name, robot + ": task error after a " + std::to_string(step) + (rotation ? " rad" : " m") + " step",
       rotation ? "error (rad)" : "error (m)", {"t (s)", "measured", "closed form"}, {ts, meas, ref});
  plot(plot_name + "_axes", robot + ": all six task error components", "m | rad",
       {"t (s)", "x", "y", "z", "rx", "ry", "rz"}, {ts, axes[0], axes[1], axes[2], axes[3], axes[4], axes[5]});
  StepResult res{std::sqrt(sq / std::max(count, 1)), max_other, max_rot};
  res.max_step = max_command_step(stack, t_goal, t_goal + 1.2);
  stack.run_until(stack.now() + 0.2);  // a status after the window (published at a wall-clock rate)
  res.rate_limited = stack.supervisor_status().rate_limited_cycles - cut_before;
  return res;
}

TEST(ComputedTorque, PositionStepFollowsClosedFormOnSixJointArm) {
  const StepResult r = step_response("iiwa14_6dof", 7901, false, Eigen::Vector3d::UnitX(), 0.05, "ct_step_x_6dof");
  // Measured 0.64 % (2026-12-17; the step's first ~20 ms are slowed to the torque-rate limit),
  // bound 1 %: the 5 % once seen here had two causes, neither in the HAL or the supervisor's
  // timing: the step started while the arm still swung from the enable sag (now
  // enable_settled), and the viscous-friction compensation b q̇ ignored that q̇ changes during
  // the 1 ms hold (now b (q̇ + ½ dt q̈), controllers/friction.h add_viscous_friction). Either back
  // would fail here.
  EXPECT_LE(r.rms_dev, 0.01 * 0.05) << "RMS deviation from the closed form";
  EXPECT_LE(r.max_other, 0.01 * 0.05) << "other task axes (issue 5: < 1 % of the step)";
  std::printf("6dof x step: RMS deviation %.3f %% of the step, other axes max %.3f %%\n", 100 * r.rms_dev / 0.05,
              100 * r.max_other / 0.05);
}

TEST(ComputedTorque, PositionStepFollowsClosedFormOnRedundantArm) {
  // 7 joints: the task is 6-D, the self-motion is damped in the null space (null_damping).
  const StepResult r = step_response("iiwa14", 7902, false, Eigen::Vector3d::UnitX(), 0.05, "ct_step_x_iiwa14");
  std::printf("iiwa14 x step: RMS deviation %.3f %% of the step, other axes max %.3f %%\n", 100 * r.rms_dev / 0.05,
              100 * r.max_other / 0.05);
  EXPECT_LE(r.rms_dev, 0.01 * 0.05) << "RMS deviation from the closed form (measured 0.64 %)";
  EXPECT_LE(r.max_other, 0.01 * 0.05) << "other task axes (issue 5: < 1 % of the step)";
}

TEST(ComputedTorque, OrientationStepAboutTiltedAxisFollowsClosedForm) {
  const Eigen::Vector3d axis = Eigen::Vector3d(0.4, -0.5, 0.77).normalized();
  const StepResult r = step_response("iiwa14", 7903, true, axis, 0.3, "ct_step_rot_iiwa14");
  std::printf("iiwa14 0.3 rad step: RMS deviation %.3f %% of the step, other axes max %.3f %% (m or rad per rad)\n",
              100 * r.rms_dev / 0.3, 100 * r.max_other / 0.3);
  EXPECT_LE(r.rms_dev, 0.015 * 0.3) << "RMS deviation from the closed form (measured 0.50 %)";
  // Other axes: orientation error off the step axis (rad) and the position error (m), each
  // against 1 % of the 0.3 rad step. Measured 0.07 % (0.36 % before the task acceleration
  // was rate-shaped, RateShaper; 2.3 % before the viscous-friction compensation got its
  // half-period lead, controllers/friction.h add_viscous_friction).
  EXPECT_LE(r.max_other, 0.01 * 0.3) << "other task axes (issue 5: < 1 % of the step)";
}

TEST(ComputedTorque, OrientationStepAboutTiltedAxisOnSixJointArm) {
  const Eigen::Vector3d axis = Eigen::Vector3d(0.4, -0.5, 0.77).normalized();
  const StepResult r = step_response("iiwa14_6dof", 7904, true, axis, 0.3, "ct_step_rot_6dof");
  std::printf("6dof 0.3 rad step: RMS deviation %.3f %% of the step, other axes max %.3f %%\n", 100 * r.rms_dev / 0.3,
              100 * r.max_other / 0.3);
  EXPECT_LE(r.rms_dev, 0.015 * 0.3) << "RMS deviation from the closed form (measured 0.73 %)";
  EXPECT_LE(r.max_other, 0.01 * 0.3) << "other task axes (issue 5: < 1 % of the step)";
}

// A position step with underdamped gains (k 400, d 8: ζ = 0.2) whose torque change reaches the
// torque-rate limit (1 N·m per cycle). The supervisor's limiter scales the joint torque change
// as a whole; while it binds it keeps a share of the previous configuration's torque (its Jᵀ F,
// g(q), μ), which acts where it was not computed for and turns the tool. Measured 2026-12-17,
// iiwa14, 20 mm x step: 0.138 mrad/cm of orientation error over 15 limited cycles, against
// 0.0094 mrad/cm with the rate limit off (robot.yaml torque_rate_limit 1e6). computed_torque now
// slows its task acceleration instead (controllers/rate_shaper.h RateShaper): at the limit, no cycle left for
// the supervisor to cut, and 0.009 mrad/cm. (40 mm reaches joint 4's velocity limit: the HAL holds.)
TEST(ComputedTorque, UnderdampedStepThroughTheRateLimitStaysDecoupledPerCm) {
  const Gains under{400, 8};
  int port = 7905;
  for (double step : {0.005, 0.02}) {
    const StepResult r = step_response("iiwa14", port++, false, Eigen::Vector3d::UnitX(), step,
                                       "ct_step_under_" + std::to_string(int(step * 1000)) + "mm", under);
    const double per_cm = r.max_rot / (step * 100);
    std::printf(
        "iiwa14 %.0f mm x step, k 400, d 8: RMS deviation %.3f %% of the step, orientation max %.4f mrad "
        "(%.4f mrad/cm), largest torque step %.3f N·m, supervisor-limited cycles %lld\n",
        step * 1e3, 100 * r.rms_dev / step, r.max_rot * 1e3, per_cm * 1e3, r.max_step,
        static_cast<long long>(r.rate_limited));
    if (step >= 0.02) {
      EXPECT_GE(r.max_step, 0.9) << "the " << step << " m step must reach the rate limit";
    }
    EXPECT_EQ(r.rate_limited, 0) << "the supervisor's limiter had to cut (the plugin's shaping did not hold)";
    EXPECT_LE(r.rms_dev, (step >= 0.02 ? 0.05 : 0.015) * step) << step << " m (measured 3.6 %, 0.73 %)";
    EXPECT_LE(per_cm, 0.02e-3) << "rad of orientation error per cm of a " << step << " m step";
  }
}

}  // namespace
}  // namespace torquelab::testing
