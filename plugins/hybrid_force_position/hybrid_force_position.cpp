// hybrid_force_position: hybrid force/position control in task coordinates (docs/architecture.md §1, lecture
// "Hybride Kraft-/Positionsregelung"). Task frame: base-frame axes at the tip (the table normal
// is base z). A WRENCH goal selects force axes (mask) and the desired wrench F_Rd the tool
// applies to the environment (pressing down 10 N on the table: fz = −10, mask z).
//
//   F   = Λ F_C + μ + p + (I − Λ) F_Rext [+ c_M F_Mext]   τ = Jᵀ F + Nᵀ (c + g − D_N q̇)
// on the robot's task axes (all six, or position axes only: TaskSpace; force axes among them).
//   F_M = ẍ_Md + D(ẋ_Md − ẋ_M) + K(x_Md − x_M)           motion axes   →  ẍ_M = F_M
//   F_R = F_Rd + K_F(Ḟ_Rd − Ḟ_Rext) [+ K_I ∫(F_Rd − F_Rext)] [− D_F ẋ_R]
//   F_C,R = F_Rext + (F_R − F_Rext) / m_F                   force axes    →  ẍ_R = (F_R − F_Rext) / m_F
//
// F_Rext is the wrench the tool exerts on the environment on the force axes, from the wrist
// F/T reading compensated for tool weight and bias (tared when the controller starts, in free
// air) and expressed at the tip in the task frame. Approach phase: after a WRENCH goal the
// force axes move toward the surface at `approach_speed` until |F_ext| on an axis exceeds
// `contact_threshold`; then that axis is force-controlled and F_Rd ramps from the measured value
// to the goal over `force_ramp`.
//
// Practical remedies, as named parameters (docs/architecture.md §1), and ON by default: the lecture's law
// (m_F = 1, D_F = 0, c_M = 0) chatters on a stiff surface at 1 kHz (on the simulated table,
// pressing for 10 N: 0 to 205 N for the whole press, 16 mm path error), which on a real arm
// hammers the tool into the surface. `lecture_law` = 1 runs the lecture's exact law (it
// overrides the three remedies; tests/controllers/test_hybrid.cpp shows what it does).
//   force_mass m_F = 10 kg: with the unit apparent mass of the lecture's form the contact mode
//     of a stiff surface is √k: the Hunt–Crossley table (E = 1e8) is k ≈ 1.8e5 N/m at 10 N, a
//     425 rad/s mode that a 1 kHz loop with a one-sample F/T lag cannot damp (it chatters and
//     bounces to > 100 N). m_F = 10 kg puts it at ≈ 135 rad/s.
//   force_damping D_F = 2000 N·s/m: damps that mode from the tip velocity J q̇ (ζ ≈ 0.75)
//     instead of from the differentiated F/T reading, which lags; K_F stays as the lecture's
//     force-rate term (0.004 s). Ḟ_ext is taken on F_ext after the force_cutoff_hz low-pass;
//     q̇ is the HAL's: the plant's exact one on the simulation; on CAN the master's estimate
//     from the encoder counts (can.yaml velocity_estimate; docs/can.md "Joint velocity": with
//     the shipped backward difference the press chatters, with the 40 Hz tracking observer it
//     does not).
//   motion_ext_comp c_M = 1: feeds the measured contact wrench forward on the motion axes while
//     a WRENCH goal is active. The lecture assumes a frictionless surface; the table's friction
//     (μ = 0.4 ⇒ 4 N at 10 N) otherwise bends the path by ~5 cm (and tilts the tool).
//   force_cutoff_hz = 30 Hz low-pass on F_ext: a real sensor's noise (0.1 N white, a few counts)
//     passed 100 Hz into the law's torque, p99 |Δτ| 0.33 N·m per cycle on the realistic plant; at
//     30 Hz 0.12 (ideal plant: 0.020 either way; the impact's peak 12.2 N instead of 10.6 N).
//     Measured with `torquelab experiment` + `summarize` on the iiwa14 press, F/T noise alone.
//   k_i = 10 /s: the integral of the force error, from contact on (clamped to ±50 N), takes out
//     what the model does not know: with k_i = 0 an unmodelled 1 kg payload's weight rested on the
//     table on top of the goal (23.5 N for 10 N, tests/controllers/test_robustness.cpp); with 10 /s
//     (a 0.1 s time constant, far below the 135 rad/s contact mode) the press holds 10.4–10.7 N
//     there, and on the ideal and realistic plants the force and the impact's peak are unchanged.
#include "controllers/friction.h"
#include "controllers/pose_goal.h"
#include "controllers/task_guard.h"
#include "controllers/task_params.h"
#include "controllers/task_reference.h"
#include "controllers/task_torque.h"
#include "controllers/trajectory.h"
#include "model/tool_load.h"

