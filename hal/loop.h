// The backend-agnostic HAL loop (docs/architecture.md §2, §4): one cycle is
//   backend.read → SafetyCore::supervise (watchdog, soft limits, drive faults, contact-force
//   reflex on the wrench with the tool's weight removed: model/tool_load.h) → publish
//   <P>_JOINT_STATE + <P>_FT → handle pending LCM (requests, commands: the newest valid
//   command wins) → SafetyCore::output (torque after saturation and rate limit) →
//   drive.write_torque → backend.write.
// <P>_HAL_STATUS goes out at `status_rate` and right after every request (so a requester
// sees its answer — request id echo, lease — without waiting for the next period).
//
// Timing modes:
//  realtime  cycles paced by Pacer (absolute deadlines); the command applied in cycle k is
//            the newest accepted before cycle k's drain (normally the answer to state k−1).
//  lockstep  the plant steps exactly once per accepted command answering the state just
//            published (command.state_seq == state.seq; any other seq is rejected as stale):
//            deterministic and as fast as the client answers. Watchdog in lockstep: while
//            ENABLED, no accepted answer within watchdog_timeout of wall-clock time after the
//            state was published → HOLD (watchdog_trips +1). While DISABLED the plant does not
//            move (time is frozen); the current state is re-published at the real-time pace
//            with the same seq so clients can see it and answer it after ENABLE. In HOLD, ESTOP
//            and FAULT the plant steps under the hold torque at the real-time pace.
//
// Lockstep gate (hal_request_t RUN_TO, lockstep only): the plant steps only while steps <
// run_to; there the loop waits — the state run_to published and answered, no re-publishing, no
// watchdog (its answer is in) — says so in a status (paused), and steps on once run_to grows.
// A client that must act at a given simulated time (`torquelab experiment` in lockstep) sets
// the gate, acts while the plant waits, and moves the gate on: the run is then a function of
// the experiment file, not of the host's speed. The safety core's clock stops at the gate
// (the command watchdog does not count the wait the client asked for).
//
// Hold damping: robot.yaml gains.damping, capped per joint at 0.5 · M_ii(home) / period so the
// damping, applied one cycle late, cannot oscillate (see loop.cpp).
//
// joint_state_t.utime: lockstep: steps × period (simulated time); realtime: monotonic time
// since the loop started. joint_state_t.torque_applied is the torque applied over the step
// that led to that state; hal_state is the state when it was published.
#pragma once

#include <lcm/lcm-cpp.hpp>

#include <array>
#include <atomic>
#include <memory>
#include <string>
#include <vector>

#include "hal/devices.h"
#include "hal/hal_lcm.h"
#include "hal/safety.h"
#include "hal/timing.h"
#include "lcmtypes/owner.h"

namespace torquelab {
struct RobotDescription;
}

namespace torquelab::hal {

enum class TimingMode { Realtime, Lockstep };

/// One thread for the HAL and its clients (`torquelab experiment --in-process`: the HAL, the
/// supervisor and the runner on one memq:// LCM instance): what the lockstep loop does where it
/// would block on its socket. See HalLoop::set_cooperative.
class Cooperative {
 public:
  virtual ~Cooperative() = default;
  /// Lets the rest of the process act once (the supervisor's cycle, its service work) on what the
  /// shared LCM instance has delivered; false when it had nothing to do.
  virtual bool run_others() = 0;
};

struct LoopOptions {
  std::string prefix = "ARM";
  TimingMode mode = TimingMode::Realtime;
  double rate = 1000;              // Hz, cycle rate (lockstep: the real-time pace when not stepping)
  double watchdog_timeout = 0.02;  // s
  double status_rate = 20;         // Hz, 10–50
  bool realtime_setup = false;     // try SCHED_FIFO / mlockall / timer slack (warn on failure)
  int64_t max_steps = -1;          // stop after this many plant steps; -1 = until stop
  double max_sample_age = 0;       // s, SafetyConfig::max_sample_age (0 = off)
  // Real time: the write (CAN: RPDOs and SYNC; sim: the plant step) goes out this share of the
  // period after the wake, so the command answering the state just published (awaited until
  // then while enabled) acts one cycle after its state, as in lockstep; a later one acts at the
  // next cycle's write (two cycles). A fixed phase keeps SYNC, when the drives sample, regular.
  // 0: write at once, the newest answer being the previous state's.
  double command_wait = 0.5;
  owner::Identity identity;        // in <P>_HAL_STATUS; instance 0 = draw one (owner::make_identity)
};

/// Timing over the whole run (benchmarks, the exit summary).
struct RunTiming {
  Histogram period_us{20000};
  Histogram lateness_us{20000};  // wake − deadline
  int64_t overruns = 0;
  int64_t skipped_slots = 0;
  // Real time: the slowest of each part of a cycle over the run (ns) — where a late cycle's
  // time went: backend read (CAN: drain + the TPDO wait), state publish, LCM drain (commands,
  // requests), backend write, status.
  enum Part { Read, Publish, Drain, Write, Status, Wait, kParts };
  int64_t answers_in_cycle = 0;  // cycles whose state was answered before the write (enabled)
  int64_t answers_late = 0;      // enabled cycles written without it (the wait ran out)
  std::array<int64_t, kParts> slowest_ns{};
};

class HalLoop : private HalLcm::Sink {
 public:
  /// Pre: backend.drives().size() == robot joint count (throws std::invalid_argument otherwise).
  HalLoop(Backend& backend, const RobotDescription& robot, lcm::LCM& lcm, LoopOptions options);
  ~HalLoop() override;

