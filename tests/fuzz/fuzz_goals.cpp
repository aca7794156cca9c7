// libFuzzer target: set-points as the supervisor hands them to the controller in charge — a
// <P>_SETPOINT buffer decoded (channels::decode), turned into a Setpoint (messages.h
// to_setpoint), then set_goal() of a shipped plugin (joint_pd, computed_torque, nullspace,
// hybrid_force_position on iiwa14, each started at the home pose), followed by update() cycles.
// The goal checks live in the plugins (controllers/trajectory.h, controllers/pose_goal.h).
//
// Input: records [plugin][cycles][u16 size][setpoint_t bytes].
// Promise checked beyond the sanitizers: a goal a plugin accepts never makes it output a
// non-finite torque (the supervisor would fall back to hold), and a refusal says why.
#include <cmath>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "controllers/plugin_loader.h"
#include "controllers/supervisor/messages.h"
#include "fuzz_input.h"
#include "lcmtypes/channels.h"
#include "model/model.h"
#include "torquelab/setpoint_t.hpp"

namespace {
using namespace torquelab;
using fuzz::fail;
using fuzz::Input;
constexpr const char* kTarget = "fuzz_goals";

struct World {
  RobotDescription robot = load_robot(std::string(TORQUELAB_SOURCE_DIR) + "/robots/iiwa14/robot.yaml");
  Model model{robot};
  ModelData data = model.make_data();
  VectorN tau_meas;
  WrenchReading ft;
  PluginLoader loader{std::filesystem::temp_directory_path() / ("torquelab-fuzz-goals-" + std::to_string(::getpid()))};
  std::vector<LoadedController> plugins;
  std::vector<std::vector<double>> params;

  World() {
    const int n = robot.config.num_joints();
    const VectorN q = Eigen::Map<const Eigen::VectorXd>(robot.config.home.data(), n);
    model.compute(q, VectorN::Zero(n), data);
    tau_meas = data.g;
    ft.status = WrenchReading::kOk;
    ControllerContext ctx{robot, model};
    ctx.num_joints = n;
    ctx.task_dim = model.task_dim();
    ctx.has_ft_sensor = robot.config.has_ft_sensor();
    ctx.tip_to_sensor = model.frame_pose(VectorN::Zero(n), robot.config.tip_frame).inverse() *
                        model.frame_pose(VectorN::Zero(n), robot.config.sensor_frame);
    for (const char* name : {"joint_pd", "computed_torque", "nullspace", "hybrid_force_position"}) {
      plugins.push_back(loader.load(std::string(TORQUELAB_BINARY_DIR) + "/plugins/lib" + name + ".so", ctx));
      std::vector<double> p;
      for (const auto& spec : plugins.back().info.params) p.push_back(spec.default_value);
      params.push_back(p);
    }
  }
  ControlInput input(size_t plugin, double t) const {
    ControlInput in;
    in.t = t;
    in.model = &data;
    in.torque_measured = &tau_meas;
    in.ft = &ft;
    in.params = params[plugin];
    return in;
  }
};

World& world() {
  static World w;
  return w;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  World& w = world();
  Input in(data, size);
  double t = 0;
  for (size_t i = 0; i < w.plugins.size(); ++i) w.plugins[i].controller->start(w.input(i, t));
  ControlOutput out;
  out.tau.setZero(w.robot.config.num_joints());
  while (in.left() > 0) {
    const size_t k = in.u8() % w.plugins.size();
    const int cycles = in.u8() % 16;
    const auto bytes = in.take(in.u16());
    auto m = channels::decode<setpoint_t>(bytes.data(), static_cast<int64_t>(bytes.size()));
    if (!m) continue;
    Setpoint sp;
    std::string why;
    if (!supervisor::to_setpoint(*m, sp, why) || !supervisor::setpoint_fits(sp, why)) continue;
    Controller& c = *w.plugins[k].controller;
    Message refusal;
    if (!c.set_goal(sp, w.input(k, t), refusal)) {
      if (!refusal.text[0]) fail(kTarget, w.plugins[k].info.name + " refused a goal without a reason");
      continue;
    }
    for (int j = 0; j < cycles; ++j) {
      t += 1e-3;
      c.update(w.input(k, t), out);
      for (int i = 0; i < out.tau.size(); ++i)
        if (!std::isfinite(out.tau[i]))
          fail(kTarget,
               w.plugins[k].info.name + ": non-finite torque " + std::to_string(i + 1) + " after an accepted goal");
    }
  }
  return 0;
}
