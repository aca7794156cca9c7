// Bring-up of one CiA 402 drive in cyclic synchronous torque mode (docs/canopen.md §9), as a
// list of steps run against frames: the caller feeds every received frame to on_frame(), calls
// on_cycle() once per cycle (before it sends SYNC) and sends what they return. Pure: no I/O,
// no clock (time is an argument), so a test drives it with a fake node frame by frame.
//
// Steps, in order (node n, master node m):
//   1. NMT reset communication 000#82nn, wait for boot-up 7nn#00 (boot_timeout).
//   2. SDO reads: 0x1000 (low word must be 0x0192), 0x1018:1 vendor (mandatory) and :2..4
//      (optional), each compared with the expected identity when one is configured; 0x6502
//      (bit 9 = CST), 0x6076 rated torque, 0x608F:1/2 encoder resolution, 0x6091:1/2 gear
//      ratio (optional: absent → the configured value), 0x6092:1/2 feed constant (optional;
//      must be 1, i.e. sub1 = sub2), 0x6064 and 0x6063 (optional) position actual value and
//      internal value, which must agree (the factor group is identity: 0x6064 in raw
//      increments), 0x6072 max torque. Where the config gives a value (non-zero), the
//      drive's must match it. A reply longer than the object (U32 for a U8) is accepted.
//   3. SDO writes: 0x6060 = 10 (CST); 0x60C2:1/2 = interpolation period (value, exponent) of
//      the cycle; 0x1006 = the cycle in µs; 0x1007 = sync window µs; 0x1017 = heartbeat producer ms; 0x1016:1 = (m << 16) | consumer timeout ms;
//      0x6007 = abort-connection option; TPDO1 remap (read 0x1800:1 — its CAN-ID must be
//      0x180 + n — then pdo_remap_sequence); RPDO1 remap (read 0x1400:1, CAN-ID 0x200 + n);
//      then every other PDO (TPDO2..4, RPDO2..4) that is valid is disabled (COB-ID bit 31 set,
//      the rest kept): the bus budget counts only TPDO1 and RPDO1 (a drive may ship TPDO2
//      valid). 0x1006 and 0x1007 are optional (absent: not written). Layouts in cst_pdo.h.
//   4. NMT start 000#01nn. From here on wants_sync(): the caller produces SYNC every cycle and
//      on_cycle() returns the RPDO1 (controlword, target torque 0).
//   5. Controlword walk (ControlwordStepper), one step per cycle, each state change within
//      state_timeout: to Switched on (a fault on the way is reset with bit 7 held up to
//      fault_reset_hold_ns, until the statusword leaves Fault); SDO read 0x6061 must be 10.
//      Bring-up ends in Switched on: never Operation enabled (a drive with automatic brake
//      control would open its brake at 0 torque); the HAL's enable does that (Cia402Drive).
// Every SDO reply is checked; an abort, timeout or malformed reply stops the bring-up with the
// SdoClient message (node, object, value, abort text, frames). Not for the real-time path.
#pragma once

#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "hal/can/canopen/cia402.h"
#include "hal/can/canopen/sdo.h"
#include "hal/can/master/sdo_client.h"

namespace torquelab::can::master {

struct BringupConfig {
  int node = 0;                                // 1..127
  int master_node = 1;                         // the master's own node-id (its heartbeat is watched)
  int64_t cycle_ns = 1'000'000;                // SYNC period → 0x60C2
  uint16_t heartbeat_producer_ms = 100;        // 0x1017
  uint16_t master_heartbeat_timeout_ms = 200;  // 0x1016:1
  int16_t abort_connection_option = 3;         // 0x6007: 3 = quick stop [EDS]
  uint32_t sync_window_us = 0;                 // 0x1007, 0 = not used (see CanMasterConfig)
  int64_t boot_timeout_ns = 2'000'000'000;
  int64_t sdo_timeout_ns = 300'000'000;
  int64_t state_timeout_ns = 500'000'000;
  int64_t fault_reset_hold_ns = 400'000'000;  // longest bit 7 is held per fault-reset pulse
  // Expected drive parameters; 0 = take whatever the drive reports. Where the drive lacks the
  // optional object (0x608F, 0x6091), these are used as its value (and must then be given).
  uint32_t rated_torque_mNm = 0;
  double inc_per_rev = 0;
  double gear_ratio = 0;
  // Expected identity (0x1018:1..4, can.yaml joints[].identity); nullopt = not checked. A
  // drive whose value differs is refused (two joints with swapped node-ids are caught here).
  std::optional<uint32_t> vendor_id, product_code, revision, serial;
};

/// What bring-up read from the drive.
struct DriveParameters {
  uint32_t device_type = 0;
  uint32_t vendor_id = 0, product_code = 0, revision = 0, serial = 0;
  uint32_t supported_modes = 0;
  uint32_t rated_torque_mNm = 0;
  uint32_t encoder_increments = 0, encoder_revolutions = 0;    // 0x608F:1 / :2
  uint32_t gear_motor_revs = 0, gear_shaft_revs = 0;           // 0x6091:1 / :2
  uint16_t max_torque_permille = 0;                            // 0x6072
  uint32_t feed = 1;                                           // 0x6092:1 (optional)
  int32_t position_actual = 0;                                 // 0x6064 at bring-up
  bool encoder_from_config = false, gear_from_config = false;  // 0x608F / 0x6091 absent
  double inc_per_rev() const { return encoder_revolutions ? double(encoder_increments) / encoder_revolutions : 0; }
  double gear_ratio() const { return gear_shaft_revs ? double(gear_motor_revs) / gear_shaft_revs : 0; }
};

/// 0x60C2 {value, exponent} for a period: the smallest exponent −3…−6 whose value fits
/// UNSIGNED8 exactly (1 ms → {1, −3}, 500 µs → {5, −4}); nullopt when none does.
std::optional<std::pair<uint8_t, int8_t>> interpolation_period(int64_t cycle_ns);

class Bringup {
 public:
  enum class Status : uint8_t { Idle, Running, Done, Failed };

