// The two device kinds a HAL backend supplies (docs/architecture.md §3). The HAL loop (hal/loop.*) talks
// only to these interfaces, so the loop, limits, watchdog and LCM side are written once for
// the simulated and the CAN backend.
//
// Cycle protocol, called by the HAL loop each cycle from one thread:
//   backend.read()             acquire this cycle's samples (sim: advance the plant one step
//                              under the torques latched by the last write(), then sample;
//                              CAN: the TPDOs answered to the last SYNC)
//   drive.read(), sensor.read() return those samples (no I/O)
//   drive.write_torque(τ)      stage the torque (no I/O)
//   backend.write()            apply the staged torques (sim: latch them for the next step;
//                              CAN: send the RPDOs before the next SYNC)
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

namespace torquelab::hal {

enum class DriveState : int8_t { Disabled = 0, Enabled = 1, Fault = 2, QuickStop = 3 };

struct JointSample {
  double position = 0;  // rad
  double velocity = 0;  // rad/s
  double torque = 0;    // N·m, measured joint torque
  double age_s = 0;     // s, how old the sample is when the cycle reads it (CAN: since the
                        // SYNC it answers, ≈ one period when fresh; sim: 0)
};

class Drive {
 public:
  virtual ~Drive() = default;
  virtual const std::string& name() const = 0;
  virtual DriveState state() const = 0;
  virtual int32_t fault_code() const = 0;  // 0 = none (CiA 402: 0x603F)
  /// Why the drive is in Fault, naming the device and the cause ("" when it is not, or
  /// unknown). Off the real-time path: called when the HAL enters FAULT.
  virtual std::string fault_message() const { return {}; }
  virtual void enable() = 0;                     // request; state() follows when the drive is on
  virtual void disable() = 0;                    // torque off
  virtual void quick_stop() = 0;                 // drive brakes itself (CiA 402 quick stop)
  virtual JointSample read() const = 0;          // this cycle's sample
  virtual void write_torque(double torque) = 0;  // N·m, staged for backend.write()
};

enum class FtStatus : int8_t { Ok = 0, Saturated = 1, Fault = 2, Absent = 3 };

struct WrenchSample {
  std::array<double, 3> force{0, 0, 0};   // N, sensor frame, bias removed
  std::array<double, 3> torque{0, 0, 0};  // N·m
  FtStatus status = FtStatus::Ok;
};

class ForceTorqueSensor {
 public:
  virtual ~ForceTorqueSensor() = default;
  virtual const std::string& frame() const = 0;
  virtual WrenchSample read() const = 0;  // this cycle's sample
  virtual void tare() = 0;                // bias := current reading
  /// Why read().status is Fault, naming the sensor and the cause ("" otherwise).
  virtual std::string fault_message() const { return {}; }
};

/// How the feedback kept up with the cycle (CAN: each drive's TPDO1 against the SYNC it
/// answers, docs/canopen.md §5; sim: every sample is on time). Totals since start, over all
/// drives.
struct LinkStats {
  int64_t on_time = 0;         // drive-cycles whose read had the answer to the last SYNC
  int64_t late = 0;            // answers that came after their cycle had read (used a cycle late)
  int64_t missing = 0;         // SYNCs a drive never answered
  int32_t longest_streak = 0;  // most consecutive cycles one drive's sample was not fresh
  double max_age_us = 0;       // oldest sample a cycle used since start
  // SYNC period over the whole run (µs; 0 without a SYNC)
  double sync_p50_us = 0, sync_p99_us = 0, sync_max_us = 0;
};

class Backend {
 public:
  virtual ~Backend() = default;
  virtual std::string name() const = 0;        // "sim" | "can"
  virtual std::vector<Drive*> drives() = 0;    // robot.yaml joint order
  virtual ForceTorqueSensor* ft_sensor() = 0;  // nullptr when the robot has none
  virtual void read() = 0;
  virtual void write() = 0;
  /// Whether hold is done by the HAL as damping + gravity compensation torques (sim) or by
  /// the drives' own quick stop (hardware).
  virtual bool hold_by_torque() const = 0;
  /// What JointSample::velocity is (hal_status_t.velocity_source): "plant" (a simulation's exact
  /// joint rate), or how it is made from encoder counts: "backward_difference", "second_order",
  /// "tracking_observer" (docs/velocity.md).
  virtual std::string velocity_source() const = 0;
  /// When this cycle's samples were taken, for joint_state_t.utime in real time (in lockstep the
  /// state's time is steps × period). The velocity observer divides by the states' time, so it
  /// must be the samples' interval, not the HAL's wake-ups':
  ///   Wake       the cycle's wake-up (the default);
  ///   Monotonic  CLOCK_MONOTONIC ns (CAN: when the SYNC the samples answer went out: a drive
  ///              samples on SYNC, and a late write moves the SYNC, not the wake-up);
  ///   Own        ns on the backend's own clock since its start (the sim's plant time: it steps
  ///              one period per cycle however late the cycle woke).
  struct SampleTime {
    enum class Clock : int8_t { Wake, Monotonic, Own } clock = Clock::Wake;
    int64_t ns = 0;
  };
  virtual SampleTime sample_time() const { return {}; }
  /// Feedback timing (see LinkStats). Off the real-time path (status rate).
  virtual LinkStats link_stats() const { return {}; }
  /// The HAL accepted a RESET: recover what can be recovered (CAN: re-run the bring-up of a
  /// drive that rebooted, reopen a bus that went away). Not on the real-time path.
  virtual void reset() {}
};

}  // namespace torquelab::hal
