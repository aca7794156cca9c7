// The simulated arm: a Simbody plant built from the robot's URDF, with joint damping, joint
// stops, optional smooth Coulomb friction, the tool welded through the wrist F/T sensor and a
// table (half-space) with compliant contact. Plain arrays in and out: no Simbody and no Eigen
// in this header (the implementation is a Simbody-only translation unit, -UNDEBUG, C++17).
//
// Fixed-step lock-step integration: step() advances exactly dt with the torque last set.
// Not thread-safe (one plant per thread; Simbody systems must not be shared).
#pragma once

#include <array>
#include <memory>
#include <string>
#include <vector>

#include "model/robot.h"

namespace torquelab::sim {

struct PlantOptions {
  double dt = 1e-3;              // s, fixed step
  bool damping = true;           // URDF / sim.joint_damping viscous damping
  bool friction = true;          // sim.coulomb_friction (if > 0)
  bool joint_stops = true;
  bool table = true;             // sim.table.enabled && this
  bool sensor_noise = true;      // sim.ft_noise / ft_bias (if > 0)
  bool encoder_quantisation = true;
};

/// One F/T reading: the wrench the tool exerts on the flange, in the sensor frame, at its
/// origin, bias (tare) removed. Includes tool weight and inertia like a real sensor.
struct WrenchReading {
  std::array<double, 3> force{0, 0, 0};   // N
  std::array<double, 3> torque{0, 0, 0};  // N·m
};

class Plant {
 public:
  Plant(const RobotDescription& robot, const PlantOptions& options = {});
  ~Plant();
  Plant(const Plant&) = delete;
  Plant& operator=(const Plant&) = delete;

  int num_joints() const;
  double dt() const;
  double time() const;                               // s since start / last reset
  bool has_ft_sensor() const;

  /// Puts the arm at (q, q̇) at rest time t = 0 (re-initialises the integrator).
  void reset(const double* q, const double* qd);
  /// Torque applied from now on (held until the next call), N·m per joint.
  void set_torque(const double* tau);
  /// Advances the plant by dt.
  void step();

  /// Joint state as an encoder would report it (quantised when configured).
  void joint_state(double* q, double* qd) const;
  /// Exact (unquantised) joint state, for tests.
  void true_joint_state(double* q, double* qd) const;
  WrenchReading ft() const;                          // with noise/bias when configured
  void tare();                                       // zero the sensor at its current reading

  // ---- for tests and diagnostics ----
  double kinetic_energy() const;                     // J
  double potential_energy() const;                   // J, gravity only
  std::array<double, 3> tip_position() const;        // m, base frame (config tip_frame)
  std::array<double, 3> contact_force() const;       // N, force of the table on the tool, base frame
  std::array<double, 9> sensor_rotation() const;     // R_base_sensor, row-major

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace torquelab::sim
