// Shared task-space control math for the controller plugins (header-only, allocation-free on
// the control path). docs/architecture.md: position error in the base frame, orientation error on SO(3)
// (axis-angle of R_d Rᵀ, never subtracted Euler angles), RPY only as a set-point coordinate
// with the β = ±90° singularity refused.
#pragma once

#include <algorithm>
#include <cmath>
#include <span>

#include "controllers/controller.h"
#include "controllers/trajectory.h"

namespace torquelab {

using Eigen::Matrix3d;
using Eigen::Vector3d;

/// d²s/du² of the quintic s(u) = 10u³ − 15u⁴ + 6u⁵ (u clamped to [0, 1]).
inline double quintic_accel(double u) {
  if (u <= 0 || u >= 1) return 0;
  return 60 * u - 180 * u * u + 120 * u * u * u;
}

/// log: SO(3) → so(3) as a 3-vector (axis × angle, angle in [0, π]).
inline Vector3d rotation_log(const Matrix3d& R) {
  const Eigen::AngleAxisd aa(R);
  return aa.angle() * aa.axis();
}
inline Matrix3d rotation_exp(const Vector3d& w) {
  const double a = w.norm();
  return a < 1e-15 ? Matrix3d::Identity() : Eigen::AngleAxisd(a, w / a).toRotationMatrix();
}

/// Where the tip should be at one instant: pose, twist [v; ω] and acceleration [a; α], base frame.
struct TaskReference {
  Vector3d p = Vector3d::Zero();
  Matrix3d R = Matrix3d::Identity();
  Vector6 twist = Vector6::Zero();
  Vector6 accel = Vector6::Zero();
};

/// Task error e = [p_d − p; log(R_d Rᵀ)] and its rate ė = [v_d − v; ω_d − ω] (base frame).
/// For a rotation error about a fixed axis, ė is exactly d/dt of the SO(3) error.
inline void task_error(const TaskReference& ref, const ModelData& m, Vector6& e, Vector6& edot) {
  e.head<3>() = ref.p - m.tip_position;
  e.tail<3>() = rotation_log(ref.R * m.tip_rotation.transpose());
  edot = ref.twist - m.tip_twist;
}

/// Reach of the arm: a sphere about the shoulder the tip cannot leave.
struct Workspace {
  Vector3d centre = Vector3d::Zero();
  double radius = 0;
  /// From the model: centre = origin of the second joint's frame... approximated by the
  /// tip position of the stretched arm; radius = distance to the stretched-arm tip. Call in configure().
  void configure(const RobotDescription& robot) {
    Model local(robot);
    ModelData d = local.make_data();
    const int n = robot.config.num_joints();
    local.compute_kinematics(VectorN::Zero(n), VectorN::Zero(n), d);
    const Vector3d stretched = d.tip_position;
    // The shoulder: where the first joint's axis meets the second joint (frame of link 1's
    // child), unless the first two axes are parallel (a planar arm): then the first joint.
    std::string shoulder = robot.joints[robot.actuated[0]].child;
    if (n >= 2) {
      const JointSpec& j1 = robot.joints[robot.actuated[0]];
      const JointSpec& j2 = robot.joints[robot.actuated[1]];
      const Vector3d a1 =
          local.frame_pose(VectorN::Zero(n), j1.child).linear() * Vector3d(j1.axis[0], j1.axis[1], j1.axis[2]);
      const Vector3d a2 =
          local.frame_pose(VectorN::Zero(n), j2.child).linear() * Vector3d(j2.axis[0], j2.axis[1], j2.axis[2]);
      if (a1.cross(a2).norm() > 1e-9) shoulder = j2.child;
    }
    centre = local.frame_pose(VectorN::Zero(n), shoulder).translation();
    radius = (stretched - centre).norm();
  }
  bool contains(const Vector3d& p, double margin = 0.98) const { return (p - centre).norm() <= margin * radius; }
};

/// The task space a robot declares (robot.yaml task_axes: rows of [v; ω], m ≤ n), as the
/// task-space plugins use it. Two kinds: all six axes (pose goals with a quaternion or RPY
/// orientation), or a subset of the position axes x, y, z (goals give the values of those axes,
/// in their order; orientation is no task, so it has no error). A plugin computes its law on the
/// six axes and keeps the declared rows: with per-axis gains that is the law on the subset.
struct TaskSpace {
  int m = 6;
  std::array<int, 6> axes{0, 1, 2, 3, 4, 5};
  bool full = true;                        // all six axes
  char label[32] = "x, y, z, rx, ry, rz";  // the declared axes by name (no allocation when refusing)
  /// From the robot's task_axes; throws std::runtime_error naming `plugin` and the axes when
  /// they are neither all six nor position-only.
  static TaskSpace from(const RobotConfig& c, const char* plugin) {
    TaskSpace t;
    t.m = static_cast<int>(c.task_axes.size());
    bool position_only = true;
    for (int i = 0; i < t.m; ++i) {
      t.axes[i] = c.task_axes[i];
      position_only = position_only && c.task_axes[i] < 3;
    }
    t.full = t.m == 6;
    std::snprintf(t.label, sizeof t.label, "%s", t.names().c_str());
    if (!t.full && !position_only)
      throw std::runtime_error(std::string(plugin) +
                               " needs task_axes of all six axes or of position axes only (x, y, z); robot '" + c.name +
                               "' declares " + t.names());
    return t;
  }
  /// "x, y" — the declared axes by name.
  std::string names() const {
    static const char* n[] = {"x", "y", "z", "rx", "ry", "rz"};
    std::string s;
    for (int i = 0; i < m; ++i) s += std::string(i ? ", " : "") + n[axes[i]];
    return s;
  }
  /// The declared rows of a six-axis vector.
  void select(const Vector6& v, VectorT& out) const {
    out.resize(m);
    for (int i = 0; i < m; ++i) out[i] = v[axes[i]];
  }
};

/// A pose goal interpolated along the quintic: position on a straight line, orientation by
/// rotation about the fixed axis of R_1 R_0ᵀ (both in the base frame). Duration 0 = a step
/// (streamed poses: one per cycle). On a position-only task space the goal holds the values of
/// the declared axes; the other coordinates keep the current reference.
class PoseGoal {
 public:
  void configure(const RobotDescription& robot, const TaskSpace& task = {}) {
    workspace_.configure(robot);
    task_ = task;
  }
  const TaskSpace& task() const { return task_; }
  const Workspace& workspace() const { return workspace_; }

