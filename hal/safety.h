// The HAL's safety shell (docs/architecture.md §3): command lease, rejection by reason, watchdog, torque
// saturation and rate limit, soft position/velocity limits, the contact-force reflex, e-stop. Pure decision logic: no
// LCM, no clock, no backend — time is an argument and the gravity torque comes through a
// small interface, so every rule is testable alone (tests/hal/test_safety.cpp).
//
// State machine (hal_status_t.STATE_*):
//
//   DISABLED ──ENABLE(lease)──▶ ENABLED ──watchdog / soft limit / contact / HOLD / RELEASE──▶ HOLD
//       ▲  ◀────DISABLE──────────  │  ◀───────────ENABLE(lease)──────────────────────┘
//       │                          └── drive fault ──▶ FAULT ──┐
//       └────────────RESET─────────── ESTOP (from any state) ◀─┘ (RESET leaves both)
//
// Output per cycle: DISABLED → drives off, τ = 0. ENABLED → the newest accepted command
// (hold torque until the first one arrives). HOLD, ESTOP, FAULT → hold: τ = g(q) − D q̇
// (D = robot.yaml gains.damping) when the backend holds by torque, else the drives' own
// quick stop. Every torque output is saturated to ±joints[].torque and then rate-limited to
// torque_rate_limit · period per cycle against the previous output (0 while disabled).
//
// Not thread-safe; real-time safe after construction (no allocation in on_command/cycle,
// except the reason strings built when the state changes).
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "hal/devices.h"

namespace torquelab {
struct RobotConfig;
}

namespace torquelab::hal {

enum class HalState : int8_t { Disabled = 0, Enabled = 1, Hold = 2, Fault = 3, Estop = 4 };
const char* to_string(HalState s);

/// Why a command was not applied; checked in this order (the first failing rule counts).
enum class Rejection : int8_t {
  None = 0,
  JointCount,    // num_joints or torque[] length differs from the robot's
  NonFinite,     // NaN or ±inf in torque[]
  ForeignLease,  // lease is not the current lease (or nobody holds one)
  NotEnabled,    // HAL not in ENABLED
  Stale,         // state_seq older than the last accepted, or newer than the last published
                 // state; in lockstep also: not the state currently waiting for its answer
};
const char* to_string(Rejection r);

/// hal_request_t.kind values (kept equal to the .lcm constants).
enum class RequestKind : int8_t {
  Enable = 1,
  Disable = 2,
  Acquire = 3,
  Release = 4,
  Reset = 5,
  Estop = 6,
  Tare = 7,
  Hold = 8
};

/// What the drives should do this cycle.
enum class DriveMode : int8_t { Off, Torque, QuickStop };

/// g(q) in N·m (M q̈ + c + g = τ convention). Called only while holding by torque.
class GravitySource {
 public:
  virtual ~GravitySource() = default;
  virtual void gravity(std::span<const double> q, std::span<double> g) = 0;
};

struct SafetyConfig {
  std::vector<std::string> joint_names;
  std::vector<double> torque_limit;        // N·m, |τ| ≤ this
  std::vector<double> velocity_limit;      // rad/s, |q̇| above it → hold
  std::vector<double> soft_min, soft_max;  // rad, hard limits shrunk by soft_limit_margin
  std::vector<double> hold_damping;        // N·m·s/rad, D in the hold torque
  double torque_rate_limit = 1000;         // N·m/s per joint
  double period = 1e-3;                    // s, nominal cycle (rate limit per cycle = rate · period)
  double watchdog_timeout = 0.02;          // s without an accepted command while ENABLED → hold
  bool hold_by_torque = true;              // backend.hold_by_torque()
  bool lockstep = false;                   // commands must answer exactly the current state
  double limit_recovery_tolerance = 0.01;  // rad, see SafetyCore::cycle
  /// Contact-force reflex: |contact wrench| per axis [fx fy fz tx ty tz] (N, N·m, sensor frame,
  /// tool weight removed) above which ENABLED → HOLD; empty = off (robot.yaml ft_limits.hal_*).
  std::vector<double> contact_limit;
  /// Stale feedback: a sample older than this (JointSample::age_s) while ENABLED → HOLD; 0 =
  /// off. The CAN backend's drives fault on their own silence (tpdo_timeout); this catches a
  /// HAL that itself ran late, whose commands would act on an old state.
  double max_sample_age = 0;
  /// s after the last status of another HAL during which ENABLE is refused.
  double other_owner_window = 1.0;

