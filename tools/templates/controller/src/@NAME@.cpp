// @NAME@: joint-space computed torque (docs/architecture.md §1 of torquelab, in joint coordinates):
//   τ = M(q) (Kp (q_d − q) + Kd (q̇_d − q̇)) + c(q, q̇) + g(q),   Kp = ω², Kd = 2ζω
// On an exact model every joint's error obeys ë + 2ζω ė + ω² e = 0, whatever the arm's pose.
// Joint goals move q_d along a quintic over the goal's duration (q̈_d is taken as 0).
//
// The life cycle (torquelab/controllers/controller.h says what each call may and may not do):
//   info()       name, version, the parameters `torquelab param @NAME@ KEY VALUE` can change
//   configure()  once, off the control path: size every buffer here (update() must not allocate)
//   start()      before taking over: hold the measured pose, so the first torque is the arm's own
//   update()     every cycle (1 kHz): no allocation, no I/O, no lock; a throw or a NaN makes the
//                supervisor fall back to `hold`
//   set_goal()   `torquelab goal joint ...`: accept, or refuse with a reason
//   stop()       after another controller took over
#include "controllers/controller.h"
#include "controllers/trajectory.h"

namespace {
using namespace torquelab;

class @CLASS@ : public Controller {
 public:
  enum { kOmega, kZeta };
  ControllerInfo info() const override {
    return {"@NAME@",
            "0.1.0",
            {{"omega", 10, 1, 40, "rad/s", "closed-loop natural frequency"},
             {"zeta", 1, 0.3, 2, "1", "closed-loop damping ratio"}}};
  }
  void configure(const ControllerContext& ctx) override {
    goal_.configure(ctx.robot.config);
    const int n = ctx.num_joints;
    q_d_.resize(n), qd_d_.resize(n), qdd_.resize(n);
  }
  void start(const ControlInput& in) override { goal_.hold(in.q(), in.t); }
  bool set_goal(const Setpoint& sp, const ControlInput& in, Message& why) override { return goal_.set(sp, in.t, why); }
  void update(const ControlInput& in, ControlOutput& out) override {
    const double w = in.params[kOmega], z = in.params[kZeta];
    goal_.sample(in.t, q_d_, qd_d_);
    qdd_ = w * w * (q_d_ - in.q()) + 2 * z * w * (qd_d_ - in.qd());
    out.tau.noalias() = in.model->M * qdd_;
    out.tau += in.model->c + in.model->g;
  }

 private:
  JointGoal goal_;
  VectorN q_d_, qd_d_, qdd_;
};

}  // namespace

TORQUELAB_CONTROLLER(@CLASS@)
