// Every shipped plugin (each lib*.so in build/plugins/): loads, starts holding the measured
// pose, and its update() and set_goal() allocate nothing. joint_pd: converges to q_d with no
// steady-state error on an exact model (docs/architecture.md §1 table).
#include <gtest/gtest.h>

#include <filesystem>

#include "controllers/plugin_loader.h"
#include "support/alloc_guard.h"

namespace torquelab::test {
namespace {
namespace fs = std::filesystem;

std::vector<fs::path> shipped_plugins() {
  std::vector<fs::path> out;
  for (const auto& e : fs::directory_iterator(std::string(TORQUELAB_BINARY_DIR) + "/plugins"))
    if (e.path().extension() == ".so") out.push_back(e.path());
  return out;
}

struct Fixture {
  explicit Fixture(const std::string& yaml)
      : robot(load_robot(std::string(TORQUELAB_SOURCE_DIR) + "/" + yaml)), model(robot), data(model.make_data()) {
    n = robot.config.num_joints();
    ctx = std::make_unique<ControllerContext>(ControllerContext{robot, model});
    ctx->num_joints = n;
    ctx->task_dim = model.task_dim();
    ctx->has_ft_sensor = robot.config.has_ft_sensor();
    q = Eigen::Map<const Eigen::VectorXd>(robot.config.home.data(), n);
    qd.setZero(n);
    tau.setZero(n);
    model.compute(q, qd, data);
    in.model = &data;
    in.torque_measured = &tau;
    in.ft = &ft;
    out.tau.setZero(n);
  }
  RobotDescription robot;
  Model model;
  ModelData data;
  std::unique_ptr<ControllerContext> ctx;
  int n = 0;
  VectorN q, qd, tau;
  WrenchReading ft;
  ControlInput in;
  ControlOutput out;
};

TEST(ShippedPlugins, ThereIsAtLeastJointPd) {
  bool found = false;
  for (const auto& p : shipped_plugins()) found |= p.filename() == "libjoint_pd.so";
  EXPECT_TRUE(found);
}

TEST(ShippedPlugins, StartHoldsAtRestAndUpdateAllocatesNothing) {
  PluginLoader loader(fs::temp_directory_path() / ("torquelab-test-plugins-" + std::to_string(::getpid())));
  for (const auto& file : shipped_plugins()) {
    SCOPED_TRACE(file.string());
    Fixture f("robots/iiwa14/robot.yaml");
    f.ft.status = WrenchReading::kOk;
    LoadedController c;
    try {
      c = loader.load(file, *f.ctx);
    } catch (const PluginLoadError& e) {
      ADD_FAILURE() << e.what();
      continue;
    }
    std::vector<double> params;
    for (const auto& p : c.info.params) params.push_back(p.default_value);
    f.in.params = params;
    c.controller->start(f.in);
    c.controller->update(f.in, f.out);
    // Holding where it started: at rest, the first output is gravity compensation (q̈ = 0).
    EXPECT_LT((f.out.tau - f.data.g).cwiseAbs().maxCoeff(), 1e-6)
        << c.info.name << ": first output at rest is not g(q), the arm would move on a switch";
    Setpoint sp;
    sp.kind = Setpoint::Kind::Joint;
    sp.duration = 1;
    sp.num_values = f.n;
    for (int i = 0; i < f.n; ++i) sp.values[i] = f.q[i] + 0.05;
    Message why;
    testing::AllocationGuard guard;
    c.controller->set_goal(sp, f.in, why);
    for (int k = 0; k < 1000; ++k) {
      f.in.t = k * 1e-3;
      c.controller->update(f.in, f.out);
    }
    EXPECT_EQ(guard.count(), 0u) << c.info.name << " allocates in update()/set_goal()";
    c.controller.reset();
  }
}

// friction_comp scales the compensation of robot.yaml's viscous friction b q̇: the plant loses
// b q̇, the law gives back s b q̇, so the net joint damping is b (1 − s). Above s = 1 it is
// negative, and the light wrist joints run away until the HAL's velocity limit holds the arm
// (what the first CI soak found with friction_comp 1.26). No declared value may do that.
TEST(ShippedPlugins, FrictionCompensationCannotMakeTheJointDampingNegative) {
  PluginLoader loader(fs::temp_directory_path() / ("torquelab-test-plugins-fc-" + std::to_string(::getpid())));
  int declared = 0;
  for (const auto& file : shipped_plugins()) {
    Fixture f("robots/iiwa14/robot.yaml");
    LoadedController c;
    try {
      c = loader.load(file, *f.ctx);
    } catch (const PluginLoadError& e) {
      ADD_FAILURE() << e.what();
      continue;
    }
    for (const auto& p : c.info.params)
      if (p.name == "friction_comp") {
        ++declared;
        EXPECT_LE(p.max_value, 1.0) << c.info.name << ": net damping b (1 - " << p.max_value << ") < 0";
        EXPECT_GE(p.min_value, 0.0) << c.info.name;
      }
    c.controller.reset();
  }
  EXPECT_EQ(declared, 3) << "computed_torque, nullspace and hybrid_force_position declare friction_comp";
}

// Replacing a loaded controller (a reload into the same variable, or clearing it) must run the old
// controller's destructor while its library is still mapped. A member-wise move released the
// library first and then called the destructor in unmapped code: a segfault (the template's test
// of `torquelab new-controller` found it).
TEST(PluginLoader, ReassigningALoadedControllerDestroysItBeforeUnmappingItsCode) {
  Fixture f("robots/iiwa14/robot.yaml");
  PluginLoader loader(fs::temp_directory_path() / ("torquelab-test-reassign-" + std::to_string(::getpid())));
  const std::string file = std::string(TORQUELAB_BINARY_DIR) + "/plugins/libjoint_pd.so";
  LoadedController c = loader.load(file, *f.ctx);
  c = loader.load(file, *f.ctx);
  EXPECT_EQ(c.info.name, "joint_pd");
  c = LoadedController{};
  EXPECT_EQ(c.controller, nullptr);
  EXPECT_EQ(c.library, nullptr);
}

// joint_pd on the exact model (plant = the model itself): q → q_d, no steady-state error.
TEST(JointPd, ConvergesToGoalWithoutSteadyStateError) {
  Fixture f("robots/planar2/robot.yaml");
  PluginLoader loader(fs::temp_directory_path() / ("torquelab-test-jpd-" + std::to_string(::getpid())));
  LoadedController c = loader.load(std::string(TORQUELAB_BINARY_DIR) + "/plugins/libjoint_pd.so", *f.ctx);
  std::vector<double> params{1, 1};
  f.in.params = params;
  c.controller->start(f.in);
  Setpoint sp;
  sp.kind = Setpoint::Kind::Joint;
  sp.duration = 1.0;
  sp.num_values = f.n;
  sp.values[0] = f.q[0] + 0.4;
  sp.values[1] = f.q[1] - 0.3;
  Message why;
  ASSERT_TRUE(c.controller->set_goal(sp, f.in, why)) << why.text;
  const double dt = 1e-4;
  for (int k = 0; k < 40000; ++k) {  // 4 s
    f.in.t = k * dt;
    f.model.compute(f.q, f.qd, f.data);
    c.controller->update(f.in, f.out);
    const VectorN qdd = f.data.M_inv * (f.out.tau - f.data.c - f.data.g);
    f.qd += dt * qdd;
    f.q += dt * f.qd;
  }
  EXPECT_NEAR(f.q[0], sp.values[0], 1e-4);
  EXPECT_NEAR(f.q[1], sp.values[1], 1e-4);
  EXPECT_LT(f.qd.norm(), 1e-3);
  // And refuses goals it cannot honour, with a reason.
  sp.values[0] = 10;
  EXPECT_FALSE(c.controller->set_goal(sp, f.in, why));
  EXPECT_NE(std::string(why.text).find("outside the soft limits"), std::string::npos) << why.text;
  sp.num_values = 1;
  EXPECT_FALSE(c.controller->set_goal(sp, f.in, why));
  EXPECT_NE(std::string(why.text).find("expected 2"), std::string::npos) << why.text;
}

}  // namespace
}  // namespace torquelab::test
