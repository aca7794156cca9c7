// The simulated arm: a Simbody plant built from the robot's URDF, with joint damping, joint
// stops, optional smooth Coulomb friction, joint brakes, the tool welded through the wrist
// F/T sensor and a table (half-space) with compliant contact. Plain arrays in and out: no
// Simbody and no Eigen in this header (the implementation is a Simbody-only translation
// unit, -UNDEBUG, C++17).
//
// Plant forces (all from robot.yaml `sim:` unless switched off in PlantOptions):
//   τ_damping  = −sim.joint_damping · q̇                     every actuated joint
//   τ_friction = −(sim.coulomb_friction + sim.stribeck_friction · exp(−(q̇/sim.stribeck_velocity)²))
//                · tanh(q̇ / sim.friction_velocity)       smooth Coulomb with a Stribeck rise at rest
//   τ_ripple   = sim.torque_ripple · τ · sin(sim.ripple_periods · q)   motor torque ripple
// The torque set is rounded to sim.torque_resolution (the drive's step) and, with
// sim.command_delay = 1, acts one step later (set_torque's previous call acts now; the first
// call after a brake opened acts at once: a drive releases its brake with the torque on). The F/T
// reading adds a bias random walk of sim.ft_bias_drift N/√s (torques 0.1 ×) to its white noise.
//   τ_stop     = Simbody MobilityLinearStop at the hard limits (stop_stiffness, stop_dissipation)
//                with the stiffness capped per joint at 1/(dt²·(M⁻¹)_ii) (home pose), so the
//                stop's natural frequency stays below 1/dt — explicit fixed steps blow up
//                otherwise on light joints (iiwa joint 7 without rotor inertia: 1.2e-3 kg·m²,
//                cap 1160 N·m/rad at 1 ms). stop_stiffness(i) reports the value used.
//   table      = Hunt–Crossley compliant contact (CompliantContactSubsystem) between the
//                half-space z < sim.table.height (base frame) and a sphere of radius
//                sim.tip_radius centred at tip_frame; friction with transition velocity
//                sim.table.transition_velocity (≥ 0.01 m/s enforced: below that the
//                regularised friction chatters at 1 ms fixed steps).
// Viscous-like laws must satisfy dt·b·(M⁻¹)_ii ≤ 2 on every joint (b = joint_damping, and
// coulomb_friction/friction_velocity for the friction slope): the constructor throws a
// RobotConfigError naming the value and the largest stable one otherwise. The same bound
// applies to a controller's damping gains at a 1 ms zero-order hold.
//
// Model errors (robot.yaml sim: payload, inertia_error, friction_scale; PlantOptions::model_error):
// the plant's bodies and friction made to differ from the description every model is built from.
//
// Fixed-step lock-step integration (RK3 by default): step() advances exactly dt with the
// torque last set. Time is k·dt after k steps (no accumulated rounding).
// Not thread-safe (one plant per thread; Simbody systems must not be shared).
#pragma once

#include <array>
#include <memory>
#include <string>
#include <vector>

#include "robots/description/robot.h"

namespace torquelab::sim {

enum class Integrator {
  RungeKutta3,       // 3 force evaluations per step; default (≈2× faster than Merson)
  RungeKuttaMerson,  // 5 evaluations, 4th order, used at a fixed step (error estimate ignored)
};

struct PlantOptions {
  double dt = 1e-3;  // s, fixed step, > 0
  Integrator integrator = Integrator::RungeKutta3;
  bool damping = true;   // sim.joint_damping viscous damping (if > 0)
  bool friction = true;  // sim.coulomb_friction (if > 0)
  bool joint_stops = true;
  bool table = true;                 // sim.table.enabled && this
  bool sensor_noise = true;          // sim.ft_noise / ft_bias / ft_bias_drift, joint_torque_noise (if non-zero)
  bool encoder_quantisation = true;  // sim.encoder_resolution (if > 0)
  bool actuator_effects = true;      // sim.torque_resolution, torque_ripple, command_delay (if set)
  bool model_error = true;           // sim.payload, inertia_error, friction_scale (if set)
  // sim.torque_resolution and command_delay: what a drive does to the command. Off on the CAN
  // path's emulated arm, whose drives and bus round and delay the command themselves.
  bool drive_command = true;
  // Every effect above but damping, joint_stops and table off, as robot.yaml `sim: plant: ideal`
  // (either one makes the plant ideal): the rigid bodies, the viscous joint_damping, the stops and
  // the table. For the closed-form tests.
  bool ideal = false;
};

/// One F/T reading: the wrench the tool exerts on the flange, in the sensor frame, at its
/// origin, bias (tare) removed. Includes tool weight and inertia like a real sensor:
/// f = F_contact + m·g_vec − m·a_com (base-frame vectors, then re-expressed).
struct WrenchReading {
  std::array<double, 3> force{0, 0, 0};   // N
  std::array<double, 3> torque{0, 0, 0};  // N·m
};

class Plant {
 public:
  /// Throws RobotConfigError naming the value for settings the plant cannot simulate
  /// (dt ≤ 0, transition velocity < 0.01 m/s, a massless tool, a tip on the base, ...).
  /// Starts at rest at the config's home pose (zeros if it has none), brakes released.
  Plant(const RobotDescription& robot, const PlantOptions& options = {});
  ~Plant();
  Plant(const Plant&) = delete;
  Plant& operator=(const Plant&) = delete;

