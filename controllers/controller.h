// The controller plugin contract (docs/sdk.md, installed in share/doc/torquelab). A controller is pure computation: the
// supervisor owns time, transport, the model, the safety shell (blend, torque-rate limit,
// finiteness check, fallback) and calls the controller from one thread at a time.
//
// Life cycle, each call made by the supervisor:
//   info()                     any time; static description (name, version, params, needs)
//   configure(ctx)             once after loading, off the control path: size every buffer
//                              here; may allocate; may throw (the load is then refused)
//   start(in)                  off the control path, before taking over: seed the set-point
//                              from the measured state so the first output holds the arm
//                              where it is (bumpless); no allocation. `in` is a whole input:
//                              in.model holds the model quantities of a state of the last few
//                              cycles (q, pose, J, M, …: valid), in.t its time
//   update(in, out)            every cycle, on the control path: no allocation, no I/O, no
//                              clock, no lock, no throw expected (a throw, a non-finite τ or
//                              repeated overruns make the supervisor fall back to `hold`)
//   set_goal(sp, in, why)      on the control path at a cycle boundary: accept a set-point
//                              (return true) or refuse it with a message (return false); no
//                              allocation. The controller interpolates its goals itself: the
//                              supervisor passes the goal as sent (values, duration) and the
//                              plugin samples it in update() — JointGoal (controllers/trajectory.h)
//                              and PoseGoal (controllers/pose_goal.h) do the quintic profiles.
//                              PoseGoal::advance(t, rate) is optional: call it in update() to slow
//                              the reference (TaskGuard near a limit); without it the goal keeps
//                              its own timing (rate 1)
//   stop()                     after it lost control (switch or fallback), on the control
//                              path; no allocation
//
// Parameters are declared in info() (order = index into ControlInput::params); the
// supervisor validates values against the bounds and changes them only between cycles.
//
// A minimal plugin (docs/sdk.md, "The contract"; the shipped joint_pd plugin is one):
//
//   class MyController : public torquelab::Controller { ... };
//   TORQUELAB_CONTROLLER(MyController)
#pragma once

#include <Eigen/Geometry>
#include <array>
#include <boost/dll/alias.hpp>
#include <cstdarg>
#include <cstdint>
#include <cstdio>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "model/model.h"

