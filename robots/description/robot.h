// Robot description: robot.yaml (limits, frames, gains, sim world) + the URDF it names,
// parsed and validated into plain structs. No Eigen and no Simbody here, so both the Eigen
// side (controllers) and the Simbody side (model engine, simulator) can include it.
#pragma once

#include <array>
#include <filesystem>
#include <stdexcept>
#include <string>
#include <vector>

namespace torquelab {

/// Bad robot.yaml or URDF: the message names the file, the item and what was expected.
class RobotConfigError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Rigid transform parent → child: position (m) and unit quaternion (w, x, y, z).
struct Pose {
  std::array<double, 3> xyz{0, 0, 0};
  std::array<double, 4> quat_wxyz{1, 0, 0, 0};
};

/// One URDF link. Inertia is about the COM, expressed in the link frame
/// (ixx, iyy, izz, ixy, ixz, iyz), with the URDF inertial rotation already applied.
struct LinkSpec {
  std::string name;
  bool has_inertial = false;
  double mass = 0;                                  // kg
  std::array<double, 3> com{0, 0, 0};               // m, in the link frame
  std::array<double, 6> inertia{0, 0, 0, 0, 0, 0};  // kg·m², about the COM, link axes
};

/// One URDF joint on the base → tip chain (revolute or fixed; a locked revolute is fixed
/// at `locked_value`).
struct JointSpec {
  enum class Type { Revolute, Fixed };
  std::string name;
  Type type = Type::Fixed;
  std::string parent, child;
  Pose origin;                          // parent link frame → joint frame at q = 0
  std::array<double, 3> axis{0, 0, 1};  // unit, joint frame
  bool locked = false;
  double locked_value = 0;  // rad
  double damping = 0;       // N·m·s/rad (URDF <dynamics damping>)
};

/// Per actuated joint limits (robot.yaml), base to tip.
struct JointLimits {
  std::string name;
  double position_min = 0, position_max = 0;  // rad, hard limits
  double velocity = 0;                        // rad/s, |q̇| limit
  double torque = 0;                          // N·m, |τ| limit
};

struct TableConfig {
  bool enabled = false;
  double height = 0;         // m, surface z in the base frame
  double stiffness = 1e8;    // Pa
  double dissipation = 1.0;  // s/m
  double static_friction = 0.5, dynamic_friction = 0.4;
  double transition_velocity = 0.01;  // m/s
};

struct SimConfig {
  // `plant: ideal` (or torquelab-hal --plant ideal) switches off every effect a real sensor chain,
  // drive and gear add (friction beyond joint_damping, quantisation, noise, ripple, the command
  // delay, model errors): the rigid bodies, joint_damping, the stops and the table stay. For the
  // closed-form tests. `realistic` (the default) simulates what the file configures.
  bool ideal = false;
  double joint_damping = 0.5;       // N·m·s/rad
  double coulomb_friction = 0;      // N·m
  double friction_velocity = 0.05;  // rad/s
  double stop_stiffness = 2e4;      // N·m/rad
  double stop_dissipation = 1.0;    // s/rad
  double tip_radius = 0.01;         // m
  TableConfig table;
  double ft_noise = 0;  // N (torques: 0.1 × this, N·m)
  std::array<double, 6> ft_bias{0, 0, 0, 0, 0, 0};
  double encoder_resolution = 0;  // rad per count, 0 = exact
  double joint_torque_noise = 0;  // N·m, std dev of the joint torque sensors' white noise (0 = exact)
  // A real sensor chain and actuator (all 0 = off; docs/simulation.md):
  double ft_bias_drift = 0;       // N/√s: the F/T bias's random walk (torques 0.1 × this, N·m/√s)
  double torque_resolution = 0;   // N·m: the drive's torque step; every command is rounded to it
  double torque_ripple = 0;       // share of the commanded torque, at ripple_periods per joint revolution
  double ripple_periods = 0;      // ripple periods per revolution of the joint (motor pole pairs × gear)
  double stribeck_friction = 0;   // N·m: static friction above coulomb_friction, gone by stribeck_velocity
  double stribeck_velocity = 0.1; // rad/s
  int command_delay = 0;          // steps: 1 = a torque acts one step after it is set
  // A plant that differs from the controllers' model (robustness studies; all off by default):
  double payload = 0;         // kg: a point mass at tip_frame's origin that no model knows of
  double inertia_error = 0;   // share: link k's mass and inertia (base to tip, k = 1, 2, ...) × (1 + e) for
                              // odd k, × (1 − e) for even k, its centre of mass kept
  double friction_scale = 1;  // the plant's joint_damping, coulomb and stribeck friction × this
  unsigned seed = 1;
};

/// `sc` with every effect of a real sensor chain, drive and gear off (what `sim: plant: ideal`
/// simulates): no Coulomb or Stribeck friction, F/T noise, bias or drift, encoder or torque
/// quantisation, ripple, command delay or model error; joint_damping, the stops and the table kept.
SimConfig ideal_sim(SimConfig sc);

/// Contact-force reflex (robot.yaml `ft_limits`): per-axis bounds on the contact wrench at the
/// sensor (sensor frame, tool weight removed: model/tool_load.h). Above `force`/`torque` the
/// supervisor hands control to `hold` within the cycle; above `hal_force`/`hal_torque` (each ≥
/// the supervisor's) the HAL holds by itself, so one failing process is covered.
struct FtLimits {
  bool enabled = false;                       // false: no ft_limits in robot.yaml (reflex off)
  std::array<double, 3> force{0, 0, 0};       // N, |f_x|, |f_y|, |f_z|
  std::array<double, 3> torque{0, 0, 0};      // N·m, |t_x|, |t_y|, |t_z|
  std::array<double, 3> hal_force{0, 0, 0};   // N
  std::array<double, 3> hal_torque{0, 0, 0};  // N·m
};

/// The joint velocity the controllers see (robot.yaml `velocity_estimate`, docs/velocity.md). The
/// supervisor either passes the HAL's q̇ on, or replaces it by a model-based observer's estimate
/// (controllers/supervisor/model_velocity_observer.h): the prediction M⁻¹(τ_applied − b q̇ + Jᵀw −
/// c − g), corrected by the measured position with three error poles at `observer_hz`.
struct VelocityEstimate {
  enum class Source { kAuto, kHal, kObserver };
  // kAuto: the observer when the HAL's q̇ is made from encoder counts (its status's
  // velocity_source is not "plant": the CAN backend, and the sim with sim.encoder_resolution),
  // the HAL's q̇ otherwise (an ideal sim's is the plant's own).
  Source source = Source::kAuto;
  double observer_hz = 20;  // Hz, the error poles; above half the cycle rate is refused
  // N (torque axes 0.1 × this, N·m): the contact wrench enters the observer's prediction shrunk
  // by this much (soft threshold: |f| ≤ it counts as no contact), so that the F/T sensor's
  // noise in free space does not reach every controller's damping through q̇.
  double contact_deadband = 1.0;
};

struct RobotConfig {
  std::string name;
  std::filesystem::path config_file;                            // the robot.yaml
  std::filesystem::path urdf_file;                              // resolved against the yaml's folder
  std::string base_frame, tip_frame, sensor_frame, tool_frame;  // sensor/tool "" = no F/T sensor
  std::array<double, 3> gravity{0, 0, -9.81};                   // m/s², base frame
  std::vector<JointLimits> joints;                              // actuated joints, base to tip
  std::vector<std::pair<std::string, double>> locked_joints;    // URDF revolute joints fixed at a value
  double soft_limit_margin = 0.05;                              // rad
  double torque_rate_limit = 1000;                              // N·m/s
  std::vector<double> home;                                     // rad
  std::vector<double> stiffness, damping;                       // default joint gains
  /// The controllers' model of joint viscous friction τ_f = b q̇ (N·m·s/rad per joint): the
  /// `viscous_friction` list, else the URDF <dynamics damping>. On hardware: identified values.
  std::vector<double> viscous_friction;
  std::vector<int> task_axes{0, 1, 2, 3, 4, 5};  // rows of [v; ω] that form the task space
  FtLimits ft_limits;                            // only with a sensor
  VelocityEstimate velocity_estimate;
  SimConfig sim;

  bool has_ft_sensor() const { return !sensor_frame.empty(); }
  int num_joints() const { return static_cast<int>(joints.size()); }
};

/// The kinematic chain base_frame → every link, in URDF order restricted to the links
/// reachable from base_frame. `chain` lists the joints from base_frame to tip_frame.
struct RobotDescription {
  RobotConfig config;
  std::string root_link;          // == config.base_frame
  std::vector<LinkSpec> links;    // every link of the URDF tree below root
  std::vector<JointSpec> joints;  // every joint below root, parents before children
  std::vector<int> actuated;      // indices into joints of the actuated joints, base to tip

  const LinkSpec* find_link(const std::string& name) const;
  const JointSpec* joint_to(const std::string& child_link) const;
};

/// Loads and validates robot.yaml and its URDF. Throws RobotConfigError naming the file,
/// the item and the expectation: missing/malformed file, unknown frame, non-positive mass,
/// inertia not positive definite (or violating the triangle inequality), a joint count or
/// name that does not match the URDF, non-revolute movable joints, bad limits.
RobotDescription load_robot(const std::filesystem::path& robot_yaml);

}  // namespace torquelab