  int num_joints() const;
  double dt() const;
  double stop_stiffness(int joint) const;  // N·m/rad, as used (after the cap)
  double time() const;                     // s since construction / last reset
  bool has_ft_sensor() const;
  /// Whether the plant is ideal (PlantOptions::ideal or robot.yaml sim.plant: ideal).
  bool ideal() const;
  /// rad per count of the simulated encoder as used (0: q exact).
  double encoder_resolution() const;
  const std::string& sensor_frame() const;  // "" when the robot has none

  /// Puts the arm at (q, q̇) at time t = 0, torques zero, brakes kept as they are
  /// (a braked joint gets q̇ = 0), noise generator re-seeded. Re-initialises the integrator.
  void reset(const double* q, const double* qd);
  /// Torque applied from now on (held until the next call), N·m per joint. Throws
  /// std::invalid_argument naming the joint for a non-finite value.
  void set_torque(const double* tau);
  /// Engages (true) or releases the brake of each joint: an engaged brake locks the joint
  /// rigidly where it is (q̇ = 0). Changing a brake re-initialises the integrator (~50 µs).
  void set_brakes(const bool* engaged);
  /// Advances the plant by dt. Throws std::runtime_error if the integrator fails.
  void step();
  /// Advances the plant by h seconds instead (the real-time CAN emulator: a real arm moves for
  /// the time that really passed between two SYNCs), in ceil(h / (1.5 dt)) equal fixed steps,
  /// so no step is longer than 1.5 dt (the joint-limit stiffness is sized for dt). h ≤ 0 does
  /// nothing. Once used, time is the sum of the steps: step() then throws std::logic_error.
  void step_for(double h);

  /// Joint state as an encoder would report it: q quantised to sim.encoder_resolution when
  /// configured, q̇ exact (drives report a filtered velocity).
  void joint_state(double* q, double* qd) const;
  /// Exact (unquantised) joint state, for tests.
  void true_joint_state(double* q, double* qd) const;
  /// Torque acting now (after the rounding and the delay; the ripple not included), N·m.
  void applied_torque(double* tau) const;
  /// What the joint torque sensors read: applied_torque plus sim.joint_torque_noise's white noise
  /// (a new sample per step, its own seeded stream), N·m.
  void measured_torque(double* tau) const;
  /// F/T reading at the current time with the torque currently set, with noise/bias when
  /// configured. The noise sample changes once per step (repeated reads agree). Zero when
  /// the robot has no sensor.
  WrenchReading ft() const;
  /// Zero the sensor at its current noise-free reading (a real tare averages samples).
  void tare();

  // ---- for tests and diagnostics ----
  double kinetic_energy() const;                // J
  double potential_energy() const;              // J, gravity only (zero at base origin)
  std::array<double, 3> tip_position() const;   // m, base frame (config tip_frame)
  std::array<double, 3> contact_force() const;  // N, force of the table on the tool, base frame
  bool in_contact() const;
  std::array<double, 9> sensor_rotation() const;  // R_base_sensor, row-major
  std::array<double, 3> sensor_position() const;  // m, base frame

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace torquelab::sim