namespace {
using namespace torquelab;

class HybridForcePosition : public Controller {
 public:
  enum {
    kKPos,
    kDPos,
    kKRot,
    kDRot,
    kKF,
    kKI,
    kCutoff,
    kApproach,
    kThreshold,
    kRamp,
    kNullDamping,
    kFrictionComp,
    kForceMass,
    kForceDamping,
    kMotionComp,
    kLectureLaw
  };
  ControllerInfo info() const override {
    return {
        "hybrid_force_position", "1.0",
        with_task_gains(
            {{"k_f", 0.004, 0, 0.1, "s", "K_F, force-rate gain"},
             {"k_i", 10, 0, 200, "1/s", "integral gain on the force error (0 = off)"},
             {"force_cutoff_hz", 30, 0, 500, "Hz", "first-order low-pass on F_ext (0 = off)"},
             {"approach_speed", 0.02, 0.001, 0.1, "m/s", "approach speed along the force axes"},
             {"contact_threshold", 1.0, 0.1, 50, "N", "|F_ext| on a force axis that means contact"},
             {"force_ramp", 0.5, 0, 5, "s", "time to ramp F_Rd from contact to the goal"},
             {"null_damping", 2, 0, 50, "N*m*s/rad", "joint damping projected into the null space (n > m)"},
             {"friction_comp", 1, 0, 1, "1",
              "scale of the viscous friction compensation b*qd (robot.yaml viscous_friction; above 1 would be negative "
              "damping)"},
             {"force_mass", 10, 0.1, 100, "kg", "m_F: force axes follow x_R'' = (F_R - F_ext)/m_F (lecture's law: 1)"},
             {"force_damping", 2000, 0, 10000, "N*s/m",
              "D_F: velocity damping on the force axes, F_R -= D_F x_R' (lecture's law: 0)"},
             {"motion_ext_comp", 1, 0, 1, "1",
              "share of the measured F_ext added on the motion axes (surface friction; lecture's law: 0)"},
             {"lecture_law", 0, 0, 1, "1",
              "1 = the lecture's exact law: force_mass 1, force_damping 0, motion_ext_comp 0 (chatters on a stiff "
              "surface)"}}),
        kNeedFtSensor};
  }

  void configure(const ControllerContext& ctx) override {
    load_viscous_friction(ctx, friction_);
    headroom_.configure(ctx);
    // Without a sensor the plugin stays loaded but unconfigured: the supervisor refuses every
    // switch to it by its needs (kNeedFtSensor) with a message naming the robot, which a
    // refused load ("no controller named ...") would not.
    if (!ctx.has_ft_sensor) return;
    task_ = TaskSpace::from(ctx.robot.config, "hybrid_force_position");
    goal_.configure(ctx.robot, task_);
    tool_ = ToolLoad::from_robot(ctx.robot);
  }

  void start(const ControlInput& in) override {
    goal_.hold(in.model->tip_position, in.model->tip_rotation, in.t);
    mask_ = 0;
    in_contact_ = 0;
    F_d_.setZero();
    integral_.setZero();
    raw_external(in, bias_);  // tare: the controller starts in free air
    F_ext_.setZero();
    F_ext_prev_.setZero();
  }

