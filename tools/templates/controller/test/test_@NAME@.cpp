// Tests of @NAME@, run on the plugin file the build made (PLUGIN_FILE), loaded the way the
// supervisor loads it, on torquelab's iiwa14 model. The expectations are independent of the
// controller's code: gravity from the model, and the closed-form response of ë + 2ζω ė + ω² e = 0.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>

#include "controllers/plugin_loader.h"
#include "model/model.h"

namespace {
using namespace torquelab;

struct Rig {
  RobotDescription robot = load_robot(ROBOT_FILE);
  Model model{robot};
  int n = model.num_joints();
  std::filesystem::path tmp = std::filesystem::temp_directory_path() / ("test_@NAME@-" + std::to_string(::getpid()));
  PluginLoader loader{tmp};
  LoadedController lc;
  ModelData d = model.make_data();
  VectorN tau_meas = VectorN::Zero(n);
  WrenchReading ft;
  std::vector<double> params;
  ControlInput in;
  ControlOutput out;

  Rig() {
    ControllerContext ctx{robot, model};
    ctx.num_joints = n;
    ctx.task_dim = model.task_dim();
    lc = loader.load(PLUGIN_FILE, ctx);
    for (const ParamSpec& p : lc.info.params) params.push_back(p.default_value);
    in.model = &d, in.torque_measured = &tau_meas, in.ft = &ft, in.params = params;
    out.tau = VectorN::Zero(n);
  }
  ~Rig() {
    std::error_code ec;
    std::filesystem::remove_all(tmp, ec);
  }
  VectorN home() const { return Eigen::Map<const Eigen::VectorXd>(robot.config.home.data(), n); }
  void at(const VectorN& q, const VectorN& qd, double t) {
    model.compute(q, qd, d);
    in.t = t;
  }
};

TEST(@CLASS@, LoadsAsTheSupervisorLoadsIt) {
  Rig r;
  EXPECT_EQ(r.lc.info.name, "@NAME@");
}

TEST(@CLASS@, StartsWithoutATorqueStep) {
  // At rest, holding where it starts means exactly gravity compensation.
  Rig r;
  r.at(r.home(), VectorN::Zero(r.n), 0);
  r.lc.controller->start(r.in);
  r.lc.controller->update(r.in, r.out);
  EXPECT_LT((r.out.tau - r.d.g).norm(), 1e-9) << "tau = " << r.out.tau.transpose() << "\ng = " << r.d.g.transpose();
}

TEST(@CLASS@, ReturnsToItsSetPointCriticallyDamped) {
  // Started at home, then released 0.05 rad away on every joint: on the model itself as the
  // plant, e(t) = e0 (1 + ωt) e^(−ωt) for ζ = 1 (semi-implicit Euler at 1 kHz, 0.5 s).
  Rig r;
  const VectorN q0 = r.home();
  r.at(q0, VectorN::Zero(r.n), 0);
  r.lc.controller->start(r.in);
  const double e0 = 0.05, w = r.params[0], dt = 1e-3;
  ASSERT_EQ(r.params[1], 1.0) << "this test assumes the default zeta = 1";
  VectorN q = q0 - VectorN::Constant(r.n, e0), qd = VectorN::Zero(r.n);
  for (int k = 0; k < 500; ++k) {
    r.at(q, qd, k * dt);
    r.lc.controller->update(r.in, r.out);
    const VectorN qdd = r.d.M_inv * (r.out.tau - r.d.c - r.d.g);
    qd += dt * qdd;
    q += dt * qd;
  }
  const double t = 0.5, expected = e0 * (1 + w * t) * std::exp(-w * t);
  for (int i = 0; i < r.n; ++i) EXPECT_NEAR(q0[i] - q[i], expected, 2e-4) << "joint " << i + 1;
}

TEST(@CLASS@, RefusesAGoalOfTheWrongSizeWithAReason) {
  Rig r;
  r.at(r.home(), VectorN::Zero(r.n), 0);
  r.lc.controller->start(r.in);
  Setpoint sp;
  sp.kind = Setpoint::Kind::Joint;
  sp.num_values = r.n - 1;
  sp.duration = 1;
  Message why;
  EXPECT_FALSE(r.lc.controller->set_goal(sp, r.in, why));
  EXPECT_NE(std::string(why.text).find("expected"), std::string::npos) << why.text;
}

}  // namespace
