// nullspace: task-space control of a redundant arm plus a posture in its null space (task axes:
// all six, or position axes only — TaskSpace)
//   τ = Jᵀ F_task + Nᵀ τ₀,  F_task = Λ [ẍ_d + K e + D ė] + μ + p,
//   τ₀ = c + g + K_P (q_P − q) − D_P q̇ (+ joint-limit avoidance: a push away from limits inside
//   `limit_zone`), Nᵀ = I − Jᵀ J̄ᵀ with J̄ = M⁻¹ Jᵀ Λ (docs/architecture.md §1): τ₀ causes no tip
//   acceleration. Posture goals (POSTURE) move q_P along the quintic; pose goals move the tip.
//   tests/controllers builds this file a second time with TORQUELAB_NULLSPACE_MOORE_PENROSE, as
//   the plugin `nullspace_moore_penrose`: the same law with the Moore–Penrose projector in place
//   of Nᵀ (tests/support/moore_penrose.h), to show that it disturbs the task. Never shipped.
#include "controllers/friction.h"
#include "controllers/pose_goal.h"
#include "controllers/task_guard.h"
#include "controllers/task_params.h"
#include "controllers/task_reference.h"
#include "controllers/task_torque.h"
#include "controllers/trajectory.h"
#ifdef TORQUELAB_NULLSPACE_MOORE_PENROSE
#include "support/moore_penrose.h"
#endif

namespace {
using namespace torquelab;

class Nullspace : public Controller {
 public:
  enum { kKPos, kDPos, kKRot, kDRot, kKPosture, kDPosture, kLimitGain, kLimitZone, kFrictionComp };
  ControllerInfo info() const override {
    return {
#ifdef TORQUELAB_NULLSPACE_MOORE_PENROSE
        "nullspace_moore_penrose", "1.0",
#else
        "nullspace", "1.0",
#endif
        with_task_gains({{"k_posture", 50, 0, 1000, "N*m/rad", "posture stiffness K_P"},
                         {"d_posture", 10, 0, 200, "N*m*s/rad", "posture damping D_P"},
                         {"limit_gain", 0, 0, 1000, "N*m/rad", "joint-limit avoidance stiffness (0 = off)"},
                         {"limit_zone", 0.2, 0.01, 1, "rad", "distance from the soft limit where avoidance starts"},
                         {"friction_comp", 1, 0, 1, "1",
                          "scale of the viscous friction compensation b*qd (robot.yaml viscous_friction; above 1 would "
                          "be negative damping)"}}),
        kNeedRedundant};
  }
  void configure(const ControllerContext& ctx) override {
    load_viscous_friction(ctx, friction_);
    headroom_.configure(ctx);
    pose_.configure(ctx.robot, TaskSpace::from(ctx.robot.config, "nullspace"));
    posture_.configure(ctx.robot.config);
    const int n = ctx.num_joints;
    lo_.resize(n), hi_.resize(n), q_p_.resize(n), qd_p_.resize(n), tau0_.resize(n);
#ifdef TORQUELAB_NULLSPACE_MOORE_PENROSE
    N_mp_.resize(n, n);
#endif
    for (int i = 0; i < n; ++i) {
      lo_[i] = ctx.robot.config.joints[i].position_min + ctx.robot.config.soft_limit_margin;
      hi_[i] = ctx.robot.config.joints[i].position_max - ctx.robot.config.soft_limit_margin;
    }
  }
  void start(const ControlInput& in) override {
    pose_.hold(in.model->tip_position, in.model->tip_rotation, in.t);
    posture_.hold(in.q(), in.t);
  }
  bool set_goal(const Setpoint& sp, const ControlInput& in, Message& why) override {
    if (sp.kind != Setpoint::Kind::Posture) return pose_.set(sp, in.t, why);
    Setpoint joint = sp;
    joint.kind = Setpoint::Kind::Joint;
    return posture_.set(joint, in.t, why);
  }
  void update(const ControlInput& in, ControlOutput& out) override {
    const ModelData& m = *in.model;
    const auto& k = in.params;
    const TaskGuard guard = TaskGuard::from(in.params);
    pose_.advance(in.t, guard.rate(m.q, m.qd, headroom_));
    pose_.sample(in.t, ref_);
    task_error(ref_, m, e_, edot_);
    guard.bound(e_);
    task_gains(k[kKPos], k[kDPos], k[kKRot], k[kDRot], K_, D_);
    pose_.task().select(ref_.accel + K_.cwiseProduct(e_) + D_.cwiseProduct(edot_), a_);

    posture_.sample(in.t, q_p_, qd_p_);
    // τ₀ = c + g (the null-space part Jᵀ(μ + p) leaves out) + the posture PD.
    tau0_ = m.c + m.g + k[kKPosture] * (q_p_ - m.q) + k[kDPosture] * (qd_p_ - m.qd);
    if (k[kLimitGain] > 0)
      for (int i = 0; i < tau0_.size(); ++i) {
        const double zone = k[kLimitZone];
        if (m.q[i] < lo_[i] + zone) tau0_[i] += k[kLimitGain] * (lo_[i] + zone - m.q[i]);
        if (m.q[i] > hi_[i] - zone) tau0_[i] -= k[kLimitGain] * (m.q[i] - (hi_[i] - zone));
      }
#ifdef TORQUELAB_NULLSPACE_MOORE_PENROSE  // the law with the Moore–Penrose projector, undamped
    F_.noalias() = m.task_inertia * a_;
    F_ += m.task_coriolis + m.task_gravity;
    out.tau.noalias() = m.J_task.transpose() * F_;
    moore_penrose_projector(m, N_mp_);
    out.tau.noalias() += N_mp_ * tau0_;
#else
    task_torque(m, pose_.task(), guard, a_, nullptr, tau0_, scratch_, out.tau);  // τ = Jᵀ F_task + Nᵀ τ₀
#endif
    add_viscous_friction(friction_, in.params[kFrictionComp], m, in.dt, out.tau);
  }

 private:
  VectorN friction_;
  PoseGoal pose_;
  JointGoal posture_;
  TaskReference ref_;
  Vector6 e_, edot_, K_, D_;
  VectorT a_, F_;  // m: the task axes
  VectorN lo_, hi_, q_p_, qd_p_, tau0_;
  JointHeadroom headroom_;
  TaskTorqueScratch scratch_;
#ifdef TORQUELAB_NULLSPACE_MOORE_PENROSE
  MatrixN N_mp_;
#endif
};

}  // namespace

TORQUELAB_CONTROLLER(Nullspace)