  explicit Bringup(BringupConfig config);
  // The steps refer to this object: not copyable, not movable (hold it by pointer in containers).
  Bringup(const Bringup&) = delete;
  Bringup& operator=(const Bringup&) = delete;

  /// Begins: returns the NMT reset-communication frame.
  std::vector<can_frame> start(int64_t now_ns);
  /// Offers any received frame (boot-up, SDO responses, TPDO1 of the node; others ignored).
  std::vector<can_frame> on_frame(const can_frame& f, int64_t now_ns);
  /// Once per cycle, before SYNC: timeouts, and — from NMT start on — the RPDO1 to send.
  std::vector<can_frame> on_cycle(int64_t now_ns);

  Status status() const { return status_; }
  bool done() const { return status_ == Status::Done; }
  bool failed() const { return status_ == Status::Failed; }
  /// Failed: what went wrong (names the node, the object, the value and the reply).
  const std::string& error() const { return error_; }
  /// Which step runs now, e.g. "SDO writing 0x6060:00 = 10 (CST)".
  std::string step_name() const;
  /// True once NMT start was sent: SYNC must run every cycle.
  bool wants_sync() const { return started_operational_; }
  /// True while the step waits for a frame from the node: the boot-up, an SDO reply, or —
  /// from NMT start on — the TPDO1 answering the last cycle's SYNC. A lockstep master runs
  /// its next bring-up cycle only when no drive awaits a frame, so bring-up takes the same
  /// number of cycles whatever the host's timing.
  bool awaiting_frame() const;

  const BringupConfig& config() const { return config_; }
  const DriveParameters& parameters() const { return params_; }
  /// Statusword of the last TPDO1 and the controlword last sent (for the drive driver).
  uint16_t statusword() const { return statusword_; }
  uint16_t last_controlword() const { return last_cw_; }

 private:
  enum class Kind : uint8_t { WaitBoot, Sdo, NmtStart, Walk };
  struct Step {
    Kind kind = Kind::Sdo;
    canopen::SdoRequest request{};
    std::string purpose;
    // Sdo: checks / stores the result; returns an error message to fail, else empty.
    std::function<std::string(const canopen::SdoResult&)> on_result;
    // The object is optional (CiA 301/402): an abort "object / sub-index does not exist"
    // (0x06020000 / 0x06090011) runs on_absent (error message to fail, else empty) and
    // the bring-up goes on. Without on_absent the object is simply skipped.
    canopen::DriveState walk_until = canopen::DriveState::OperationEnabled;  // Walk
    bool optional = false;
    std::function<std::string()> on_absent;
  };

  void build_steps();
  void add_read(uint16_t index, uint8_t sub, uint8_t size, std::string purpose,
                std::function<std::string(const canopen::SdoResult&)> on_result);
  void add_write(uint16_t index, uint8_t sub, canopen::SdoData d, std::string purpose);
  void add_optional_read(uint16_t index, uint8_t sub, uint8_t size, std::string purpose,
                         std::function<std::string(const canopen::SdoResult&)> on_result,
                         std::function<std::string()> on_absent = {});
  void add_disable_other_pdos();
  void add_remap(canopen::PdoKind kind);
  std::vector<can_frame> enter_step(int64_t now_ns);
  std::vector<can_frame> advance(int64_t now_ns);
  std::vector<can_frame> handle_sdo(SdoCompletion&& c, int64_t now_ns);
  void fail(std::string why);
  std::string check_expected(const char* what, double expected, double got) const;

  BringupConfig config_;
  Status status_ = Status::Idle;
  std::string error_;
  std::vector<Step> steps_;
  size_t current_ = 0;
  int64_t step_started_ns_ = 0;
  SdoChannel sdo_;
  DriveParameters params_;
  bool started_operational_ = false;
  bool have_statusword_ = false;
  bool tpdo_outstanding_ = false;  // a SYNC went out after on_cycle(), its TPDO1 not yet seen
  uint16_t statusword_ = 0;
  uint16_t last_cw_ = 0;
  canopen::ControlwordStepper stepper_;
  canopen::DriveState last_state_ = canopen::DriveState::Unknown;
};

}  // namespace torquelab::can::master
