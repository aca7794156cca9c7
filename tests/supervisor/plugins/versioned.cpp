// Test plugin `versioned`, built twice (TORQUELAB_TEST_VERSION 1 and 2) for the hot-reload
// test: holds its start pose and adds a constant TORQUELAB_TEST_VERSION N·m to joint 1, so the
// command shows which code runs.
#include "controllers/controller.h"

namespace {
using namespace torquelab;

class Versioned : public Controller {
 public:
  ControllerInfo info() const override {
    ControllerInfo info{"versioned", "v", {{"gain", 1, 0, 2, "1", "pose gain scale"}}};
    info.version += std::to_string(TORQUELAB_TEST_VERSION);
    return info;
  }
  void configure(const ControllerContext& ctx) override {
    K_ = Eigen::Map<const Eigen::VectorXd>(ctx.robot.config.stiffness.data(), ctx.num_joints);
    D_ = Eigen::Map<const Eigen::VectorXd>(ctx.robot.config.damping.data(), ctx.num_joints);
  }
  void start(const ControlInput& in) override { q0_ = in.q(); }
  void update(const ControlInput& in, ControlOutput& out) override {
    out.tau = in.model->g + in.params[0] * K_.cwiseProduct(q0_ - in.q()) - D_.cwiseProduct(in.qd());
    out.tau[0] += TORQUELAB_TEST_VERSION;
  }

 private:
  VectorN K_, D_, q0_;
};

}  // namespace

TORQUELAB_CONTROLLER(Versioned)
