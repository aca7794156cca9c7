// joint_pd: τ = K (q_d − q) + D (q̇_d − q̇) + g(q), K and D the robot.yaml gains times a scale.
// Joint goals move q_d along a quintic s(u) = 10u³ − 15u⁴ + 6u⁵ (zero velocity and
// acceleration at both ends) over the goal's duration. Starts holding the measured pose.
#include "controllers/controller.h"
#include "controllers/trajectory.h"

namespace {
using namespace torquelab;

class JointPd : public Controller {
 public:
  enum { kStiffnessScale, kDampingScale };
  ControllerInfo info() const override {
    return {"joint_pd",
            "1.0",
            {{"stiffness_scale", 1, 0, 3, "1", "multiplies robot.yaml gains.stiffness (K)"},
             {"damping_scale", 1, 0, 3, "1", "multiplies robot.yaml gains.damping (D)"}},
            kJointSpaceModelOnly};  // reads g only
  }
  void configure(const ControllerContext& ctx) override {
    K_ = Eigen::Map<const Eigen::VectorXd>(ctx.robot.config.stiffness.data(), ctx.num_joints);
    D_ = Eigen::Map<const Eigen::VectorXd>(ctx.robot.config.damping.data(), ctx.num_joints);
    goal_.configure(ctx.robot.config);
  }
  void start(const ControlInput& in) override { goal_.hold(in.q(), in.t); }
  bool set_goal(const Setpoint& sp, const ControlInput& in, Message& why) override { return goal_.set(sp, in.t, why); }
  void update(const ControlInput& in, ControlOutput& out) override {
    goal_.sample(in.t, q_d_, qd_d_);
    out.tau = in.params[kStiffnessScale] * K_.cwiseProduct(q_d_ - in.q()) +
              in.params[kDampingScale] * D_.cwiseProduct(qd_d_ - in.qd()) + in.model->g;
  }

 private:
  VectorN K_, D_, q_d_, qd_d_;
  JointGoal goal_;
};

}  // namespace

TORQUELAB_CONTROLLER(JointPd)