  void hold(const Vector3d& p, const Matrix3d& R, double t) {
    p0_ = p1_ = p;
    R0_ = R1_ = R;
    rot_.setZero();
    t0_ = t;
    T_ = 0;
    local_t_ = last_t_ = t;
    rate_ = 1;
    rate_dot_ = 0;
  }
  /// The reference runs on its own clock, which advances at a rate r ∈ [0, 1] times the state's
  /// time (1: the goal's own timing; the plugins slow it near a joint limit: TaskGuard). r follows
  /// `target` at a bounded slew — down within 0.15 s, up over 0.5 s — so slowing cannot set up a
  /// limit cycle with the joint velocity it reacts to. The sampled twist is r ẋ_d and the
  /// acceleration r² ẍ_d + ṙ ẋ_d (chain rule), so the reference stays consistent.
  void advance(double t, double target) {
    const double dt = t - last_t_;
    local_t_ = local_time(t);
    last_t_ = t;
    if (!(dt > 0)) return;
    const double r = std::clamp(std::clamp(target, 0.0, 1.0), rate_ - dt / 0.15, rate_ + dt / 0.5);
    rate_dot_ = (r - rate_) / dt;
    rate_ = r;
  }
  /// Six axes: POSE [x y z qw qx qy qz] or POSE_RPY [x y z roll pitch yaw]; position-only: POSE
  /// with the declared axes' values. Starts from the current reference. Refuses a wrong value
  /// count (naming the axes), a non-unit quaternion, β = ±90°, a position outside the workspace.
  bool set(const Setpoint& sp, double t, Message& why) {
    if (sp.kind != Setpoint::Kind::Pose && sp.kind != Setpoint::Kind::PoseRpy)
      return why.set("expected a pose goal"), false;
    if (!std::isfinite(sp.duration) || sp.duration < 0)
      return why.set("goal duration %g s is not a finite non-negative number", sp.duration), false;
    TaskReference now;
    sample(t, now);
    const double start = local_time(t);
    Vector3d p = now.p;
    Matrix3d R = now.R;
    if (!task_.full) {
      if (sp.kind != Setpoint::Kind::Pose || sp.num_values != task_.m)
        return why.set("pose goal has %d values%s, expected %d: the task axes %s (no orientation)", sp.num_values,
                       sp.kind == Setpoint::Kind::PoseRpy ? " with RPY" : "", task_.m, task_.label),
               false;
      for (int i = 0; i < task_.m; ++i) {
        if (!std::isfinite(sp.values[i])) return why.set("pose goal value %d is not finite", i), false;
        p[task_.axes[i]] = sp.values[i];
      }
    } else if (!parse_full(sp, p, R, why)) {
      return false;
    }
    if (!workspace_.contains(p))
      return why.set(
                 "goal position (%.3f, %.3f, %.3f) m is outside the workspace (%.3f m from the shoulder, "
                 "reach %.3f m)",
                 p.x(), p.y(), p.z(), (p - workspace_.centre).norm(), workspace_.radius),
             false;
    p0_ = now.p;
    R0_ = now.R;
    p1_ = p;
    R1_ = R;
    rot_ = rotation_log(R1_ * R0_.transpose());
    t0_ = local_t_ = start;
    last_t_ = t;
    T_ = sp.duration;
    return true;
  }
  void sample(double t_state, TaskReference& ref) const {
    const double t = local_time(t_state);
    if (T_ <= 0 || t >= t0_ + T_) {
      ref.p = p1_;
      ref.R = R1_;
      ref.twist.setZero();
      ref.accel.setZero();
      return;
    }
    const double u = (t - t0_) / T_;
    const QuinticScaling s = quintic(u);
    const double sd = s.ds_du / T_, sdd = quintic_accel(u) / (T_ * T_);
    const Vector3d dp = p1_ - p0_;
    ref.p = p0_ + s.s * dp;
    ref.R = rotation_exp(s.s * rot_) * R0_;
    ref.twist << rate_ * sd * dp, rate_ * sd * rot_;
    const double a = rate_ * rate_ * sdd + rate_dot_ * sd;
    ref.accel << a * dp, a * rot_;
  }
  bool finished(double t) const { return local_time(t) >= t0_ + T_; }

