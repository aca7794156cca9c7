// The contact-force reflex end to end (issue 12): a pose goal below the table surface under
// computed_torque with its shipped parameters, through the real HAL (lockstep) and supervisor.
// The contact wrench is computed here from the recorded F/T and joint states with the test's
// own model (sensor orientation by frame pose, tool weight from the URDF), per axis in the
// sensor frame as robot.yaml's ft_limits are stated. Expected: the supervisor's reflex trips
// (hold, the reason names axis, value and limit), the wrench never reaches the HAL's own limit
// (the HAL stays enabled), no non-finite torque is commanded, and recovery needs enable.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "controllers/controller.h"
#include "controllers/task_space_rig.h"

namespace torquelab::testing {
namespace {

/// Contact wrench at the sensor (sensor frame, about its origin), environment on tool.
class SensorContact {
 public:
  explicit SensorContact(const std::string& robot) : desc_(robot_description(robot)), model_(desc_) {
    const RobotConfig& c = desc_.config;
    tool_ = desc_.find_link(c.tool_frame);
    g_ = Eigen::Vector3d(c.gravity[0], c.gravity[1], c.gravity[2]);
  }
  Vector6 operator()(const std::vector<double>& qv, const WrenchSample& w) {
    const Eigen::Map<const Eigen::VectorXd> q(qv.data(), static_cast<int>(qv.size()));
    const Eigen::Isometry3d X_s = model_.frame_pose(q, desc_.config.sensor_frame);
    const Eigen::Isometry3d X_t = model_.frame_pose(q, desc_.config.tool_frame);
    const Eigen::Vector3d com_s = X_s.inverse() * (X_t * Eigen::Vector3d(tool_->com[0], tool_->com[1], tool_->com[2]));
    const Eigen::Vector3d weight_s = X_s.linear().transpose() * (tool_->mass * g_);
    Vector6 c;
    c << Eigen::Vector3d(w.f[0], w.f[1], w.f[2]) - weight_s,
        Eigen::Vector3d(w.m[0], w.m[1], w.m[2]) - com_s.cross(weight_s);
    return c;
  }

 private:
  RobotDescription desc_;
  Model model_;
  const LinkSpec* tool_ = nullptr;
  Eigen::Vector3d g_;
};

TEST(Reflex, PoseGoalBelowTheTableTripsTheSupervisorReflexBeforeTheHalLimit) {
  const std::string robot = "iiwa14";
  const RobotDescription desc = robot_description(robot);
  const FtLimits& L = desc.config.ft_limits;
  ASSERT_TRUE(L.enabled);
  Stack stack(robot_path(robot), 7970);
  ASSERT_TRUE(enable_settled(stack, 0.5)) << stack.logs();
  ASSERT_TRUE(stack.switch_to("computed_torque", 0.2).ok);
  stack.run_until(stack.now() + 0.3);
  const TipTrack home = tip_track(robot, {stack.states().back()});
  const Eigen::Quaterniond q(home.R[0]);
  const double surface = desc.config.sim.table.height + desc.config.sim.tip_radius;
  // 1 cm above the table, then a goal 10 cm into it over 3 s: contact at ≈ 7 mm/s, then the
  // controller's push grows as its reference sinks (Λ K e: about 8 kg · 100 1/s² · e).
  auto r =
      stack.goal(setpoint_t::POSE, {home.p[0].x(), home.p[0].y(), surface + 0.01, q.w(), q.x(), q.y(), q.z()}, 1.0);
  ASSERT_TRUE(r.ok) << r.message;
  stack.run_until(stack.now() + 1.3);
  const double t_goal = stack.now();
  r = stack.goal(setpoint_t::POSE, {home.p[0].x(), home.p[0].y(), surface - 0.10, q.w(), q.x(), q.y(), q.z()}, 3.0);
  ASSERT_TRUE(r.ok) << r.message;
  stack.run_until(t_goal + 3.5);

  const auto st = stack.supervisor_status();
  const auto hal = stack.hal_status();
  EXPECT_EQ(st.active, "hold");
  EXPECT_NE(st.fallback_reason.find("contact-force reflex: "), std::string::npos) << st.fallback_reason;
  EXPECT_NE(st.fallback_reason.find("robot.yaml ft_limits"), std::string::npos) << st.fallback_reason;
  EXPECT_EQ(hal.state, int(hal_status_t::STATE_ENABLED))
      << "the HAL's own reflex should not have been needed: " << hal.state_reason;
  EXPECT_EQ(hal.contact_trips, 0);

  // Independently: the largest contact component per axis, and the first sample over a limit.
  const auto states = stack.states();
  std::map<int64_t, const StateSample*> by_seq;
  for (const auto& s : states) by_seq[s.seq] = &s;
  SensorContact contact(robot);
  Vector6 peak = Vector6::Zero();
  double t_over = -1, t_last = 0;
  for (const auto& w : stack.wrenches()) {
    auto it = by_seq.find(w.seq);
    if (it == by_seq.end() || w.t < t_goal) continue;
    const Vector6 c = contact(it->second->q, w);
    peak = peak.cwiseMax(c.cwiseAbs());
    for (int i = 0; i < 6 && t_over < 0; ++i)
      if (std::abs(c[i]) > (i < 3 ? L.force[i] : L.torque[i - 3])) t_over = w.t;
    t_last = w.t;
  }
  std::printf(
      "REFLEX collision: first over the supervisor limit %.3f s after the goal; peak |contact| at the sensor "
      "fx %.1f fy %.1f fz %.1f N, tx %.2f ty %.2f tz %.2f N*m (supervisor limits %.0f/%.0f/%.0f N, "
      "%.0f/%.0f/%.0f N*m; HAL %.0f/%.0f/%.0f N, %.0f/%.0f/%.0f N*m)\n",
      t_over - t_goal, peak[0], peak[1], peak[2], peak[3], peak[4], peak[5], L.force[0], L.force[1], L.force[2],
      L.torque[0], L.torque[1], L.torque[2], L.hal_force[0], L.hal_force[1], L.hal_force[2], L.hal_torque[0],
      L.hal_torque[1], L.hal_torque[2]);
  ASSERT_GT(t_over, 0) << "the collision never exceeded the supervisor's limit: the test does not test the reflex";
  EXPECT_GT(t_last, t_over + 0.5);
  for (int i = 0; i < 3; ++i) {
    EXPECT_LT(peak[i], L.hal_force[i]) << "axis " << i;
    EXPECT_LT(peak[3 + i], L.hal_torque[i]) << "axis " << 3 + i;
  }
  for (const auto& c : stack.commands())
    for (double t : c.tau) ASSERT_TRUE(std::isfinite(t));

  // Recovery is explicit: a switch is refused until enable.
  const auto refused = stack.switch_to("computed_torque", 0.2);
  EXPECT_FALSE(refused.ok);
  EXPECT_NE(refused.message.find("enable"), std::string::npos) << refused.message;
  ASSERT_TRUE(stack.enable().ok);
  const auto again = stack.switch_to("computed_torque", 0.2);
  EXPECT_TRUE(again.ok) << again.message;
  stack.run_until(stack.now() + 0.5);
  EXPECT_EQ(stack.supervisor_status().active, "computed_torque") << stack.supervisor_status().fallback_reason;
}

}  // namespace
}  // namespace torquelab::testing
