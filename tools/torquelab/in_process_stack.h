// The in-process stack of `torquelab experiment --in-process` (in_process.h): a lockstep HAL on
// the sim backend, a supervisor with its plugins, and a recorder, on one memq:// LCM instance and
// one thread. The HAL and the supervisor are the same classes the torquelab-hal and
// torquelab-supervisor processes run (hal::HalLoop, supervisor::Node), with the same channels
// and messages; only the transport (memq instead of UDP multicast) and the scheduling
// (cooperative, on the HAL's simulated clock) differ. The recording holds every message in the
// order it was published, timed on the simulated clock.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>

#include "torquelab/in_process.h"

namespace torquelab::cli {

struct InProcessOptions {
  std::string robot_file;       // ROBOT.yaml
  std::string plant;            // "realistic" | "ideal" | "" (the robot file's)
  std::optional<unsigned> seed;  // the simulated sensor's noise seed (else the robot file's)
  double watchdog_ms = 20;      // the HAL's command watchdog (simulated time)
  std::string plugins_dir;      // "" = the installed plugin folder
  std::string prefix = "ARM";
  std::string log_file;         // the recording (an LCM log)
};

class InProcessStack : public InProcess {
 public:
  /// Builds the stack and loads every plugin. Throws std::runtime_error (robot file, plugin
  /// folder, log file) naming what was wrong.
  explicit InProcessStack(const InProcessOptions& options);
  /// Hands the lease back, disables the drives, closes the recording.
  ~InProcessStack() override;

  lcm::LCM& bus() override;
  bool pump() override;
  void idle() override;

  /// The runner's clock: moves the gate (hal_request_t RUN_TO, on the bus) to `steps` and runs
  /// the stack until the plant waits there (or stands: disabled; or is no longer enabled) or
  /// `stop()` says so. False when the plant did not get there.
  bool run_to(int64_t steps, const std::function<bool()>& stop);
  /// While true, a stack with nothing left to do moves the gate one step on (a command waiting
  /// for a control cycle: what the multi-process runner does after each settle pause).
  void set_gate_movable(bool yes);
  /// Runs what happens without a gate move, until the plant stands: waiting at the gate with its
  /// state answered, disabled (time frozen), or held at the gate. The stack's processes do that by
  /// themselves between two of the runner's commands; the next command then finds the same state.
  void settle();
  int64_t gate() const;
  int64_t plant_steps() const;
  bool disabled() const;
  /// Simulated seconds since the start.
  double seconds() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace torquelab::cli