 private:
  /// POSE [x y z qw qx qy qz] or POSE_RPY [x y z roll pitch yaw] of the six-axis task space.
  static bool parse_full(const Setpoint& sp, Vector3d& p, Matrix3d& R, Message& why) {
    const int want = sp.kind == Setpoint::Kind::Pose ? 7 : 6;
    if (sp.num_values != want) return why.set("pose goal has %d values, expected %d", sp.num_values, want), false;
    for (int i = 0; i < want; ++i)
      if (!std::isfinite(sp.values[i])) return why.set("pose goal value %d is not finite", i), false;
    p = Vector3d(sp.values[0], sp.values[1], sp.values[2]);
    if (sp.kind == Setpoint::Kind::Pose) {
      Eigen::Quaterniond q(sp.values[3], sp.values[4], sp.values[5], sp.values[6]);
      if (std::abs(q.norm() - 1) > 1e-3)
        return why.set("quaternion (w x y z) has norm %.4f, expected a unit quaternion", q.norm()), false;
      R = q.normalized().toRotationMatrix();
      return true;
    }
    const Vector3d rpy(sp.values[3], sp.values[4], sp.values[5]);
    Matrix3d J_R;
    if (!rpy_rate_map(rpy, J_R, 1e-3))
      return why.set(
                 "RPY goal with pitch %.4f rad is at the RPY singularity (pitch = ±90°): "
                 "give the orientation as a quaternion",
                 rpy[1]),
             false;
    R = rotation_from_rpy(rpy);
    return true;
  }

