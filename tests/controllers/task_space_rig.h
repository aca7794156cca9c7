// Shared analysis for the task-space stack tests: everything here works on what a Stack
// recorded (joint states, F/T, commands) and on the robot model evaluated by the test itself,
// never on the plugins' internal quantities.
#pragma once

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <string>
#include <vector>

#include "controllers/stack.h"
#include "model/model.h"

namespace torquelab::testing {

inline std::string robot_path(const std::string& name) {
  return name[0] == '/' ? name : "robots/" + name + "/robot.yaml";
}
inline RobotDescription robot_description(const std::string& name) {
  return load_robot(name[0] == '/' ? name : std::string(TORQUELAB_SOURCE_DIR) + "/" + robot_path(name));
}

struct TipTrack {
  std::vector<double> t;
  std::vector<Eigen::Vector3d> p;
  std::vector<Eigen::Matrix3d> R;
};

/// Enables the stack and lets `hold` settle the arm, so every test starts from rest. Until
/// e2e98b5 (bumpless enable) the supervisor's rate limit ramped the command up from the 0 N·m
/// the HAL applied while disabled: the arm sagged ~2 cm in the first ~60 ms and hold needed ~1 s
/// to bring it back — the cause of the 5 % cross-axis error once measured on the x step.
inline bool enable_settled(Stack& stack, double settle = 1.2) {
  const auto r = stack.enable();
  if (!r.ok) return false;
  stack.run_until(stack.now() + settle);
  return true;
}

/// Tip pose of every recorded state, by forward kinematics of the test's own model.
inline TipTrack tip_track(const std::string& robot, const std::vector<StateSample>& s) {
  Model model(robot_description(robot));
  ModelData d = model.make_data();
  TipTrack out;
  for (const auto& x : s) {
    const int n = static_cast<int>(x.q.size());
    model.compute_kinematics(Eigen::Map<const Eigen::VectorXd>(x.q.data(), n), VectorN::Zero(n), d);
    out.t.push_back(x.t);
    out.p.push_back(d.tip_position);
    out.R.push_back(d.tip_rotation);
  }
  return out;
}

/// SO(3) distance (rad) between two rotations.
inline double rotation_distance(const Eigen::Matrix3d& A, const Eigen::Matrix3d& B) {
  return Eigen::AngleAxisd(A * B.transpose()).angle();
}

// Writes columns to DIR/name.csv and renders DIR/name.png when TORQUELAB_PLOTS=DIR is set.
inline void plot(const std::string& name, const std::string& title, const std::string& ylabel,
                 const std::vector<std::string>& columns, const std::vector<std::vector<double>>& data) {
  const char* dir = std::getenv("TORQUELAB_PLOTS");
  if (!dir || data.empty() || data[0].empty()) return;
  std::filesystem::create_directories(dir);
  const std::string csv = std::string(dir) + "/" + name + ".csv";
  std::ofstream f(csv);
  for (size_t c = 0; c < columns.size(); ++c) f << (c ? "," : "") << columns[c];
  f << "\n";
  for (size_t r = 0; r < data[0].size(); ++r) {
    for (size_t c = 0; c < data.size(); ++c) f << (c ? "," : "") << data[c][r];
    f << "\n";
  }
  f.close();
  const std::string cmd = "/usr/bin/python3 " + std::string(TORQUELAB_SOURCE_DIR) + "/tools/plot_csv.py '" + csv +
                          "' --title '" + title + "' --ylabel '" + ylabel + "' >/dev/null 2>&1";
  if (std::system(cmd.c_str()) != 0) std::fprintf(stderr, "plot: %s failed\n", cmd.c_str());
}

/// HAL time of the first command (after HAL time `after`) whose torque differs from its
/// predecessor by more than `jump` on some joint: the cycle at which a goal took effect.
inline double effect_time(Stack& stack, double after, double jump) {
  const auto states = stack.states();
  const auto cmds = stack.commands();
  std::map<int64_t, double> t_of;
  for (const auto& s : states) t_of[s.seq] = s.t;
  for (size_t i = 1; i < cmds.size(); ++i) {
    auto it = t_of.find(cmds[i].state_seq);
    if (it == t_of.end() || it->second < after) continue;
    for (size_t j = 0; j < cmds[i].tau.size(); ++j)
      if (std::abs(cmds[i].tau[j] - cmds[i - 1].tau[j]) > jump) return it->second;
  }
  return -1;
}

/// Closed form of ë + D ė + K e = 0 from e(0) = e0, ė(0) = 0 (all damping regimes).
inline double closed_form(double K, double D, double e0, double t) {
  const double w = std::sqrt(K);
  if (std::abs(D - 2 * w) < 1e-9) return e0 * (1 + w * t) * std::exp(-w * t);
  const double disc = D * D / 4 - K;
  if (disc > 0) {
    const double r1 = -D / 2 + std::sqrt(disc), r2 = -D / 2 - std::sqrt(disc);
    return e0 * (r2 * std::exp(r1 * t) - r1 * std::exp(r2 * t)) / (r2 - r1);
  }
  const double wd = std::sqrt(-disc), s = D / 2;
  return e0 * std::exp(-s * t) * (std::cos(wd * t) + s / wd * std::sin(wd * t));
}

/// Largest per-joint change between consecutive recorded commands whose state_seq are
/// consecutive, over commands answering states with HAL time in [t0, t1].
inline double max_command_step(Stack& stack, double t0, double t1, double* at = nullptr) {
  const auto states = stack.states();
  const auto cmds = stack.commands();
  std::map<int64_t, double> t_of;
  for (const auto& s : states) t_of[s.seq] = s.t;
  double worst = 0;
  for (size_t i = 1; i < cmds.size(); ++i) {
    if (cmds[i].state_seq != cmds[i - 1].state_seq + 1) continue;
    auto it = t_of.find(cmds[i].state_seq);
    if (it == t_of.end() || it->second < t0 || it->second > t1) continue;
    for (size_t j = 0; j < cmds[i].tau.size(); ++j) {
      const double d = std::abs(cmds[i].tau[j] - cmds[i - 1].tau[j]);
      if (d > worst) {
        worst = d;
        if (at) *at = it->second;
      }
    }
  }
  return worst;
}

/// Contact wrench the tool applies to the environment (base axes, force only), from a
/// recorded F/T sample: the reading is the wrench the tool exerts on the flange, in the
/// sensor frame; removing the tool's own weight (mass from the robot description, sensor
/// orientation from the model at the recorded q) leaves the environment's push on the tool,
/// whose negative is the tool's push on the environment.
class ContactForce {
 public:
  explicit ContactForce(const std::string& robot)
      : desc_(robot_description(robot)),
        model_(desc_),
        g_(desc_.config.gravity[0], desc_.config.gravity[1], desc_.config.gravity[2]) {
    // The tool, and a sim payload (robot.yaml sim.payload, at the tip beyond the sensor) the
    // controllers do not know of but the test does: it is the plant's truth.
    mass_ = desc_.find_link(desc_.config.tool_frame)->mass + desc_.config.sim.payload;
  }
  double tool_mass() const { return mass_; }
  Eigen::Vector3d operator()(const std::vector<double>& q, const WrenchSample& w) {
    const int n = static_cast<int>(q.size());
    const Eigen::Matrix3d R_s =
        model_.frame_pose(Eigen::Map<const Eigen::VectorXd>(q.data(), n), desc_.config.sensor_frame).linear();
    const Eigen::Vector3d f_s(w.f[0], w.f[1], w.f[2]);
    const Eigen::Vector3d env_on_tool = R_s * f_s - mass_ * g_;
    return -env_on_tool;
  }

 private:
  RobotDescription desc_;
  Model model_;
  Eigen::Vector3d g_;
  double mass_ = 0;
};

/// One recorded F/T sample as the normal force the tool presses down with (N, from ContactForce).
struct NormalForce {
  double t;  // s, HAL time
  double f;  // N, tool on table along −z
};
/// The normal force of every F/T sample from HAL time `t_from` on that has its joint state.
inline std::vector<NormalForce> normal_forces(Stack& stack, const std::string& robot, double t_from) {
  const auto states = stack.states();
  std::map<int64_t, const StateSample*> by_seq;
  for (const auto& s : states) by_seq[s.seq] = &s;
  ContactForce contact(robot);
  std::vector<NormalForce> out;
  for (const auto& w : stack.wrenches()) {
    auto it = by_seq.find(w.seq);
    if (it == by_seq.end() || w.t < t_from) continue;
    out.push_back({w.t, -contact(it->second->q, w).z()});
  }
  return out;
}

}  // namespace torquelab::testing
