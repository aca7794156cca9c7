// computed_torque: task-space feedback linearisation (docs/architecture.md §1); near a singularity or a
// joint-velocity limit the TaskGuard (controllers/task_guard.h) (slowed reference, damped Λ, bounded error)
//   F = Λ [ẍ_d + K e + D ė] + μ + p,   τ = Jᵀ F + Nᵀ (c + g − D_N q̇)
// e = [p_d − p; log(R_d Rᵀ)] in the base frame, restricted to the robot's task axes (all six,
// or position axes only: TaskSpace). With an exact model the closed loop is ë + D ė + K e = 0
// per task axis. On a redundant arm (n > m; Nᵀ = 0 otherwise) Jᵀ(μ + p) compensates only the
// task-space part of c + g: Nᵀ(c + g) adds the rest so the self-motion does not sag, and the
// null-space damping D_N keeps it from drifting; neither disturbs the task (Nᵀ is dynamically
// consistent).
// A command whose torque would change faster than robot.yaml's torque_rate_limit is met by a
// slower task acceleration (RateShaper), so the axes stay decoupled through a large step.
#include "controllers/friction.h"
#include "controllers/pose_goal.h"
#include "controllers/rate_shaper.h"
#include "controllers/task_guard.h"
#include "controllers/task_params.h"
#include "controllers/task_reference.h"
#include "controllers/task_torque.h"

namespace {
using namespace torquelab;

class ComputedTorque : public Controller {
 public:
  enum { kKPos, kDPos, kKRot, kDRot, kNullDamping, kFrictionComp };
  ControllerInfo info() const override {
    return {
        "computed_torque", "1.0",
        with_task_gains({{"null_damping", 2, 0, 50, "N*m*s/rad", "joint damping projected into the null space (n > m)"},
                         {"friction_comp", 1, 0, 1, "1",
                          "scale of the viscous friction compensation b*qd (robot.yaml viscous_friction; above 1 would "
                          "be negative damping)"}})};
  }
  void configure(const ControllerContext& ctx) override {
    load_viscous_friction(ctx, friction_);
    headroom_.configure(ctx);
    goal_.configure(ctx.robot, TaskSpace::from(ctx.robot.config, "computed_torque"));
    shaper_.configure(ctx);
  }
  void start(const ControlInput& in) override {
    goal_.hold(in.model->tip_position, in.model->tip_rotation, in.t);
    shaper_.reset();
  }
  bool set_goal(const Setpoint& sp, const ControlInput& in, Message& why) override { return goal_.set(sp, in.t, why); }
  void update(const ControlInput& in, ControlOutput& out) override {
    const ModelData& m = *in.model;
    const TaskGuard guard = TaskGuard::from(in.params);
    goal_.advance(in.t, guard.rate(m.q, m.qd, headroom_));  // slows near a joint-velocity limit
    goal_.sample(in.t, ref_);
    task_error(ref_, m, e_, edot_);
    guard.bound(e_);
    task_gains(in.params[kKPos], in.params[kDPos], in.params[kKRot], in.params[kDRot], K_, D_);
    goal_.task().select(ref_.accel + K_.cwiseProduct(e_) + D_.cwiseProduct(edot_), a_);
    // Null space (n > m): Jᵀ(μ + p) compensates only the task-space part of c + g; Nᵀ(c + g)
    // adds the rest, so the self-motion neither sags under gravity nor drifts, then is damped.
    tau0_ = m.c + m.g - in.params[kNullDamping] * m.qd;
    auto torque_at = [&](const VectorT& a, VectorN& tau) {
      task_torque(m, goal_.task(), guard, a, nullptr, tau0_, scratch_, tau);  // τ = Jᵀ F + Nᵀ τ₀
      add_viscous_friction(friction_, in.params[kFrictionComp], m, in.dt, tau);
    };
    torque_at(a_, out.tau);
    shaper_.shape(a_, out.tau, torque_at);  // within the torque-rate limit by a slower task acceleration
  }

 private:
  VectorN friction_;
  PoseGoal goal_;
  TaskReference ref_;
  Vector6 e_, edot_, K_, D_;
  VectorT a_;  // m: the task axes
  VectorN tau0_;
  JointHeadroom headroom_;
  TaskTorqueScratch scratch_;
  RateShaper shaper_;
};

}  // namespace

TORQUELAB_CONTROLLER(ComputedTorque)