  double local_time(double t) const { return local_t_ + rate_ * (t - last_t_); }

  TaskSpace task_;
  Workspace workspace_;
  double local_t_ = 0, last_t_ = 0, rate_ = 1, rate_dot_ = 0;  // the reference clock (advance)
  Vector3d p0_ = Vector3d::Zero(), p1_ = Vector3d::Zero(), rot_ = Vector3d::Zero();
  Matrix3d R0_ = Matrix3d::Identity(), R1_ = Matrix3d::Identity();
  double t0_ = 0, T_ = 0;
};

/// Torque that cancels the modelled joint viscous friction b q̇ (robot.yaml viscous_friction),
/// scaled by the plugin's `friction_comp` parameter (0 = the theory's law unchanged).
/// Matters most on the task's orientation axes: the wrist joints' inertia is tiny, so even
/// 0.5 N·m·s/rad is a large unmodelled force there.
inline void load_viscous_friction(const ControllerContext& ctx, VectorN& b) {
  b = Eigen::Map<const Eigen::VectorXd>(ctx.robot.config.viscous_friction.data(), ctx.num_joints);
}

/// Adds the modelled joint viscous friction b q̇ to the law's torque τ, scaled by `scale`
/// (the plugins' `friction_comp`), averaged over the coming hold interval: the drive holds τ
/// for dt while the plant's damper acts on the continuous q̇(t) ≈ q̇ + q̈ t, so the torque that
/// cancels it on average is b (q̇ + ½ dt q̈), with q̈ = M⁻¹(τ − c − g) the acceleration the law
/// commands (friction cancelled). Without the lead the mismatch b q̈ dt/2 on the light wrist
/// joints bends a 0.3 rad orientation step by ~2 % into the other axes. Allocation-free.
/// In contact, pass the measured τ_ext = Jᵀ F_ext (F_ext: the wrench the tool applies to the
/// environment, so the plant feels −τ_ext): then q̈ = M⁻¹(τ − τ_ext − c − g).
inline void add_viscous_friction(const VectorN& b, double scale, const ModelData& m, double dt, VectorN& tau,
                                 const VectorN* tau_ext = nullptr) {
  if (scale == 0) return;
  VectorN net = tau - m.c - m.g;  // fixed capacity: no heap
  if (tau_ext) net -= *tau_ext;
  VectorN qdd(tau.size());
  qdd.noalias() = m.M_inv * net;
  tau += scale * b.cwiseProduct(m.qd + 0.5 * dt * qdd);
}

/// The task-space PD gains every task-space plugin declares first (parameter indices 0–3:
/// k_pos, d_pos, k_rot, d_rot), followed by the plugin's own `more`, followed by the
/// TaskGuard's five (declared last: TaskGuard::from reads them from the end).
inline std::vector<ParamSpec> with_task_gains(std::vector<ParamSpec> more) {
  std::vector<ParamSpec> p = {{"k_pos", 100, 0, 2500, "1/s^2", "K, position axes"},
                              {"d_pos", 20, 0, 100, "1/s", "D, position axes"},
                              {"k_rot", 100, 0, 2500, "1/s^2", "K, orientation axes"},
                              {"d_rot", 20, 0, 100, "1/s", "D, orientation axes"}};
  p.insert(p.end(), more.begin(), more.end());
  p.push_back({"slow_down_at", 0.75, 0.1, 1, "1",
               "share of a joint's velocity limit where the task reference starts slowing (stops at +0.2; 1 = off)"});
  p.push_back({"singular_margin", 0.05, 0, 1, "1",
               "smallest singular value of J_task below which the task inertia is damped (0 = never)"});
  p.push_back(
      {"max_task_mass", 200, 1, 1e4, "kg", "bound of the damped task inertia at the singularity itself (1/lambda^2)"});
  p.push_back({"max_error_pos", 0.1, 0.001, 10, "m", "bound of the position error the law acts on"});
  p.push_back({"max_error_rot", 0.5, 0.001, 3.15, "rad", "bound of the orientation error the law acts on"});
  return p;
}

/// The joints' limits as TaskGuard::rate needs them (robot.yaml: velocity; position minus
/// soft_limit_margin, where the HAL holds). Call configure() in the plugin's configure().
struct JointHeadroom {
  VectorN velocity, lower, upper;
  void configure(const ControllerContext& ctx) {
    const RobotConfig& c = ctx.robot.config;
    velocity.resize(ctx.num_joints), lower.resize(ctx.num_joints), upper.resize(ctx.num_joints);
    for (int i = 0; i < ctx.num_joints; ++i) {
      velocity[i] = c.joints[i].velocity;
      lower[i] = c.joints[i].position_min + c.soft_limit_margin;
      upper[i] = c.joints[i].position_max - c.soft_limit_margin;
    }
  }
};

/// Near a singularity, as the task-space plugins meet it (docs/architecture.md: x = f(q) is 1-to-1 only
/// away from singularities). A goal can ask for more than the arm can give: near the stretched
/// arm J loses rank, Λ = (J M⁻¹ Jᵀ)⁻¹ grows without bound, and following the reference needs joint
/// velocities beyond their limits (the HAL would hold). Refusing such goals would need the
/// joint path, i.e. inverse kinematics the plugins do not have; so the plugins slow instead:
///  - time scaling: the reference clock (PoseGoal::advance) runs at rate 1 while every joint is
///    below `slow_down_at` of its velocity limit and away from its soft position limits, falling
///    to 0 near them: the arm slows before a limit, and stops short of a goal it cannot reach;
///  - damped task inertia (Nakamura–Hanafusa damped least squares of the mobility matrix):
///    below `singular_margin` (σ_min of J_task) Λ is replaced by Λ_d = (J M⁻¹ Jᵀ + λ² I)⁻¹ with
///    λ² = (1 − σ²/margin²) / max_task_mass, so the task force stays bounded through the
///    singularity. Away from it the law is exactly the theory's (task_torque below);
///  - a bounded task error (`max_error_pos`, `max_error_rot`, norms): a goal the arm cannot reach
///    leaves a constant, bounded push, not one growing with the distance.
struct TaskGuard {
  double slow_down_at = 0.75, singular_margin = 0.05, max_task_mass = 200, max_error_pos = 0.1, max_error_rot = 0.5;
  static TaskGuard from(std::span<const double> params) {
    const size_t n = params.size();
    return {params[n - 5], params[n - 4], params[n - 3], params[n - 2], params[n - 1]};
  }
  /// e = [position; orientation] with each part's norm bounded (direction kept).
  void bound(Vector6& e) const {
    const double p = e.head<3>().norm(), r = e.tail<3>().norm();
    if (p > max_error_pos) e.head<3>() *= max_error_pos / p;
    if (r > max_error_rot) e.tail<3>() *= max_error_rot / r;
  }
  /// Reference rate from the joints' headroom: velocity (below `slow_down_at` of the limit: 1,
  /// 0 at + 0.2) and position: a joint moving toward its soft limit needs the room to brake,
  /// need = 0.05 rad + q̇²/(2 a) with a = v_max / 0.25 s (full speed to rest in 0.25 s); the rate
  /// is 1 with 0.1 rad more room than that, 0 with none (a slow joint near its limit is no
  /// reason to slow, a fast one is).
  double rate(const VectorN& q, const VectorN& qd, const JointHeadroom& h) const {
    if (slow_down_at >= 1) return 1;
    double r = 1;
    for (int i = 0; i < qd.size(); ++i) {
      r = std::min(r, 1 - (std::abs(qd[i]) / h.velocity[i] - slow_down_at) / 0.2);
      const double room = qd[i] > 0 ? h.upper[i] - q[i] : qd[i] < 0 ? q[i] - h.lower[i] : 1e9;
      const double need = 0.05 + qd[i] * qd[i] / (2 * h.velocity[i] / 0.25);
      r = std::min(r, (room - need) / 0.1);
    }
    return std::clamp(r, 0.0, 1.0);
  }
};

/// Scratch of task_torque, sized in configure() (allocation-free afterwards).
struct TaskTorqueScratch {
  MatrixT mobility, inertia;
  MatrixNT Minv_Jt;
  VectorT force, jdot_qd;
  VectorN tmp;
};

/// The task-space law's torque τ = Jᵀ(Λ a + μ + p + F_extra) + Nᵀ τ₀ (a: the commanded task
/// acceleration, F_extra: task forces applied as they are, τ₀: the null-space torque, which for
/// the plugins contains c + g: docs/architecture.md). With σ_min(J_task) ≥ guard.singular_margin exactly
/// that. Below, in the algebraically equal form τ = Jᵀ Λ_d (a − J̇q̇) + Jᵀ F_extra + c + g
/// + N_dᵀ (τ₀ − c − g) with Λ_d damped (TaskGuard) and N_dᵀ = I − Jᵀ Λ_d J M⁻¹. Allocation-free.
inline void task_torque(const ModelData& m, const TaskSpace& task, const TaskGuard& guard, const VectorT& a,
                        const VectorT* F_extra, const VectorN& tau0, TaskTorqueScratch& s, VectorN& tau) {
  const double sigma = m.task_min_singular_value;
  if (!m.task_singular && sigma >= guard.singular_margin) {
    s.force.noalias() = m.task_inertia * a;
    s.force += m.task_coriolis + m.task_gravity;
    if (F_extra) s.force += *F_extra;
    tau.noalias() = m.J_task.transpose() * s.force;
    tau.noalias() += m.nullspace_projector * tau0;
    return;
  }
  const int dim = task.m;
  const double ratio = guard.singular_margin > 0 ? sigma / guard.singular_margin : 0.0;
  const double lambda2 = std::max(0.0, 1 - ratio * ratio) / guard.max_task_mass;
  s.Minv_Jt.noalias() = m.M_inv * m.J_task.transpose();
  s.mobility.noalias() = m.J_task * s.Minv_Jt;
  s.mobility.diagonal().array() += lambda2;
  s.inertia.setIdentity(dim, dim);
  Eigen::LLT<MatrixT> llt(s.mobility);
  llt.solveInPlace(s.inertia);
  task.select(m.Jdot_qd, s.jdot_qd);
  s.force.noalias() = s.inertia * (a - s.jdot_qd);
  if (F_extra) s.force += *F_extra;
  tau.noalias() = m.J_task.transpose() * s.force;
  tau += m.c + m.g;
  s.tmp = tau0 - m.c - m.g;  // N_dᵀ s.tmp = s.tmp − Jᵀ Λ_d J M⁻¹ s.tmp
  tau += s.tmp;
  s.force.noalias() = s.Minv_Jt.transpose() * s.tmp;
  s.jdot_qd.noalias() = s.inertia * s.force;
  tau.noalias() -= m.J_task.transpose() * s.jdot_qd;
}

/// Keeps a task-space law's torque change within the torque-rate limit by slowing its task
/// acceleration command, not its joint torque. τ(a) is affine in the task acceleration a (at
/// one state), so τ(a_prev + β (a − a_prev)) = τ(a_prev) + β (τ(a) − τ(a_prev)) exactly; the
/// largest β ∈ [0, 1] whose torque stays within `margin` × the per-cycle limit of the previous
/// output is applied, and a_prev moves on by β. Every torque applied is then the law's own for
/// the current state with a slowed acceleration: each task axis keeps its own (orientation
/// stays decoupled from a position step), where the supervisor's limiter, scaling the joint
/// torque change, keeps a share of the previous configuration's Jᵀ F, g(q), μ and couples the
/// axes while it binds (tests/controllers/test_task_space.cpp, per cm of step). When even τ(a_prev)
/// is out of reach (the state changed faster than the limit allows) β = 0 and the supervisor's
/// limiter takes the rest. Allocation-free after configure().
struct RateShaper {
  double step = 0;      // N·m per cycle the output may change (robot.yaml torque_rate_limit × period × margin)
  bool primed = false;  // a previous output exists
  VectorT a_prev;       // the task acceleration applied last cycle
  VectorN tau_prev, tau_keep;

