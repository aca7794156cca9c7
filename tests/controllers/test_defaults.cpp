// Safe by default (issue 12): every shipped plugin on every shipped robot, with the parameters
// it ships with — no `param` call — through the real HAL (lockstep, 1 kHz) and supervisor, on a
// standard goal set: a joint move (joint_pd), a pose step (task-space plugins), a posture move
// (nullspace) and a 10 N press on the table (hybrid_force_position). Asserted on the recorded
// channels: no fallback, the share of cycles whose command step the torque-rate limit cut
// (counted from the commands themselves: a step of exactly the per-cycle bound), and for the
// press the contact force (F/T minus the tool's weight, by the test's own model) in a ±30 % band
// around the goal once the force ramp is over. A combination the plugin refuses (the robot lacks
// what it needs) must be refused with a reason, and is reported as such. And smooth (issue 21): the
// largest joint's torque change per cycle has p99 ≤ 0.2 N·m and exceeds 0.5 N·m in at most 1 % of
// the cycles, the 50 ms after the press's contact began left out. On the simulation's exact q̇;
// the CAN path's figures are LockstepTour's (docs/velocity.md).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "controllers/trajectory.h"
#include "controllers/task_space_rig.h"
#include "torquelab/smoothness.h"

namespace torquelab::testing {
namespace {

struct Case {
  const char* robot;
  const char* plugin;
  int port;
  const char* refused;  // non-null: the switch must be refused with a message containing this
  bool can = false;     // on the CAN backend over the emulated arm (lockstep), not the simulation
};

constexpr double kRateLimitedShareBound = 0.02;  // of the cycles under the plugin
constexpr double kForceBand = 0.30;              // ± share of the 10 N goal, after the ramp
constexpr double kImpactPeakBound = 20.0;        // N, first-impact peak of the default approach
constexpr double kSmoothP99 = 0.2;               // N·m, issue 21's targets for |Δτ| per cycle
constexpr double kSmoothAboveShare = 0.01;       // of the cycles, |Δτ| > 0.5 N·m

/// Share of consecutive command pairs in [t0, t1] whose largest joint step is the rate limit's
/// per-cycle bound (the supervisor scales a larger step down to exactly that).
double rate_limited_share(Stack& stack, double t0, double t1, double step_bound) {
  const auto states = stack.states();
  const auto cmds = stack.commands();
  std::map<int64_t, double> t_of;
  for (const auto& s : states) t_of[s.seq] = s.t;
  int total = 0, cut = 0;
  for (size_t i = 1; i < cmds.size(); ++i) {
    if (cmds[i].state_seq != cmds[i - 1].state_seq + 1) continue;
    auto it = t_of.find(cmds[i].state_seq);
    if (it == t_of.end() || it->second < t0 || it->second > t1) continue;
    double worst = 0;
    for (size_t j = 0; j < cmds[i].tau.size(); ++j)
      worst = std::max(worst, std::abs(cmds[i].tau[j] - cmds[i - 1].tau[j]));
    ++total;
    if (worst >= step_bound * (1 - 1e-9)) ++cut;
  }
  return total ? static_cast<double>(cut) / total : 1.0;
}

/// Issue 21's smoothness figures over [t0, t1] from the commands themselves: per pair of
/// consecutive commands the largest joint's |Δτ|; its p99 and the share above 0.5 N·m. The 50 ms
/// after `impact_t` (a contact began; < 0: none) are left out, as `torquelab summarize` does.
struct Smoothness {
  double p99 = 0, above = 0;
  int cycles = 0;
  double hf_rms = -1;  // N·m, the torque's RMS above 100 Hz (torquelab summarize's meter), < 0: too short
};
Smoothness smoothness(Stack& stack, double t0, double t1, double impact_t) {
  const auto states = stack.states();
  const auto cmds = stack.commands();
  std::map<int64_t, double> t_of;
  for (const auto& s : states) t_of[s.seq] = s.t;
  std::vector<double> steps;
  cli::SmoothnessMeter meter;  // for the spectrum only; the steps are counted here
  meter.on_status("phase", t0, false, 0);
  for (size_t i = 1; i < cmds.size(); ++i) {
    if (cmds[i].state_seq != cmds[i - 1].state_seq + 1) continue;
    auto it = t_of.find(cmds[i].state_seq);
    if (it == t_of.end() || it->second < t0 || it->second > t1) continue;
    if (impact_t >= 0 && it->second >= impact_t && it->second < impact_t + 0.05) continue;
    meter.on_command(cmds[i].state_seq, it->second, cmds[i].tau);
    double worst = 0;
    for (size_t j = 0; j < cmds[i].tau.size(); ++j)
      worst = std::max(worst, std::abs(cmds[i].tau[j] - cmds[i - 1].tau[j]));
    steps.push_back(worst);
  }
  Smoothness r;
  r.hf_rms = meter.phases().at(0).hf_rms;
  r.cycles = static_cast<int>(steps.size());
  if (steps.empty()) return r;
  std::sort(steps.begin(), steps.end());
  r.p99 = steps[static_cast<size_t>(std::ceil(0.99 * steps.size())) - 1];
  r.above =
      static_cast<double>(std::count_if(steps.begin(), steps.end(), [](double v) { return v > 0.5; })) / steps.size();
  return r;
}

struct PressResult {
  double band_min = 1e9, band_max = -1e9, peak = 0, contact_t = -1;
};

/// Normal force (tool on table, N) over the press, from the recorded F/T and joint states.
PressResult press_force(Stack& stack, const std::string& robot, double t_press, double t_end, double ramp) {
  PressResult r;
  for (const auto& [t, f] : normal_forces(stack, robot, t_press)) {
    if (t > t_end) continue;
    if (r.contact_t < 0 && f >= 1.0) r.contact_t = t;  // the plugin's default contact threshold
    if (r.contact_t < 0) continue;
    if (t <= r.contact_t + ramp) r.peak = std::max(r.peak, f);
    if (t > r.contact_t + ramp + 0.2) {  // the quintic ramp to the goal, then 0.2 s
      r.band_min = std::min(r.band_min, f);
      r.band_max = std::max(r.band_max, f);
    }
  }
  return r;
}

class Defaults : public ::testing::TestWithParam<Case> {};

TEST_P(Defaults, StableWithShippedParameters) {
  const Case c = GetParam();
  const std::string robot = c.robot;
  Stack stack(robot_path(robot), c.port, "lockstep", true, {}, c.can);
  ASSERT_TRUE(enable_settled(stack, 0.5)) << stack.logs();
  const RobotDescription desc = robot_description(robot);
  const double step_bound = desc.config.torque_rate_limit * 1e-3;
  const auto sw = stack.switch_to(c.plugin, 0.2);
  if (c.refused) {
    EXPECT_FALSE(sw.ok) << c.plugin << " on " << robot;
    EXPECT_NE(sw.message.find(c.refused), std::string::npos) << sw.message;
    std::printf("DEFAULTS %-12s %-22s n/a: %s\n", c.robot, c.plugin, sw.message.c_str());
    return;
  }
  ASSERT_TRUE(sw.ok) << sw.message;
  const double t0 = stack.now();
  stack.run_until(t0 + 0.4);
  const std::string plugin = c.plugin;
  PressResult press;
  if (plugin == "joint_pd") {
    std::vector<double> q(desc.config.home);
    for (size_t i = 0; i < q.size(); ++i) q[i] += (i % 2 ? -0.2 : 0.2);
    auto r = stack.goal(setpoint_t::JOINT, q, 1.5);
    ASSERT_TRUE(r.ok) << r.message;
    stack.run_until(stack.now() + 2.0);
  } else {
    const TipTrack home = tip_track(robot, {stack.states().back()});
    const Eigen::Quaterniond qt(home.R[0]);
    const bool six = desc.config.task_axes.size() == 6;
    const Eigen::Vector3d p = home.p[0] + Eigen::Vector3d(0.01, -0.01, six ? 0.01 : 0.0);  // a 1.7 (1.4) cm step
    std::vector<double> values = {p.x(), p.y(), p.z(), qt.w(), qt.x(), qt.y(), qt.z()};
    if (!six) {
      values.clear();
      for (int a : desc.config.task_axes) values.push_back(p[a]);
    }
    auto r = stack.goal(setpoint_t::POSE, values, 0.0);
    ASSERT_TRUE(r.ok) << r.message;
    stack.run_until(stack.now() + 1.5);
    if (plugin == "nullspace") {
      std::vector<double> q(desc.config.home);
      q[2] += 0.3;  // the elbow swings about the shoulder–wrist line
      r = stack.goal(setpoint_t::POSTURE, q, 1.5);
      ASSERT_TRUE(r.ok) << r.message;
      stack.run_until(stack.now() + 2.0);
    }
    if (plugin == "hybrid_force_position") {
      const Eigen::Vector3d above(p.x(), p.y(), desc.config.sim.table.height + desc.config.sim.tip_radius + 0.005);
      r = stack.goal(setpoint_t::POSE, {above.x(), above.y(), above.z(), qt.w(), qt.x(), qt.y(), qt.z()}, 1.5);
      ASSERT_TRUE(r.ok) << r.message;
      stack.run_until(stack.now() + 1.8);
      const double t_press = stack.now();
      r = stack.goal(setpoint_t::WRENCH, {0, 0, -10, 0, 0, 0}, 0.0, 1 << 2);
      ASSERT_TRUE(r.ok) << r.message;
      stack.run_until(t_press + 2.0);
      press = press_force(stack, robot, t_press, stack.now(), 0.5);
    }
  }
  const double t1 = stack.now();
  const double share = rate_limited_share(stack, t0, t1, step_bound);
  // from 0.2 s after the switch: its 200 ms blend is the supervisor's, not the plugin's
  const Smoothness sm = smoothness(stack, t0 + 0.2, t1, press.contact_t);
  const auto st = stack.supervisor_status();
  const auto hal = stack.hal_status();
  std::printf(
      "DEFAULTS %-12s %-22s %-3s fallbacks %lld  rate-limited %.2f %% of %.0f cycles (supervisor counter %lld)  "
      "|dtau| p99 %.3f N·m, above 0.5 N·m %.2f %% of %d, >100 Hz %.4f N·m",
      c.robot, c.plugin, c.can ? "can" : "sim", static_cast<long long>(st.fallbacks), 100 * share, (t1 - t0) * 1e3,
      static_cast<long long>(st.rate_limited_cycles), sm.p99, 100 * sm.above, sm.cycles, sm.hf_rms);
  if (press.contact_t >= 0)
    std::printf("  press: force %.2f..%.2f N after the ramp, first-impact peak %.2f N", press.band_min, press.band_max,
                press.peak);
  std::printf("\n");
  EXPECT_EQ(st.fallbacks, 0) << st.fallback_reason;
  EXPECT_EQ(st.fallback_reason, "");
  EXPECT_EQ(st.active, plugin);
  EXPECT_EQ(hal.state, int(hal_status_t::STATE_ENABLED)) << hal.state_reason;
  EXPECT_LT(share, kRateLimitedShareBound);
  ASSERT_GT(sm.cycles, 1000) << "commands under the plugin";
  EXPECT_LE(sm.p99, kSmoothP99) << "p99 of the largest joint's |Δτ| per cycle, N·m";
  EXPECT_LE(sm.above, kSmoothAboveShare) << "share of cycles changing a torque by more than 0.5 N·m";
  if (plugin == "hybrid_force_position") {
    ASSERT_GE(press.contact_t, 0) << "no contact within 2 s of the press";
    EXPECT_GE(press.band_min, 10 * (1 - kForceBand));
    EXPECT_LE(press.band_max, 10 * (1 + kForceBand));
    EXPECT_LE(press.peak, kImpactPeakBound);
  }
}

INSTANTIATE_TEST_SUITE_P(
    EveryPluginEveryRobot, Defaults,
    ::testing::Values(
        Case{"iiwa14", "joint_pd", 7950, nullptr}, Case{"iiwa14", "computed_torque", 7951, nullptr},
        Case{"iiwa14", "nullspace", 7952, nullptr}, Case{"iiwa14", "hybrid_force_position", 7953, nullptr},
        Case{"iiwa14_6dof", "joint_pd", 7954, nullptr}, Case{"iiwa14_6dof", "computed_torque", 7955, nullptr},
        Case{"iiwa14_6dof", "nullspace", 7956, "needs a redundant arm"},
        Case{"iiwa14_6dof", "hybrid_force_position", 7957, nullptr}, Case{"planar2", "joint_pd", 7958, nullptr},
        Case{"planar2", "computed_torque", 7959, nullptr}, Case{"planar2", "nullspace", 7960, "needs a redundant arm"},
        Case{"planar2", "hybrid_force_position", 7961, "needs a wrist F/T sensor"},
        Case{"planar3", "joint_pd", 7966, nullptr}, Case{"planar3", "computed_torque", 7967, nullptr},
        Case{"planar3", "nullspace", 7968, nullptr},
        Case{"planar3", "hybrid_force_position", 7969, "needs a wrist F/T sensor"},
        // The robot with a can.yaml, on the CAN backend over the emulated arm (lockstep): encoder
        // counts, the drives' torque resolution, the F/T board's counts, the supervisor's observer.
        Case{"iiwa14", "joint_pd", 7935, nullptr, true}, Case{"iiwa14", "computed_torque", 7936, nullptr, true},
        Case{"iiwa14", "nullspace", 7937, nullptr, true},
        Case{"iiwa14", "hybrid_force_position", 7938, nullptr, true}),
    [](const auto& info) {
      std::string s = std::string(info.param.robot) + "_" + info.param.plugin;
      if (info.param.can) s += "_can";
      for (char& ch : s)
        if (!std::isalnum(static_cast<unsigned char>(ch))) ch = '_';
      return s;
    });

}  // namespace
}  // namespace torquelab::testing
