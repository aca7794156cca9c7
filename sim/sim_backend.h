// The simulated HAL backend (docs/architecture.md §3): drives and a wrist F/T sensor over a Plant, behind
// the same hal::Backend interface as the CAN backend. Plain C++ (no Simbody, no Eigen).
//
// Drives emulate what drive firmware does on the real arm:
//   Disabled (start-up) ──enable()──▶ Enabled ──quick_stop()──▶ QuickStop ──enable()──▶ Enabled
//        ▲────────────────disable() from any state (also clears a Fault)─────────┘
//   Enabled + non-finite torque staged ──▶ Fault (kFaultNonFiniteTorque); enable() is
//   refused in Fault until disable(). A plant failure faults every drive (kFaultPlant).
//   Only in Enabled does the staged torque reach the plant, saturated at the joint's torque
//   limit and rate-limited to robot.yaml torque_rate_limit (when drive_limits is on; the
//   first torque after a brake release is pre-loaded, not ramped from zero); in any
//   other state the joint's brake is engaged (the joint is locked where it is) and the
//   torque is zero — like a real arm whose brakes hold it while the drives are off.
//   JointSample::torque = what the joint torque sensor reads: the torque acting on the joint now
//   (Plant::measured_torque: after the drive's rounding and delay, with sim.joint_torque_noise).
//
// Joint velocity: the plant's exact q̇ on an exact encoder; with sim.encoder_resolution the
// difference of the quantised positions over the step (what a drive that reports counts gives,
// and the CAN backend's backward_difference), the plant's own q̇ on the first sample after a
// reset or a jump in time.
// Time: a state is stamped with the plant's time in real time as in lockstep (sample_time):
// the plant steps one dt per cycle, so a HAL cycle that woke late still carries a sample dt
// after the last, and an estimate that divides by the states' time divides by what passed.
// Cycle (hal/devices.h): write() latches the staged torques (what the drives would apply);
// the next read() first advances the plant by one dt under them, then samples. The step is
// done at the start of the next cycle, before the state goes out, not at the end of this
// one: the HAL is then idle while the supervisor computes and sees a command as it arrives,
// as on the CAN backend, whose write() only sends frames. The states are the same either way.
// Not thread-safe: call from the HAL loop's thread.
#pragma once

#include <cmath>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "hal/devices.h"
#include "robots/description/robot.h"
#include "sim/plant.h"

namespace torquelab::sim {

struct SimBackendOptions {
  PlantOptions plant;
  bool drive_limits = true;  // firmware-like torque saturation and rate limit in the drives
};

class SimDrive;
class SimFtSensor;

class SimBackend : public hal::Backend {
 public:
  static constexpr int32_t kFaultNonFiniteTorque = 0xFF01;  // manufacturer-specific (CiA 402)
  static constexpr int32_t kFaultPlant = 0xFF02;            // the simulation failed

  explicit SimBackend(const RobotDescription& robot, const SimBackendOptions& options = {});
  ~SimBackend() override;

  std::string name() const override { return "sim"; }
  std::vector<hal::Drive*> drives() override;
  hal::ForceTorqueSensor* ft_sensor() override;  // nullptr when the robot has none
  void read() override;
  void write() override;
  bool hold_by_torque() const override { return true; }
  /// "plant" on an exact encoder; with sim.encoder_resolution, "backward_difference": q̇ is the
  /// difference of the counts over the step, as a drive's is.
  std::string velocity_source() const override {
    return plant_.encoder_resolution() > 0 ? "backward_difference" : "plant";
  }
  /// The plant's time: the states' clock in real time too (Backend::sample_time).
  SampleTime sample_time() const override {
    return {SampleTime::Clock::Own, std::llround(plant_.time() * 1e9)};
  }

  /// The plant, for tools and tests (reset to a pose, energies, contact force).
  /// The non-const accessor first completes a step latched by write().
  Plant& plant() {
    step_pending();
    return plant_;
  }
  const Plant& plant() const { return plant_; }
  /// Text of the last plant failure ("" if none).
  const std::string& last_error() const { return last_error_; }

 private:
  Plant plant_;
  SimBackendOptions options_;
  std::vector<std::unique_ptr<SimDrive>> drives_;
  std::unique_ptr<SimFtSensor> sensor_;
  std::vector<double> q_, qd_, tau_, tau_meas_;
  std::vector<double> q_prev_;  // the counts' position at the last sample (backward difference)
  double t_prev_ = -1;          // the plant time of that sample, < 0: none
  std::unique_ptr<bool[]> brakes_;
  std::string last_error_;
  bool pending_ = false;  // write() latched torques; read() steps the plant under them
  void step_pending();
};

}  // namespace torquelab::sim