  void configure(const ControllerContext& ctx, double margin = 0.95) {
    step = ctx.robot.config.torque_rate_limit * ctx.period * margin;
    a_prev.setZero(ctx.task_dim);
    tau_prev.setZero(ctx.num_joints);
    tau_keep.setZero(ctx.num_joints);
    primed = false;
  }
  /// On start: the law begins from rest (a = 0) and its first output is the reference.
  void reset() {
    primed = false;
    a_prev.setZero();
  }
  /// `tau_full` = τ(a); `torque_at(a_prev, tau_keep)` must write τ(a_prev). Returns β and
  /// leaves the shaped torque in `tau_full`.
  template <typename TorqueAt>
  double shape(const VectorT& a, VectorN& tau_full, TorqueAt torque_at) {
    double beta = 1;
    if (primed && step > 0 && (tau_full - tau_prev).cwiseAbs().maxCoeff() > step) {
      torque_at(a_prev, tau_keep);
      beta = (tau_keep - tau_prev).cwiseAbs().maxCoeff() > step ? 0.0 : 1.0;
      for (int i = 0; i < tau_full.size() && beta > 0; ++i) {
        const double k = tau_keep[i] - tau_prev[i], d = tau_full[i] - tau_keep[i];
        if (d > 0)
          beta = std::min(beta, (step - k) / d);
        else if (d < 0)
          beta = std::min(beta, (-step - k) / d);
      }
      beta = std::clamp(beta, 0.0, 1.0);
      tau_full = tau_keep + beta * (tau_full - tau_keep);
      a_prev += beta * (a - a_prev);
    } else {
      a_prev = a;
    }
    tau_prev = tau_full;
    primed = true;
    return beta;
  }
};

/// Task-space gains K, D per axis [x y z rx ry rz] from the four scalar parameters.
inline void task_gains(double k_pos, double d_pos, double k_rot, double d_rot, Vector6& K, Vector6& D) {
  K << k_pos, k_pos, k_pos, k_rot, k_rot, k_rot;
  D << d_pos, d_pos, d_pos, d_rot, d_rot, d_rot;
}

/// Moore–Penrose (A = I) null-space projector for torques, Nᵀ_MP = I − Jᵀ (J⁺)ᵀ with
/// J⁺ = Jᵀ (J Jᵀ)⁻¹. Not dynamically consistent: test-only comparison (docs/architecture.md).
inline void moore_penrose_projector(const ModelData& m, MatrixN& N_T) {
  const MatrixT JJt = m.J_task * m.J_task.transpose();
  const MatrixNT J_pinv = m.J_task.transpose() * JJt.inverse();
  N_T.setIdentity(m.J_task.cols(), m.J_task.cols());
  N_T.noalias() -= m.J_task.transpose() * J_pinv.transpose();
}

}  // namespace torquelab