  int num_joints() const { return static_cast<int>(joint_names.size()); }
  /// Limits from robot.yaml (torque, velocity, position − margin, gains.damping; 10 N·m·s/rad
  /// per joint when the config gives no damping gains).
  static SafetyConfig from_robot(const RobotConfig& robot, double period, double watchdog_timeout, bool hold_by_torque,
                                 bool lockstep);
};

struct CommandView {
  int64_t state_seq = 0;
  int64_t lease = 0;
  int32_t num_joints = 0;
  std::span<const double> torque;
};

struct RequestView {
  int64_t request_id = 0;
  int8_t kind = 0;
  std::string_view requester;
  int64_t lease = 0;
};

struct RequestResult {
  bool ok = false;
  std::string message;
};

struct SafetyCounters {
  int64_t commands_accepted = 0;
  int64_t rejected_foreign_lease = 0;
  int64_t rejected_joint_count = 0;
  int64_t rejected_non_finite = 0;
  int64_t rejected_stale = 0;
  int64_t rejected_not_enabled = 0;
  int64_t watchdog_trips = 0;
  int64_t limit_trips = 0;
  int64_t torque_saturations = 0;    // joint-cycles clipped to the torque limit
  int64_t rate_limited = 0;          // joint-cycles in which the rate limit cut the step
  int64_t contact_trips = 0;         // contact-force reflex → HOLD
  int64_t stale_feedback_trips = 0;  // a sample older than max_sample_age → HOLD
  int64_t other_owner_heard = 0;     // statuses of another HAL on these channels
};

class SafetyCore {
 public:
  /// `gravity` may be null when !config.hold_by_torque. Starts DISABLED, no lease.
  SafetyCore(SafetyConfig config, GravitySource* gravity, uint64_t lease_seed = 0);

  /// Handles one request at time `now` (s, monotonic). Never throws.
  ///  ACQUIRE: granted when nobody holds the lease (a new non-zero id) or when `requester`
  ///           already holds it (same id again: retries are idempotent); refused otherwise.
  ///  RELEASE: `lease` must be the current one; the lease becomes 0; ENABLED → HOLD.
  ///  ENABLE:  `lease` must be the current one; DISABLED/HOLD → ENABLED (refused in
  ///           ESTOP/FAULT); restarts the watchdog: the first command is due within
  ///           watchdog_timeout.
  ///  DISABLE: from DISABLED/ENABLED/HOLD → DISABLED (anyone; refused in ESTOP/FAULT).
  ///  HOLD:    from DISABLED/ENABLED/HOLD → HOLD (anyone; refused in ESTOP/FAULT).
  ///  ESTOP:   always → ESTOP (anyone). RESET: ESTOP/FAULT → DISABLED (anyone).
  ///  TARE:    accepted here (the loop tares the sensor; it refuses when there is none).
  RequestResult on_request(const RequestView& request, double now);

  /// Validates one command (see Rejection for the order). An accepted command becomes the
  /// torque applied from the next cycle() on, until a newer one or the watchdog.
  Rejection on_command(const CommandView& command, double now);

  /// The seq of the joint state just published (commands answer it).
  void on_state_published(int64_t seq) { published_seq_ = seq; }