  bool set_goal(const Setpoint& sp, const ControlInput& in, Message& why) override {
    if (sp.kind != Setpoint::Kind::Wrench) {
      if (!goal_.set(sp, in.t, why)) return false;
      return true;
    }
    if (sp.num_values != 6) return why.set("wrench goal has %d values, expected 6", sp.num_values), false;
    for (int i = 0; i < 6; ++i)
      if (!std::isfinite(sp.values[i])) return why.set("wrench goal value %d is not finite", i), false;
    if (sp.force_mask == 0) return why.set("wrench goal selects no force axis (mask 0)"), false;
    if (sp.force_mask & ~0x3f)
      return why.set("wrench goal mask 0x%x has bits beyond the 6 task axes", sp.force_mask), false;
    uint8_t declared = 0;
    for (int i = 0; i < task_.m; ++i) declared |= 1 << task_.axes[i];
    if (sp.force_mask & ~declared)
      return why.set("wrench goal mask 0x%x selects an axis that is not a task axis (the task axes: %s)", sp.force_mask,
                     task_.label),
             false;
    for (int i = 0; i < 6; ++i)
      if ((sp.force_mask >> i & 1) && std::abs(sp.values[i]) < 1e-6)
        return why.set("force axis %d has a zero goal: the approach direction is undefined", i), false;
    target_ = Eigen::Map<const Vector6>(sp.values.data());
    mask_ = sp.force_mask;
    in_contact_ = 0;
    integral_.setZero();
    // Approach: hold the current reference on the force axes and move them toward the surface.
    goal_.sample(in.t, ref_);
    approach_p_ = ref_.p;
    approach_t0_ = in.t;
    return true;
  }