namespace torquelab {

/// Bumped whenever anything in this header changes layout or meaning. A plugin built
/// against another version is refused at load.
inline constexpr int kControllerAbiVersion = 1;

/// What a controller requires of the robot; checked before every switch to it.
enum Need : uint32_t {
  kNeedNone = 0,
  kNeedFtSensor = 1u << 0,   // the robot has a wrist F/T sensor (robot.yaml sensor_frame)
  kNeedRedundant = 1u << 1,  // n > m: more joints than task axes
  // Not a requirement but a promise: the controller reads no task-space quantity of the model
  // (J_task, Λ, J̄, μ, p, Nᵀ, σ_min), only q, q̇, the pose, J, J̇q̇, M, M⁻¹, c and g. While only
  // such controllers run, the supervisor computes the joint-space part alone (Model::
  // compute_joint_space) and the task-space members are not valid. A controller without it
  // (every one built before it existed) always gets the full set.
  kJointSpaceModelOnly = 1u << 16,
};

/// One declared parameter. Values are in `unit`; bounds inclusive.
struct ParamSpec {
  std::string name;
  double default_value = 0;
  double min_value = 0, max_value = 0;
  std::string unit;
  std::string description;
};

struct ControllerInfo {
  std::string name;               // used by `torquelab switch NAME`; [a-z0-9_]+
  std::string version;            // the plugin's own version string
  std::vector<ParamSpec> params;  // order = index into ControlInput::params
  uint32_t needs = kNeedNone;     // Need bits
};

/// What configure() gets: the robot and the model it will be handed every cycle.
struct ControllerContext {
  const RobotDescription& robot;  // robot.yaml + URDF (gains, limits, frames)
  const Model& model;             // const: only sizes, robot(); the supervisor computes it
  int num_joints = 0;             // n
  int task_dim = 0;               // m (robot.yaml task_axes)
  double period = 1e-3;           // s, nominal control period
  bool has_ft_sensor = false;
  Eigen::Isometry3d tip_to_sensor = Eigen::Isometry3d::Identity();  // X_tip_sensor (rigid), if a sensor
};

/// Wrist F/T reading of this cycle (wrench_t): the wrench the tool exerts on the flange.
struct WrenchReading {
  enum Status : int8_t { kOk = 0, kSaturated = 1, kFault = 2, kAbsent = 3 };
  Vector6 wrench = Vector6::Zero();  // [fx fy fz tx ty tz], N / N·m, in the sensor frame, bias removed
  Status status = kAbsent;
  int64_t seq = -1;  // joint_state seq it belongs to, -1 = never received
};

/// A goal for the active controller (setpoint_t, same kinds and value layouts).
struct Setpoint {
  enum class Kind : int8_t { Joint = 1, Pose = 2, PoseRpy = 3, Wrench = 4, Posture = 5 };
  static constexpr int kMaxValues = 16;
  Kind kind = Kind::Joint;
  double duration = 0;  // s; 0 = streamed / immediate
  int num_values = 0;
  std::array<double, kMaxValues> values{};
  uint8_t force_mask = 0;  // WRENCH: bit i = task axis i (x y z rx ry rz) force-controlled
  /// values[0..num_values) as an Eigen vector.
  Eigen::Map<const Eigen::VectorXd> vector() const { return {values.data(), num_values}; }
};

/// A fixed-capacity message, so refusing on the control path allocates nothing.
struct Message {
  char text[200] = {0};
  [[gnu::format(printf, 2, 3)]] void set(const char* fmt, ...) {
    va_list ap;
    va_start(ap, fmt);
    std::vsnprintf(text, sizeof text, fmt, ap);
    va_end(ap);
  }
};

/// One cycle's input, read-only.
struct ControlInput {
  double t = 0;                              // s, state time (joint_state_t.utime), monotonic
  double dt = 1e-3;                          // s, since the previous cycle (nominal period on the first)
  const ModelData* model = nullptr;          // q, q̇, pose, J, J̇q̇, M, c, g, Λ, J̄, μ, p, Nᵀ at this state
  const VectorN* torque_measured = nullptr;  // N·m, per joint
  const WrenchReading* ft = nullptr;         // status kAbsent when the robot has no sensor
  std::span<const double> params;            // this controller's values, ControllerInfo::params order
  const VectorN& q() const { return model->q; }
  const VectorN& qd() const { return model->qd; }
};

struct ControlOutput {
  VectorN tau;  // N·m, joint torque (presized to n by the supervisor)
};

class Controller {
 public:
  virtual ~Controller() = default;
  virtual ControllerInfo info() const = 0;
  virtual void configure(const ControllerContext& /*ctx*/) {}
  virtual void start(const ControlInput& in) = 0;
  virtual void update(const ControlInput& in, ControlOutput& out) = 0;
  virtual bool set_goal(const Setpoint& /*sp*/, const ControlInput& /*in*/, Message& why) {
    why.set("this controller takes no set-points");
    return false;
  }
  virtual void stop() {}
};

using ControllerFactory = std::unique_ptr<Controller>();

}  // namespace torquelab

#ifndef TORQUELAB_EXPORTED_ABI_VERSION  // overridable only to build the ABI-mismatch test plugin
#define TORQUELAB_EXPORTED_ABI_VERSION ::torquelab::kControllerAbiVersion
#endif

/// The one export line of a plugin: the factory (BOOST_DLL_ALIAS "torquelab_controller_factory")
/// and the ABI version ("torquelab_controller_abi"), the two symbols the loader looks up.
#define TORQUELAB_CONTROLLER(Class)                                                       \
  namespace torquelab_plugin_export {                                                     \
  std::unique_ptr<::torquelab::Controller> create() { return std::make_unique<Class>(); } \
  const int abi_version = TORQUELAB_EXPORTED_ABI_VERSION;                                 \
  }                                                                                       \
  BOOST_DLL_ALIAS(torquelab_plugin_export::create, torquelab_controller_factory)          \
  BOOST_DLL_ALIAS(torquelab_plugin_export::abi_version, torquelab_controller_abi)