  /// Supervision at the start of a cycle (`samples`, `drive_states`: this cycle's readings):
  /// the watchdog (ENABLED and now − last accepted command (or ENABLE) > watchdog_timeout →
  /// HOLD), the drive-fault check (→ FAULT) and the soft limits (ENABLED only: a joint past
  /// its bound — soft_min/soft_max, or its recovery bound below — or with |q̇| > its velocity
  /// limit → HOLD naming the joint). After a trip, ENABLE with a joint still outside its soft
  /// limit is allowed; that joint's bound is then its position at ENABLE (+ tolerance) and
  /// tightens as it moves back in (bound = min(bound, q + tolerance)) until the joint is inside
  /// its soft range again, so the arm can be driven out of the zone but no further in.
  void supervise(std::span<const JointSample> samples, std::span<const DriveState> drive_states, double now);
  /// The contact-force reflex (ENABLED only; off when config.contact_limit is empty): this
  /// cycle's contact wrench `contact` [fx fy fz tx ty tz] (sensor frame, tool weight removed)
  /// beyond contact_limit on an axis, or a saturated sensor (its reading then says nothing of
  /// the force) → HOLD naming the axis, the value and the limit. A sensor fault or an absent
  /// sensor is no contact (the supervisor judges a faulty sensor under a force controller).
  /// Leaving HOLD needs ENABLE, as after every trip.
  void check_contact(std::span<const double> contact, FtStatus status);
  /// The F/T sensor reports Fault (the board's status, no sample for too long, its bus
  /// failed) → FAULT "F/T sensor fault" (from any state but ESTOP/FAULT; needs RESET).
  void check_sensor(FtStatus status);
  /// Another HAL's status heard on this HAL's channels at `now` (`who` names it: robot,
  /// backend, host, pid): ENABLED → HOLD "another HAL on these channels: <who>" (from DISABLED
  /// and HOLD the state stays); ENABLE is refused while one was heard within
  /// other_owner_window (checked before the lease). Allocates: called only when such a status arrives.
  void on_other_owner(std::string_view who, double now);
  /// Appends `detail` to the reason of the current state (the loop adds the device's own
  /// message — node, cause — to "drive fault: <joint>"). Allocates: off the fast path.
  void annotate(std::string_view detail) { reason_ += detail; }
  /// The torque to apply this cycle into `tau_out` (size n), after saturation and rate limit;
  /// returns what the drives should do.
  DriveMode output(std::span<const JointSample> samples, std::span<double> tau_out);
  /// supervise() then output().
  DriveMode cycle(std::span<const JointSample> samples, std::span<const DriveState> drive_states, double now,
                  std::span<double> tau_out) {
    supervise(samples, drive_states, now);
    return output(samples, tau_out);
  }

  // ---- observation (for the status) ----
  HalState state() const { return state_; }
  const std::string& state_reason() const { return reason_; }
  int64_t lease() const { return lease_; }
  const std::string& lease_holder() const { return lease_holder_; }
  const SafetyCounters& counters() const { return counters_; }
  const std::string& limit_joint() const { return limit_joint_; }
  const std::string& last_error() const { return last_error_; }
  const std::string& other_owner() const { return other_owner_; }
  int64_t last_accepted_seq() const { return last_accepted_seq_; }
  const SafetyConfig& config() const { return cfg_; }

 private:
  void enter(HalState s, std::string reason);
  int64_t new_lease();
  RequestResult refuse(std::string message);
  void hold_torque(std::span<const JointSample> samples, std::span<double> tau);
  bool check_limits(std::span<const JointSample> samples);

  SafetyConfig cfg_;
  GravitySource* gravity_;
  int n_;
  HalState state_ = HalState::Disabled;
  std::string reason_ = "start-up: drives disabled";
  int64_t lease_ = 0;
  std::string lease_holder_;
  uint64_t lease_state_;
  SafetyCounters counters_;
  std::string limit_joint_, last_error_;
  int64_t published_seq_ = -1;
  std::string other_owner_;  // the last other HAL heard, "" if none
  double other_owner_time_ = 0;
  int64_t last_accepted_seq_ = -1;
  double last_command_time_ = 0;
  bool have_command_ = false;  // an accepted command since the last ENABLE
  bool limits_armed_ = false;  // recovery bounds need seeding at the first ENABLED cycle
  std::vector<double> command_, previous_, desired_, g_, q_, upper_, lower_;
  bool torque_off_ = true;  // drives were off (or quick-stopped) last cycle
};

}  // namespace torquelab::hal