  void update(const ControlInput& in, ControlOutput& out) override {
    const ModelData& m = *in.model;
    const auto& k = in.params;
    // F_ext (tool on environment, at the tip, base axes), tared and low-passed; its rate.
    raw_external(in, F_raw_);
    F_raw_ -= bias_;
    const double a = k[kCutoff] > 0 ? in.dt / (in.dt + 1.0 / (2 * M_PI * k[kCutoff])) : 1.0;
    F_ext_prev_ = F_ext_;
    F_ext_ += a * (F_raw_ - F_ext_);
    const Vector6 F_ext_rate = (F_ext_ - F_ext_prev_) / in.dt;

    const TaskGuard guard = TaskGuard::from(in.params);
    goal_.advance(in.t, guard.rate(m.q, m.qd, headroom_));
    goal_.sample(in.t, ref_);
    for (int i = 0; i < 3; ++i)  // approach: force axes still under motion control, moving to the surface
      if ((mask_ >> i & 1) && !(in_contact_ >> i & 1)) {
        const double dir = target_[i] > 0 ? 1.0 : -1.0;
        ref_.p[i] = approach_p_[i] + dir * k[kApproach] * (in.t - approach_t0_);
        ref_.twist[i] = dir * k[kApproach];
        ref_.accel[i] = 0;
      }
    for (int i = 0; i < 6; ++i)
      if ((mask_ >> i & 1) && !(in_contact_ >> i & 1) && std::abs(F_ext_[i]) >= k[kThreshold]) {
        in_contact_ |= 1 << i;
        contact_F_[i] = F_ext_[i];
        contact_t_[i] = in.t;
      }
    task_error(ref_, m, e_, edot_);
    guard.bound(e_);
    task_gains(k[kKPos], k[kDPos], k[kKRot], k[kDRot], K_, D_);
    F_C_ = ref_.accel + K_.cwiseProduct(e_) + D_.cwiseProduct(edot_);  // F_M on every axis first
    F_Rext_.setZero();
    F_Mext_.setZero();
    const bool lecture = k[kLectureLaw] >= 0.5;
    const double force_mass = lecture ? 1.0 : k[kForceMass], force_damping = lecture ? 0.0 : k[kForceDamping],
                 motion_comp = lecture ? 0.0 : k[kMotionComp];
    for (int i = 0; i < 6; ++i) {
      if (!(in_contact_ >> i & 1)) {
        // Motion axis: with motion_ext_comp = 1 the measured contact wrench (surface friction)
        // is fed forward, so ẍ_M = F_M holds on a surface that is not frictionless.
        if (mask_) F_Mext_[i] = motion_comp * F_ext_[i];
        continue;
      }
      // F_Rd ramps from the contact value to the goal along the quintic.
      const double T = k[kRamp];
      const double u = T > 0 ? (in.t - contact_t_[i]) / T : 1.0;
      const QuinticScaling s = quintic(u);
      const double F_d = contact_F_[i] + s.s * (target_[i] - contact_F_[i]);
      const double F_d_rate = (T > 0 && u < 1) ? s.ds_du / T * (target_[i] - contact_F_[i]) : 0.0;
      integral_[i] += k[kKI] * (F_d - F_ext_[i]) * in.dt;
      integral_[i] = std::clamp(integral_[i], -50.0, 50.0);
      const double F_R = F_d + k[kKF] * (F_d_rate - F_ext_rate[i]) + integral_[i] - force_damping * m.tip_twist[i];
      // ẍ_R = (F_R − F_ext) / m_F: F_C − F_ext is the commanded acceleration on this axis.
      F_C_[i] = F_ext_[i] + (F_R - F_ext_[i]) / force_mass;
      F_Rext_[i] = F_ext_[i];
    }
    // F = Λ F_C + μ + p + (I − Λ) F_Rext [+ F_Mext], on the declared task axes: Λ (F_C − F_Rext)
    // + μ + p + (F_Rext + F_Mext). Null space (n > m): Jᵀ(μ + p) compensates only the task-space
    // part of c + g; Nᵀ(c + g) adds the rest, so the self-motion neither sags nor drifts, then
    // is damped. τ = Jᵀ F + Nᵀ τ₀ (task_torque: damped near a singularity).
    task_.select(F_C_ - F_Rext_, a_);
    task_.select(F_Rext_ + F_Mext_, F_);
    tau0_ = m.c + m.g - k[kNullDamping] * m.qd;
    task_torque(m, task_, guard, a_, &F_, tau0_, scratch_, out.tau);
    tau_ext_.noalias() = m.J.transpose() * F_ext_;  // the contact's load on the joints
    add_viscous_friction(friction_, in.params[kFrictionComp], m, in.dt, out.tau, &tau_ext_);
  }

 private:
  VectorN friction_, tau_ext_;
  // Wrench the tool exerts on the environment, at the tip, base axes, before tare: the
  // sensor reading minus the tool's weight (static compensation), negated, shifted, rotated.
  void raw_external(const ControlInput& in, Vector6& F) const {
    const Matrix3d R_s = tool_.sensor_rotation(in.model->tip_rotation);
    const Vector6 c = tool_.contact_at_sensor(in.ft->wrench, R_s);             // environment on tool, sensor frame
    const Vector3d t_tip = c.tail<3>() - tool_.tip_sensor.cross(c.head<3>());  // about the tip
    F << -(R_s * c.head<3>()), -(R_s * t_tip);
  }

  PoseGoal goal_;
  TaskReference ref_;
  ToolLoad tool_;
  Vector3d approach_p_ = Vector3d::Zero();
  double approach_t0_ = 0;
  uint8_t mask_ = 0, in_contact_ = 0;
  Vector6 target_ = Vector6::Zero(), F_d_, integral_, bias_, F_raw_, F_ext_, F_ext_prev_, contact_F_, contact_t_;
  Vector6 e_, edot_, K_, D_, F_C_, F_Rext_, F_Mext_;
  VectorT a_, F_;  // m: the task axes
  TaskSpace task_;
  VectorN tau0_;
  JointHeadroom headroom_;
  TaskTorqueScratch scratch_;
};

}  // namespace

TORQUELAB_CONTROLLER(HybridForcePosition)
