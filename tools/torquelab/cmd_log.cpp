// `torquelab summarize LOG`: what an lcm-logger recording of a run shows, phase by phase
// (a phase = a span with one active controller, from <P>_SUPERVISOR_STATUS), and plots.
//
//   torquelab summarize runs/demo.lcmlog --robot robots/iiwa14/robot.yaml [--prefix ARM] [--plots DIR]
//
// Per phase: duration, tip travel, distance of the tip at the phase's end from the last pose goal
// given in it (<P>_SETPOINT), largest per-cycle torque change of the commands (and the
// largest in the 50 ms after the phase began: the switch), mean contact force along base z
// while in contact (the F/T reading minus the tool weight, rotated into the base frame).
// Then, after a blank line, the torque smoothness per phase (torquelab/smoothness.h): p99 of the
// per-cycle |Δτ| of the commands, the share of cycles above 0.5 N·m, the share the supervisor's
// rate limiter cut, the largest step during a cross-fade, the torque's RMS above 100 Hz, and the
// 50 ms after a contact began (left out of the other columns).
#include <lcm/lcm-cpp.hpp>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>

#include "lcmtypes/channels.h"
#include "robots/description/install_paths.h"
#include "model/model.h"
#include "model/tool_load.h"
#include "torquelab/args.h"
#include "torquelab/joint_command_t.hpp"
#include "torquelab/joint_state_t.hpp"
#include "torquelab/setpoint_t.hpp"
#include "torquelab/smoothness.h"
#include "torquelab/summary.h"
#include "torquelab/supervisor_status_t.hpp"
#include "torquelab/wrench_t.hpp"

