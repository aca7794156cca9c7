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
// rate limiter cut, the largest step during a cross-fade, and the 50 ms after a contact began
// (left out of the other columns).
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
#include "torquelab/supervisor_status_t.hpp"
#include "torquelab/wrench_t.hpp"

namespace torquelab::cli {
namespace {

struct Sample {
  double t;                  // s, HAL time
  Eigen::Vector3d tip;       // m, base frame
  Eigen::Matrix3d R_sensor;  // base ← sensor
  std::vector<double> tau;   // N·m, HAL applied torque
};

struct Phase {
  std::string controller;
  double t0 = 0, t1 = 0;
  double max_step = 0, switch_step = 0, travel = 0;
  double force_sum = 0, force_min = 1e9, force_max = -1e9;
  int force_n = 0;
  bool has_goal = false;  // a pose goal was given during this phase
  Eigen::Vector3d goal = Eigen::Vector3d::Zero(), tip_end = Eigen::Vector3d::Zero();
  Eigen::Vector3d goal_axes = Eigen::Vector3d::Ones();  // position axes the goal names (1) or leaves free (0)
};

}  // namespace

int cmd_summarize(const Args& args) {
  const Options opt("summarize", args);
  if (opt.positional().size() != 1) throw UsageError{"expected one LOG file"};
  const std::string file = opt.positional()[0];
  const std::string prefix = opt.get("prefix").value_or("ARM");
  const RobotDescription robot = load_robot(opt.require("robot"));
  Model model(robot);
  ModelData d = model.make_data();
  const int n = robot.config.num_joints();
  const bool sensor = robot.config.has_ft_sensor();
  const ToolLoad tool = ToolLoad::from_robot(robot);  // zero without a sensor
  const Eigen::Matrix3d& R_tip_sensor = tool.R_tip_sensor;

  lcm::LogFile log(file, "r");
  if (!log.good()) throw UsageError{"cannot read LCM log '" + file + "'"};
  std::vector<Sample> samples;
  std::map<int64_t, double> time_of_seq;
  std::vector<Phase> phases;
  std::vector<std::pair<double, std::vector<double>>> commands;
  std::vector<std::pair<double, double>> contact;  // t, fz on the environment (N)
  std::string active;
  SmoothnessMeter smooth;
  double rate_step = 0;  // N·m per cycle
  int64_t malformed = 0;
  double now = 0;
  while (const lcm::LogEvent* ev = log.readNextEvent()) {
    if (ev->channel == channels::joint_state(prefix)) {
      auto m = channels::decode<joint_state_t>(ev->data, ev->datalen);
      if (!m || m->num_joints != n) {
        ++malformed;
        continue;
      }
      now = m->utime * 1e-6;
      // The cycle period from the first two consecutive states: the rate limit's step per cycle.
      if (rate_step == 0 && time_of_seq.count(m->seq - 1))
        rate_step = robot.config.torque_rate_limit * (now - time_of_seq[m->seq - 1]);
      time_of_seq[m->seq] = now;
      model.compute_kinematics(Eigen::Map<const Eigen::VectorXd>(m->position.data(), n), VectorN::Zero(n), d);
      samples.push_back({now, d.tip_position, d.tip_rotation * R_tip_sensor, m->torque_applied});
      if (!phases.empty()) {
        Phase& p = phases.back();
        if (samples.size() > 1) p.travel += (samples.back().tip - samples[samples.size() - 2].tip).norm();
        p.t1 = now;
        p.tip_end = d.tip_position;
      }
    } else if (ev->channel == channels::joint_command(prefix)) {
      auto m = channels::decode<joint_command_t>(ev->data, ev->datalen);
      if (!m) {
        ++malformed;
        continue;
      }
      auto it = time_of_seq.find(m->state_seq);
      commands.push_back({it == time_of_seq.end() ? now : it->second, m->torque});
      smooth.on_command(m->state_seq, commands.back().first, m->torque);
      if (commands.size() > 1 && !phases.empty()) {
        const auto& a = commands[commands.size() - 2].second;
        double step = 0;
        for (size_t j = 0; j < a.size() && j < m->torque.size(); ++j)
          step = std::max(step, std::abs(m->torque[j] - a[j]));
        Phase& p = phases.back();
        p.max_step = std::max(p.max_step, step);
        if (commands.back().first - p.t0 < 0.05) p.switch_step = std::max(p.switch_step, step);
      }
    } else if (ev->channel == channels::ft(prefix) && sensor && !samples.empty()) {
      auto m = channels::decode<wrench_t>(ev->data, ev->datalen);
      if (!m) {
        ++malformed;
        continue;
      }
      const Eigen::Matrix3d& R = samples.back().R_sensor;
      Vector6 reading;
      reading << m->force[0], m->force[1], m->force[2], m->torque[0], m->torque[1], m->torque[2];
      // Environment on tool = reading − tool weight; the tool pushes on the environment with −that.
      const double fz = -(R * tool.contact_at_sensor(reading, R).head<3>()).z();
      contact.push_back({now, fz});
      smooth.on_contact_force(now, -fz);
      if (!phases.empty()) {
        Phase& p = phases.back();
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
        ++malformed;
        continue;
      }
      const std::vector<int>& axes = robot.config.task_axes;
      if ((m->kind == setpoint_t::POSE || m->kind == setpoint_t::POSE_RPY) && m->num_values >= 3 && !phases.empty() &&
          axes.size() == 6) {
        phases.back().has_goal = true;
        phases.back().goal = Eigen::Vector3d(m->values[0], m->values[1], m->values[2]);
      } else if (m->kind == setpoint_t::POSE && axes.size() < 6 && m->num_values == static_cast<int>(axes.size()) &&
                 !phases.empty()) {  // a position-only task space: the values of the declared axes
        Phase& ph = phases.back();
        ph.has_goal = true;
        ph.goal_axes.setZero();
        for (size_t i = 0; i < axes.size(); ++i)
          if (axes[i] < 3) ph.goal[axes[i]] = m->values[i], ph.goal_axes[axes[i]] = 1;
      }
    } else if (ev->channel == channels::supervisor_status(prefix)) {
      auto m = channels::decode<supervisor_status_t>(ev->data, ev->datalen);
      if (!m) {
        ++malformed;
        continue;
      }
      // A phase begins when the switch to it begins (cross-fade under way).
      const std::string a = !m->commanding            ? std::string("(not commanding)")
                            : !m->blending_to.empty() ? m->blending_to
                                                      : m->active;
      smooth.on_status(a, now, !m->blending_to.empty(), m->rate_limited_cycles);
      if (a != active) {
        active = a;
        Phase p;
        p.controller = a;
        p.t0 = p.t1 = now;
        phases.push_back(p);
      }
    }
  }
  if (samples.empty()) throw UsageError{"no " + channels::joint_state(prefix) + " messages in '" + file + "'"};

  std::printf("%s: %.1f s of %s, %zu states, %zu commands%s\n", file.c_str(), samples.back().t - samples.front().t,
              robot.config.name.c_str(), samples.size(), commands.size(),
              malformed ? (", " + std::to_string(malformed) + " malformed messages skipped").c_str() : "");
  std::printf("%-24s %8s %8s %10s %12s %12s %12s %s\n", "phase (active)", "start s", "dur s", "tip travel",
              "goal error", "max dtau/cyc", "at switch", sensor ? "fz on table: mean in contact [min, max] N" : "");
  for (const Phase& p : phases) {
    char goal_error[32] = "      --";
    if (p.has_goal)
      std::snprintf(goal_error, sizeof goal_error, "%8.2fmm",
                    1e3 * (p.goal - p.tip_end).cwiseProduct(p.goal_axes).norm());
    std::printf("%-24s %8.2f %8.2f %9.3fm %12s %10.3fNm %10.3fNm", p.controller.c_str(), p.t0 - samples.front().t,
                p.t1 - p.t0, p.travel, goal_error, p.max_step, p.switch_step);
    if (sensor && p.force_max >= p.force_min)
      std::printf("  %s [%.2f, %.2f]",
                  p.force_n ? std::to_string(p.force_sum / p.force_n).substr(0, 6).c_str() : "  --  ", p.force_min,
                  p.force_max);
    std::printf("\n");
  }
  smooth.set_rate_step(rate_step);
  std::printf(
      "\ntorque smoothness: |dtau| = the largest joint's change of commanded torque per cycle; the 50 ms\n"
      "after a contact began are left out and shown apart (rate limit %.3f N·m per cycle)\n",
      rate_step);
  std::printf("%-24s %8s %9s %9s %9s %10s %8s %10s %s\n", "phase (active)", "cycles", "p99 Nm", ">0.5Nm %", "max Nm",
              "rate-lim %", "sup cut", "blend max", "impact: cycles, max Nm");
  for (const SmoothnessPhase& p : smooth.phases()) {
    char blend[16] = "        --";
    if (p.blend_max >= 0) std::snprintf(blend, sizeof blend, "%10.3f", p.blend_max);
    std::printf("%-24s %8lld %9.3f %9.2f %9.3f %10.2f %8lld %10s", p.controller.c_str(),
                static_cast<long long>(p.cycles), p.p99, 100 * p.above_share(), p.max, 100 * p.limited_share(),
                static_cast<long long>(p.cut), blend);
    if (p.impact_cycles) std::printf("  %lld, %.3f", static_cast<long long>(p.impact_cycles), p.impact_max);
    std::printf("\n");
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