  /// Runs until `stop` becomes true or max_steps is reached, then disables the drives.
  void run(const std::atomic<bool>& stop);
  /// One realtime-mode cycle without pacing (tests driving the loop by hand).
  void run_one_cycle();
  /// Drives off, zero torque written.
  void shutdown();

  /// Lockstep only (throws std::logic_error otherwise), before the first cycle: the loop never
  /// blocks. Its waits drain the LCM instance and call `others.run_others()` until what they wait
  /// for has happened or nothing more can happen; then the wait's deadline is reached at once.
  /// The loop's clock (safety core, status rate, joint_state_t.utime as before) is simulated:
  /// a period per plant step, plus the deadlines of waits that ran out (the watchdog while no
  /// answer can come, the real-time pace while disabled). The run is then a function of what the
  /// clients send, not of the host.
  void set_cooperative(Cooperative& others);
  /// Cooperative: one lockstep cycle (state published, answer awaited, plant stepped), or its
  /// second half once the gate (RUN_TO) opens. False while the plant waits at the gate.
  bool step_cooperative();
  /// Publishes <P>_HAL_STATUS now (a client waits for one while the cooperative clock stands).
  void publish_status_now() { maybe_publish_status(now_ns(), true); }
  /// The loop's clock, ns: monotonic; cooperative: simulated (set_cooperative).
  int64_t now_ns() const;

  const SafetyCore& core() const { return core_; }
  const RunTiming& timing() const { return timing_; }
  const std::vector<std::string>& realtime_warnings() const { return rt_warnings_; }
  int64_t steps() const { return steps_; }
  /// Lockstep: the plant waits at the gate (RUN_TO) with the current state answered.
  bool paused() const { return paused_; }
  const hal_status_t& last_status() const { return status_; }

 private:
  void on_command(const joint_command_t& m) override;
  void on_request(const hal_request_t& m) override;
  void on_malformed(const std::string& what) override;
  void on_other_hal(const hal_status_t& m) override;

  void sample();
  void publish_state(int64_t now_ns);
  void supervise(int64_t now_ns);
  void decide(bool write);
  void apply_mode(DriveMode mode);
  void maybe_publish_status(int64_t now_ns, bool force);
  void cycle_lockstep(const std::atomic<bool>& stop);
  // A lockstep cycle in two halves, the gate between them: publish the state and wait for its
  // answer; then step (or not) as the state and the gate say.
  enum class Lockstep { Stopped, AnsweredAtGate, Enabled, NotEnabled };
  Lockstep lockstep_publish(const std::atomic<bool>& stop);
  void lockstep_step(Lockstep k);
  template <typename Done>
  void wait(int64_t deadline_ns, Done done);

  Backend& backend_;
  std::vector<Drive*> drives_;
  ForceTorqueSensor* ft_;
  std::string robot_name_;
  LoopOptions opt_;
  int64_t period_ns_;
  int64_t command_wait_ns_;  // LoopOptions::command_wait × period
  // Before lcm_: LCM starts its receive thread at the first subscribe, and that thread must
  // inherit SCHED_FIFO (or every command waits behind ordinary processes on its way in).
  std::vector<std::string> rt_warnings_;
  struct ArmModel;
  std::unique_ptr<ArmModel> model_;
  SafetyCore core_;
  HalLcm lcm_;
  int n_;

  std::vector<JointSample> samples_;
  std::vector<DriveState> drive_states_;
  WrenchSample wrench_;
  std::array<double, 6> contact_{};  // contact wrench at the sensor, tool weight removed (reflex)
  std::vector<double> tau_, applied_;
  DriveMode mode_ = DriveMode::Off;
  bool mode_applied_ = false;
  int64_t steps_ = 0;
  int64_t start_ns_ = 0;
  bool answered_ = false;  // the current state has an accepted answer
  int64_t run_to_ = -1;    // lockstep gate (RUN_TO), −1 = none
  bool paused_ = false;    // lockstep: waiting at the gate
  bool gate_open() const { return run_to_ < 0 || steps_ < run_to_; }
  void wait_at_gate(const std::atomic<bool>& stop);
  // The safety core's clock (s): monotonic time without the time spent at the gate, so the
  // command watchdog does not count the wait the client asked for.
  double safety_time(int64_t now_ns) const;
  int64_t paused_ns_ = 0, pause_start_ns_ = 0;
  std::array<int64_t, 256> publish_ns_{};  // publish time by seq & 255 (command latency)

  joint_state_t state_msg_;
  wrench_t ft_msg_;
  hal_status_t status_;
  int64_t next_status_ns_ = 0;
  int64_t request_id_ = 0;
  bool request_ok_ = false;
  std::string request_message_, last_error_;

  Window period_win_, jitter_win_, latency_win_;
  int64_t last_wake_ns_ = 0;
  RunTiming timing_;

  Cooperative* coop_ = nullptr;  // set_cooperative
  int64_t virtual_ns_ = 0;       // the cooperative clock
  Lockstep pending_ = Lockstep::Stopped;  // cooperative: the cycle's second half waits at the gate
  HalState pending_state_ = HalState::Disabled;
  const std::atomic<bool> never_stop_{false};
};

}  // namespace torquelab::hal
