#include "controllers/supervisor/hold.h"

namespace torquelab::supervisor {

ControllerInfo HoldController::info() const {
  return {
      "hold",
      "builtin-1",
      {{"stiffness_scale", 0.5, 0, 1, "1", "multiplies robot.yaml gains.stiffness about the pose where hold took over"},
       {"damping_scale", 1, 0.1, 3, "1", "multiplies robot.yaml gains.damping"}},
      kJointSpaceModelOnly};  // reads g only
}

void HoldController::configure(const ControllerContext& ctx) {
  const int n = ctx.num_joints;
  K_ = Eigen::Map<const Eigen::VectorXd>(ctx.robot.config.stiffness.data(), n);
  D_ = Eigen::Map<const Eigen::VectorXd>(ctx.robot.config.damping.data(), n);
  q0_.setZero(n);
}

void HoldController::start(const ControlInput& in) { q0_ = in.q(); }

void HoldController::update(const ControlInput& in, ControlOutput& out) {
  out.tau = in.model->g + in.params[kStiffnessScale] * K_.cwiseProduct(q0_ - in.q()) -
            in.params[kDampingScale] * D_.cwiseProduct(in.qd());
}

bool HoldController::set_goal(const Setpoint&, const ControlInput&, Message& why) {
  why.set("hold takes no set-points: switch to a controller first (torquelab switch NAME)");
  return false;
}

}  // namespace torquelab::supervisor