namespace torquelab::cli {

RunSummary summarize_recording(const std::string& file, const RobotDescription& robot, const std::string& prefix) {
  using Sample = RunSummary::Sample;
  Model model(robot);
  ModelData d = model.make_data();
  const int n = robot.config.num_joints();
  const bool sensor = robot.config.has_ft_sensor();
  const ToolLoad tool = ToolLoad::from_robot(robot);  // zero without a sensor
  const Eigen::Matrix3d& R_tip_sensor = tool.R_tip_sensor;

  lcm::LogFile log(file, "r");
  if (!log.good()) throw UsageError{"cannot read LCM log '" + file + "'"};
  RunSummary out;
  out.file = file;
  out.robot_name = robot.config.name;
  out.prefix = prefix;
  out.has_sensor = sensor;
  std::vector<Sample>& samples = out.samples;
  std::vector<PhaseFigures>& phases = out.phases;
  std::map<int64_t, double> time_of_seq;
  std::vector<std::pair<double, std::vector<double>>> commands;
  std::string active;
  SmoothnessMeter smooth;
  int64_t prev_cmd_seq = -1;  // the state the previous command answered
  double now = 0;
  while (const lcm::LogEvent* ev = log.readNextEvent()) {
    if (ev->channel == channels::joint_state(prefix)) {
      auto m = channels::decode<joint_state_t>(ev->data, ev->datalen);
      if (!m || m->num_joints != n) {
        ++out.malformed;
        continue;
      }
      now = m->utime * 1e-6;
      // The cycle period from the first two consecutive states: the rate limit's step per cycle.
      if (out.rate_step == 0 && time_of_seq.count(m->seq - 1))
        out.rate_step = robot.config.torque_rate_limit * (now - time_of_seq[m->seq - 1]);
      time_of_seq[m->seq] = now;
      model.compute_kinematics(Eigen::Map<const Eigen::VectorXd>(m->position.data(), n), VectorN::Zero(n), d);
      samples.push_back({now, d.tip_position, d.tip_rotation * R_tip_sensor, m->torque_applied});
      if (!phases.empty()) {
        PhaseFigures& p = phases.back();
        if (samples.size() > 1) p.travel += (samples.back().tip - samples[samples.size() - 2].tip).norm();
        p.t1 = now;
        p.tip_end = d.tip_position;
      }
    } else if (ev->channel == channels::joint_command(prefix)) {
      auto m = channels::decode<joint_command_t>(ev->data, ev->datalen);
      if (!m) {
        ++out.malformed;
        continue;
      }
      auto it = time_of_seq.find(m->state_seq);
      commands.push_back({it == time_of_seq.end() ? now : it->second, m->torque});
      smooth.on_command(m->state_seq, commands.back().first, m->torque);
      // A step between two commands with a hole in the recording between them (states the logger
      // lost, not states the supervisor left unanswered) is no step the arm saw: not counted.
      bool lost = it == time_of_seq.end() || prev_cmd_seq < 0 || m->state_seq - prev_cmd_seq > 1000;
      for (int64_t q = prev_cmd_seq + 1; !lost && q < m->state_seq; ++q) lost = !time_of_seq.count(q);
      prev_cmd_seq = m->state_seq;
      if (commands.size() > 1 && !phases.empty() && !lost) {
        const auto& a = commands[commands.size() - 2].second;
        double step = 0;
        for (size_t j = 0; j < a.size() && j < m->torque.size(); ++j)
          step = std::max(step, std::abs(m->torque[j] - a[j]));
        PhaseFigures& p = phases.back();
        p.max_step = std::max(p.max_step, step);
        if (commands.back().first - p.t0 < 0.05) p.switch_step = std::max(p.switch_step, step);
      }
    } else if (ev->channel == channels::ft(prefix) && sensor && !samples.empty()) {
      auto m = channels::decode<wrench_t>(ev->data, ev->datalen);
      if (!m) {
        ++out.malformed;
        continue;
      }
      const Eigen::Matrix3d& R = samples.back().R_sensor;
      Vector6 reading;
      reading << m->force[0], m->force[1], m->force[2], m->torque[0], m->torque[1], m->torque[2];
      // Environment on tool = reading − tool weight; the tool pushes on the environment with −that.
      const double fz = -(R * tool.contact_at_sensor(reading, R).head<3>()).z();
      out.contact.push_back({now, fz});
      smooth.on_contact_force(now, -fz);
      if (!phases.empty()) {
        PhaseFigures& p = phases.back();
        p.force_min = std::min(p.force_min, fz);
        p.force_max = std::max(p.force_max, fz);
        if (fz < -1.0) {  // pressing on the table (more than 1 N): the in-contact mean
          p.force_sum += fz;
          ++p.force_n;
        }
      }
    } else if (ev->channel == channels::setpoint(prefix)) {
      auto m = channels::decode<setpoint_t>(ev->data, ev->datalen);
      if (!m) {
        ++out.malformed;
        continue;
      }
      const std::vector<int>& axes = robot.config.task_axes;
      if ((m->kind == setpoint_t::POSE || m->kind == setpoint_t::POSE_RPY) && m->num_values >= 3 && !phases.empty() &&
          axes.size() == 6) {
        phases.back().has_goal = true;
        phases.back().goal = Eigen::Vector3d(m->values[0], m->values[1], m->values[2]);
      } else if (m->kind == setpoint_t::POSE && axes.size() < 6 && m->num_values == static_cast<int>(axes.size()) &&
                 !phases.empty()) {  // a position-only task space: the values of the declared axes
        PhaseFigures& ph = phases.back();
        ph.has_goal = true;
        ph.goal_axes.setZero();
        for (size_t i = 0; i < axes.size(); ++i)
          if (axes[i] < 3) ph.goal[axes[i]] = m->values[i], ph.goal_axes[axes[i]] = 1;
      } else if (m->kind == setpoint_t::WRENCH && (m->force_mask & 4) && m->num_values == 6 && !phases.empty()) {
        phases.back().has_force_goal = true;  // z force-controlled: the force the tool applies along z
        phases.back().force_goal = m->values[2];
      }
    } else if (ev->channel == channels::supervisor_status(prefix)) {
      auto m = channels::decode<supervisor_status_t>(ev->data, ev->datalen);
      if (!m) {
        ++out.malformed;
        continue;
      }
      // A phase begins when the switch to it begins (cross-fade under way).
      const std::string a = !m->commanding            ? std::string("(not commanding)")
                            : !m->blending_to.empty() ? m->blending_to
                                                      : m->active;
      smooth.on_status(a, now, !m->blending_to.empty(), m->rate_limited_cycles);
      if (a != active) {
        active = a;
        PhaseFigures p;
        p.controller = a;
        p.t0 = p.t1 = now;
        phases.push_back(p);
      }
    }
  }
  if (samples.empty()) throw UsageError{"no " + channels::joint_state(prefix) + " messages in '" + file + "'"};
  out.commands = commands.size();
  out.command_torques = std::move(commands);
  if (!time_of_seq.empty())  // states the HAL published that the recording does not hold
    out.states_lost =
        (time_of_seq.rbegin()->first - time_of_seq.begin()->first + 1) - static_cast<int64_t>(time_of_seq.size());
  smooth.set_rate_step(out.rate_step);
  out.smoothness = smooth.phases();
  return out;
}

nlohmann::ordered_json summary_json(const RunSummary& s) {
  using J = nlohmann::ordered_json;
  J j;
  j["file"] = s.file;
  j["robot"] = s.robot_name;
  j["duration_s"] = s.duration();
  j["states"] = s.samples.size();
  j["commands"] = s.commands;
  j["states_lost"] = s.states_lost;
  j["malformed"] = s.malformed;
  j["rate_step_Nm"] = s.rate_step;
  J phases = J::array();
  for (size_t i = 0; i < s.phases.size(); ++i) {
    const PhaseFigures& p = s.phases[i];
    J q;
    q["controller"] = p.controller;
    q["start_s"] = p.t0 - s.samples.front().t;
    q["duration_s"] = p.t1 - p.t0;
    q["travel_m"] = p.travel;
    q["goal_error_mm"] = p.has_goal ? J(1e3 * p.goal_error()) : J();
    q["max_dtau_Nm"] = p.max_step;
    q["switch_dtau_Nm"] = p.switch_step;
    const bool touched = s.has_sensor && p.force_max >= p.force_min;
    q["fz_mean_N"] = p.force_n ? J(p.force_mean()) : J();
    q["fz_min_N"] = touched ? J(p.force_min) : J();
    q["fz_max_N"] = touched ? J(p.force_max) : J();
    q["force_error_N"] = p.force_n && p.has_force_goal ? J(p.force_mean() - p.force_goal) : J();
    // The smoothness meter opens its phases on the same status changes: the same spans, in order.
    if (i < s.smoothness.size() && s.smoothness[i].controller == p.controller) {
      const SmoothnessPhase& m = s.smoothness[i];
      q["cycles"] = m.cycles;
      q["p99_dtau_Nm"] = m.p99;
      q["above_share"] = m.above_share();
      q["max_smooth_dtau_Nm"] = m.max;
      q["rate_limited_share"] = m.limited_share();
      q["sup_cut"] = m.cut;
      q["blend_max_Nm"] = m.blend_max >= 0 ? J(m.blend_max) : J();
      q["impact_cycles"] = m.impact_cycles;
      q["impact_max_Nm"] = m.impact_max;
      q["hf_rms_Nm"] = m.hf_rms >= 0 ? J(m.hf_rms) : J();
    }
    phases.push_back(q);
  }
  j["phases"] = phases;
  return j;
}

int cmd_summarize(const Args& args) {
  const Options opt("summarize", args);
  if (opt.positional().size() != 1) throw UsageError{"expected one LOG file"};
  const std::string file = opt.positional()[0];
  const std::string prefix = opt.get("prefix").value_or("ARM");
  const RobotDescription robot = load_robot(opt.require("robot"));
  const int n = robot.config.num_joints();
  const bool sensor = robot.config.has_ft_sensor();
  const RunSummary sum = summarize_recording(file, robot, prefix);
  using Sample = RunSummary::Sample;
  const std::vector<Sample>& samples = sum.samples;
  const auto& contact = sum.contact;
  const auto& commands = sum.command_torques;

  std::printf("%s: %.1f s of %s, %zu states, %zu commands%s\n", file.c_str(), sum.duration(), robot.config.name.c_str(),
              samples.size(), sum.commands,
              sum.malformed ? (", " + std::to_string(sum.malformed) + " malformed messages skipped").c_str() : "");
  std::printf("%-24s %8s %8s %10s %12s %12s %12s %s\n", "phase (active)", "start s", "dur s", "tip travel",
              "goal error", "max dtau/cyc", "at switch", sensor ? "fz on table: mean in contact [min, max] N" : "");
  for (const PhaseFigures& p : sum.phases) {
    char goal_error[32] = "      --";
    if (p.has_goal) std::snprintf(goal_error, sizeof goal_error, "%8.2fmm", 1e3 * p.goal_error());
    std::printf("%-24s %8.2f %8.2f %9.3fm %12s %10.3fNm %10.3fNm", p.controller.c_str(), p.t0 - samples.front().t,
                p.t1 - p.t0, p.travel, goal_error, p.max_step, p.switch_step);
    if (sensor && p.force_max >= p.force_min)
      std::printf("  %s [%.2f, %.2f]", p.force_n ? std::to_string(p.force_mean()).substr(0, 6).c_str() : "  --  ",
                  p.force_min, p.force_max);
    std::printf("\n");
  }
  std::printf(
      "\ntorque smoothness: |dtau| = the largest joint's change of commanded torque per cycle; the 50 ms\n"
      "after a contact began are left out and shown apart (rate limit %.3f N·m per cycle); >100Hz: the\n"
      "RMS of the torque above 100 Hz, of the joint with the most (-- : shorter than 256 cycles)\n",
      sum.rate_step);
  std::printf("%-24s %8s %9s %9s %9s %10s %8s %10s %9s %s\n", "phase (active)", "cycles", "p99 Nm", ">0.5Nm %",
              "max Nm", "rate-lim %", "sup cut", "blend max", ">100Hz Nm", "impact: cycles, max Nm");
  for (const SmoothnessPhase& p : sum.smoothness) {
    char blend[16] = "        --", hf[16] = "       --";
    if (p.blend_max >= 0) std::snprintf(blend, sizeof blend, "%10.3f", p.blend_max);
    if (p.hf_rms >= 0) std::snprintf(hf, sizeof hf, "%9.4f", p.hf_rms);
    std::printf("%-24s %8lld %9.3f %9.2f %9.3f %10.2f %8lld %10s %9s", p.controller.c_str(),
                static_cast<long long>(p.cycles), p.p99, 100 * p.above_share(), p.max, 100 * p.limited_share(),
                static_cast<long long>(p.cut), blend, hf);
    if (p.impact_cycles) std::printf("  %lld, %.3f", static_cast<long long>(p.impact_cycles), p.impact_max);
    std::printf("\n");
  }

  if (auto json = opt.get("json")) {
    std::ofstream f(*json);
    f << summary_json(sum).dump(2) << "\n";
    if (!f) throw UsageError{"--json: cannot write '" + *json + "'"};
  }
  if (auto dir = opt.get("plots")) {
    std::filesystem::create_directories(*dir);
    const std::string stem = std::filesystem::path(file).stem().string();
    const std::string script = install::shipped_file("tools/plot_csv.py").string();
    auto render = [&](const std::string& name, const std::string& title, const std::string& ylabel) {
      const std::string cmd = "/usr/bin/python3 '" + script + "' '" + *dir + "/" + name + ".csv' --title '" + title +
                              "' --ylabel '" + ylabel + "' > /dev/null";
      if (std::system(cmd.c_str()) != 0)
        std::fprintf(stderr, "torquelab summarize: plotting %s failed\n", name.c_str());
      else
        std::printf("plot: %s/%s.png\n", dir->c_str(), name.c_str());
    };
    {
      std::ofstream f(*dir + "/" + stem + "_tip.csv");
      f << "t (s),x,y,z\n";
      for (const Sample& s : samples)
        f << s.t - samples.front().t << "," << s.tip.x() << "," << s.tip.y() << "," << s.tip.z() << "\n";
    }
    render(stem + "_tip", "tip position (base frame)", "m");
    {
      std::ofstream f(*dir + "/" + stem + "_torque.csv");
      f << "t (s)";
      for (int j = 0; j < n; ++j) f << ",joint " << j + 1;
      f << "\n";
      for (const Sample& s : samples) {
        f << s.t - samples.front().t;
        for (double v : s.tau) f << "," << v;
        f << "\n";
      }
    }
    render(stem + "_torque", "applied joint torque", "N·m");
    if (commands.size() > 1) {  // the smoothness table's |Δτ| over time: buzz shows as a band
      std::ofstream f(*dir + "/" + stem + "_dtau.csv");
      f << "t (s),largest joint |dtau| per command (N·m),0.5 N·m\n";
      for (size_t k = 1; k < commands.size(); ++k) {
        const auto &a = commands[k - 1].second, &b = commands[k].second;
        double step = 0;
        for (size_t j = 0; j < a.size() && j < b.size(); ++j) step = std::max(step, std::abs(b[j] - a[j]));
        f << commands[k].first - samples.front().t << "," << step << ",0.5\n";
      }
      f.close();
      render(stem + "_dtau", "commanded torque change per cycle (largest joint)", "N·m");
    }
    if (!contact.empty()) {
      std::ofstream f(*dir + "/" + stem + "_force.csv");
      f << "t (s),contact force the tool applies along -z (N)\n";
      for (const auto& [t, fz] : contact) f << t - samples.front().t << "," << -fz << "\n";
      f.close();
      render(stem + "_force", "contact force pressing on the table", "N");
    }
  }
  return 0;
}

}  // namespace torquelab::cli
