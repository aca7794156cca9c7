// The standard goal set every shipped plugin runs on every shipped robot (test_defaults.cpp: the
// shipped parameters on the shipped robots; test_robustness.cpp: the same on a realistic plant and
// on one that differs from the model), and the figures read back from the recorded channels.
#pragma once

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <string>
#include <vector>

#include "controllers/task_space_rig.h"
#include "controllers/trajectory.h"
#include "torquelab/smoothness.h"

namespace torquelab::testing {

struct Case {
  const char* robot;
  const char* plugin;
  int port;
  const char* refused;  // non-null: the switch must be refused with a message containing this
  bool can = false;     // on the CAN backend over the emulated arm (lockstep), not the simulation
  const char* plant = "ideal";  // the simulated arm: ideal, or realistic (torquelab-hal --plant)
  const char* mode = "lockstep";  // the HAL's timing: lockstep, or realtime (bench/smoothness only)
};

constexpr double kRateLimitedShareBound = 0.02;  // of the cycles under the plugin
constexpr double kForceBand = 0.30;              // ± share of the 10 N goal, after the ramp
constexpr double kImpactPeakBound = 20.0;        // N, first-impact peak of the default approach
constexpr double kSmoothP99 = 0.2;               // N·m, issue 21's targets for |Δτ| per cycle
constexpr double kSmoothAboveShare = 0.01;       // of the cycles, |Δτ| > 0.5 N·m

/// Share of consecutive command pairs in [t0, t1] whose largest joint step is the rate limit's
/// per-cycle bound (the supervisor scales a larger step down to exactly that). The 50 ms after
/// `impact_t` (a contact began; < 0: none) are left out, as issue 21's targets leave them out.
inline double rate_limited_share(Stack& stack, double t0, double t1, double step_bound, double impact_t = -1) {
  const auto states = stack.states();
  const auto cmds = stack.commands();
  std::map<int64_t, double> t_of;
  for (const auto& s : states) t_of[s.seq] = s.t;
  int total = 0, cut = 0;
  for (size_t i = 1; i < cmds.size(); ++i) {
    if (cmds[i].state_seq != cmds[i - 1].state_seq + 1) continue;
    auto it = t_of.find(cmds[i].state_seq);
    if (it == t_of.end() || it->second < t0 || it->second > t1) continue;
    if (impact_t >= 0 && it->second >= impact_t && it->second < impact_t + 0.05) continue;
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
inline Smoothness smoothness(Stack& stack, double t0, double t1, double impact_t) {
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
inline PressResult press_force(Stack& stack, const std::string& robot, double t_press, double t_end, double ramp) {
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

/// What one run of the goal set gave.
struct CaseResult {
  bool refused = false;  // the switch was refused (c.refused): nothing else is filled
  std::string message;   // the switch's reply
  double t0 = 0, t1 = 0;
  double rate_limited = 0;  // share of cycles under the plugin
  double rate_limited_after_impact = 0;  // the same without the 50 ms after a contact began
  Smoothness smooth;
  double blend_max = 0;  // N·m, the largest joint's largest |Δτ| per cycle in the switch's 200 ms blend
  PressResult press;  // contact_t < 0: no press (or no contact)
  double press_mean = 0;  // N, mean normal force after the ramp
  double tracking = 0;  // joint_pd: rad, largest joint error at the end; else mm, tip position error at the end
  long long fallbacks = 0, rate_limited_cycles = 0;
  std::string fallback_reason, active;
  int hal_state = -1;
  std::string hal_reason;
  std::string goal_refused;  // non-empty: a goal of the set was refused (its reply); the run stopped there
};

/// Runs `c.plugin` on the robot file `robot` (a shipped robot's name or a robot.yaml path) through
/// the standard goal set: a joint move (joint_pd), a pose step (task-space plugins), then a posture
/// move (nullspace) or a 10 N press on the table (hybrid_force_position). Fatal gtest failures
/// where the stack does not do what is asked (check HasFatalFailure()).
inline void run_case(const Case& c, const std::string& robot, CaseResult& out) {
  Stack stack(robot_path(robot), c.port, c.mode, true, {}, c.can, c.plant);
  ASSERT_TRUE(enable_settled(stack, 0.5)) << stack.logs();
  const RobotDescription desc = robot_description(robot);
  const double step_bound = desc.config.torque_rate_limit * 1e-3;
  const auto sw = stack.switch_to(c.plugin, 0.2);
  out.message = sw.message;
  if (c.refused) {
    EXPECT_FALSE(sw.ok) << c.plugin << " on " << robot;
    EXPECT_NE(sw.message.find(c.refused), std::string::npos) << sw.message;
    out.refused = true;
    return;
  }
  ASSERT_TRUE(sw.ok) << sw.message;
  const double t0 = stack.now();
  // The supervisor's and HAL's view at the end (or when a goal was refused).
  auto status = [&] {
    const auto st = stack.supervisor_status();
    const auto hal = stack.hal_status();
    out.fallbacks = st.fallbacks;
    out.rate_limited_cycles = st.rate_limited_cycles;
    out.fallback_reason = st.fallback_reason;
    out.active = st.active;
    out.hal_state = hal.state;
    out.hal_reason = hal.state_reason;
  };
  auto refused = [&](const std::string& why) {
    out.goal_refused = why;
    out.t0 = t0;
    out.t1 = stack.now();
    status();
  };
  stack.run_until(t0 + 0.4);
  const std::string plugin = c.plugin;
  PressResult press;
  double press_mean = 0, tracking = 0;
  if (plugin == "joint_pd") {
    std::vector<double> q(desc.config.home);
    for (size_t i = 0; i < q.size(); ++i) q[i] += (i % 2 ? -0.2 : 0.2);
    auto r = stack.goal(setpoint_t::JOINT, q, 1.5);
    if (!r.ok) return refused(r.message);
    stack.run_until(stack.now() + 2.0);
    const auto states = stack.states();
    ASSERT_FALSE(states.empty()) << stack.logs();
    const auto& last = states.back();
    for (size_t i = 0; i < q.size(); ++i) tracking = std::max(tracking, std::abs(last.q[i] - q[i]));
  } else {
    ASSERT_FALSE(stack.states().empty()) << stack.logs();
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
    if (!r.ok) return refused(r.message);
    stack.run_until(stack.now() + 1.5);
    Eigen::Vector3d target = p;
    if (plugin == "nullspace") {
      std::vector<double> q(desc.config.home);
      q[2] += 0.3;  // the elbow swings about the shoulder–wrist line
      r = stack.goal(setpoint_t::POSTURE, q, 1.5);
      if (!r.ok) return refused(r.message);
      stack.run_until(stack.now() + 2.0);
    }
    if (plugin == "hybrid_force_position") {
      const Eigen::Vector3d above(p.x(), p.y(), desc.config.sim.table.height + desc.config.sim.tip_radius + 0.005);
      r = stack.goal(setpoint_t::POSE, {above.x(), above.y(), above.z(), qt.w(), qt.x(), qt.y(), qt.z()}, 1.5);
      if (!r.ok) return refused(r.message);
      stack.run_until(stack.now() + 1.8);
      const double t_press = stack.now();
      r = stack.goal(setpoint_t::WRENCH, {0, 0, -10, 0, 0, 0}, 0.0, 1 << 2);
      if (!r.ok) return refused(r.message);
      stack.run_until(t_press + 2.0);
      press = press_force(stack, robot, t_press, stack.now(), 0.5);
      int n = 0;
      for (const auto& [t, f] : normal_forces(stack, robot, t_press))
        if (press.contact_t >= 0 && t > press.contact_t + 0.7) press_mean += f, ++n;
      if (n) press_mean /= n;
      target = above;
    }
    // The tip's distance from its goal at the end (for the press: in x and y only, z is force-controlled).
    const TipTrack end = tip_track(robot, {stack.states().back()});
    Eigen::Vector3d e = end.p[0] - target;
    if (plugin == "hybrid_force_position") e.z() = 0;
    if (!six)
      for (int a = 0; a < 3; ++a)
        if (std::find(desc.config.task_axes.begin(), desc.config.task_axes.end(), a) == desc.config.task_axes.end())
          e[a] = 0;
    tracking = 1e3 * e.norm();
  }
  out.t0 = t0;
  out.t1 = stack.now();
  out.rate_limited = rate_limited_share(stack, t0, out.t1, step_bound);
  out.rate_limited_after_impact = rate_limited_share(stack, t0, out.t1, step_bound, press.contact_t);
  // from 0.2 s after the switch: its 200 ms blend is the supervisor's, not the plugin's
  out.smooth = smoothness(stack, t0 + 0.2, out.t1, press.contact_t);
  out.blend_max = max_command_step(stack, t0 - 0.01, t0 + 0.2);
  out.press = press;
  out.press_mean = press_mean;
  out.tracking = tracking;
  status();
}

}  // namespace torquelab::testing
