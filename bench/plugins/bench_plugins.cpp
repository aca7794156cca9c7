// Per-cycle compute time of each controller plugin on iiwa14 with the model set included:
// Model::compute (M, c, g, J, J̇q̇, Λ, J̄, μ, p, Nᵀ) + Controller::update, as the supervisor runs
// them, timed separately and together over N cycles of a moving state, with a goal under way
// (hybrid: pressing, in contact, with an F/T reading). p50/p99 after 500 warm-up cycles.
// Run: build/bench/plugins/bench_plugins [N]
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "controllers/plugin_loader.h"

namespace {
using namespace torquelab;
using Clock = std::chrono::steady_clock;

double us_since(Clock::time_point t0) { return std::chrono::duration<double, std::micro>(Clock::now() - t0).count(); }

struct Percentiles {
  double p50, p99;
};
Percentiles percentiles(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return {v[v.size() / 2], v[v.size() * 99 / 100]};
}

}  // namespace

int main(int argc, char** argv) {
  const int N = argc > 1 ? std::atoi(argv[1]) : 20000;
  const RobotDescription robot = load_robot(std::string(TORQUELAB_SOURCE_DIR) + "/robots/iiwa14/robot.yaml");
  Model model(robot);
  ModelData data = model.make_data();
  const int n = model.num_joints();
  ControllerContext ctx{robot, model};
  ctx.num_joints = n;
  ctx.task_dim = model.task_dim();
  ctx.has_ft_sensor = robot.config.has_ft_sensor();
  PluginLoader loader("/tmp/torquelab-bench-plugins");
  std::printf("iiwa14 (n = 7, m = 6), %d cycles per plugin, p50 / p99 in us\n", N);
  std::printf("%-24s %16s %16s %16s\n", "plugin", "Model::compute", "update", "whole cycle");
  for (const std::string name : {"joint_pd", "computed_torque", "nullspace", "hybrid_force_position"}) {
    LoadedController lc = loader.load(std::string(TORQUELAB_BINARY_DIR) + "/plugins/lib" + name + ".so", ctx);
    Controller& c = *lc.controller;
    std::vector<double> params;
    for (const auto& p : lc.info.params) params.push_back(p.default_value);
    VectorN q(n), qd(n), tau_meas = VectorN::Zero(n);
    for (int i = 0; i < n; ++i) q[i] = robot.config.home[i], qd[i] = 0;
    WrenchReading ft;
    ft.status = WrenchReading::kOk;
    ControlInput in;
    in.model = &data;
    in.torque_measured = &tau_meas;
    in.ft = &ft;
    in.params = params;
    ControlOutput out;
    out.tau.setZero(n);
    model.compute(q, qd, data);
    c.start(in);
    Setpoint sp;
    Message why;
    if (name == "joint_pd" || name == "nullspace") {
      sp.kind = name == "joint_pd" ? Setpoint::Kind::Joint : Setpoint::Kind::Posture;
      sp.num_values = n, sp.duration = 100;
      for (int i = 0; i < n; ++i) sp.values[i] = q[i] + (i == 2 ? 0.5 : 0.05);
    } else if (name == "computed_torque") {
      sp.kind = Setpoint::Kind::Pose, sp.num_values = 7, sp.duration = 100;
      const Eigen::Vector3d p = data.tip_position + Eigen::Vector3d(0.05, 0.05, 0);
      const Eigen::Quaterniond r(data.tip_rotation);
      const double v[7] = {p.x(), p.y(), p.z(), r.w(), r.x(), r.y(), r.z()};
      std::copy(v, v + 7, sp.values.begin());
    } else {
      sp.kind = Setpoint::Kind::Wrench, sp.num_values = 6, sp.force_mask = 1 << 2;
      sp.values[2] = -10;
    }
    if (!c.set_goal(sp, in, why)) return std::printf("%s refused the goal: %s\n", name.c_str(), why.text), 1;
    std::vector<double> t_model, t_update, t_whole;
    for (int k = 0; k < N + 500; ++k) {
      for (int i = 0; i < n; ++i) {
        q[i] = robot.config.home[i] + 0.2 * std::sin(1e-3 * k + i);
        qd[i] = 0.2 * std::cos(1e-3 * k + i);
      }
      ft.wrench[2] = 5 + 5 * std::sin(1e-2 * k);  // pressing: the hybrid runs its force axis
      in.t = 1e-3 * k;
      const auto t0 = Clock::now();
      model.compute(q, qd, data);
      const double a = us_since(t0);
      const auto t1 = Clock::now();
      c.update(in, out);
      const double b = us_since(t1), w = us_since(t0);
      if (!out.tau.allFinite()) return std::printf("%s: non-finite torque\n", name.c_str()), 1;
      if (k >= 500) t_model.push_back(a), t_update.push_back(b), t_whole.push_back(w);
    }
    const Percentiles pm = percentiles(t_model), pu = percentiles(t_update), pw = percentiles(t_whole);
    std::printf("%-24s %7.2f / %6.2f %7.2f / %6.2f %7.2f / %6.2f\n", name.c_str(), pm.p50, pm.p99, pu.p50, pu.p99,
                pw.p50, pw.p99);
  }
  return 0;
}
