// DriveNode: an emulated CANopen CiA 402 servo drive in cyclic synchronous torque (CST) mode,
// answering on the bus like the real device (docs/canopen.md §2–§9).
//
//   NMT slave   power_on() / reset → boot-up `70n#00` → pre-operational. Pre-operational:
//               SDO, SYNC, EMCY, heartbeat; operational: + PDOs; stopped: NMT and heartbeat only.
//   SDO server  expedited, against the object dictionary below (sdo_server.h), with the
//               device's own refusals (abort codes in object_dictionary.h).
//   Heartbeat   producer 0x1017 (ms, 0 = off) on on_time(); consumer 0x1016:1 — after the
//               watched node's first heartbeat, a silence longer than the timeout sends EMCY
//               0x8130, then the 0x6007 reaction: 0 none, 1 Fault, 2 disable voltage (Switch on
//               disabled), 3 quick stop (Quick stop active, torque off at once).
//   SYNC        consumer: no SYNC for 1.5 × 0x1006 (µs, 0 = off) → EMCY 0x8100, once until the
//               next SYNC. Window 0x1007 (µs, 0 = not used): a synchronous RPDO received after
//               the window of the last SYNC closed is discarded (the last target stays), a
//               TPDO that could not be sent within it is not sent (both counted,
//               outside_window()). A missed RPDO keeps the last target.
//   PDOs        RPDO1..4 / TPDO1..4 mapped as the master configures them. A mapping (sub0 or
//               an entry) may be changed only while the PDO is disabled (COB-ID bit 31 set)
//               and, for entries, while sub0 = 0 — otherwise abort 0x08000022; a valid PDO's
//               CAN-ID cannot be changed (0x06090030). Mapped objects must exist (0x06020000),
//               be mappable in that direction with their own bit length (0x06040041) and fit
//               64 bit (0x06040042). RPDO transmission type 0..240 → latched at the next SYNC,
//               254/255 → applied on reception; TPDO 1..240 → every n-th SYNC, 0/254/255 →
//               at a SYNC when the mapped data changed (TPDO inhibit/event timers are stored,
//               not used; an RPDO event timer is its deadline: silence after the first
//               reception → EMCY 0x8250, re-armed by the next RPDO; RTR types 252/253 are refused). RPDO shorter than its mapping → EMCY
//               0x8210 and ignored; longer → EMCY 0x8220, leading bytes used.
//   On SYNC     (0x1005): (1) the joint advances one interpolation period 0x60C2 (or, with
//               set_real_time_motion, the time since the last SYNC) under the torque set at
//               the previous SYNC; (2) the RPDOs received since are latched;
//               (3) the CiA 402 state machine (canopen::Cia402Slave) steps on 0x6040;
//               (4) the new torque is set; (5) feedback is sampled and, in operational, the
//               TPDOs are sent. So a target torque sent after the TPDOs of SYNC k acts from
//               SYNC k+1 and first shows in the positions of SYNC k+2 (docs/canopen.md §5).
//   Lockstep    (set_lockstep(true), the arm emulator's lockstep mode): a SYNC runs (2)–(4)
//               only — latch the RPDOs, step the state machine, set the torque — and the
//               answer waits for answer_sync(), which the owner calls once it has advanced the
//               joint one period under that torque: (5) sample and send the TPDOs. So the
//               TPDOs of SYNC k show the plant after exactly one step under the torque of the
//               RPDO received before SYNC k (what the simulated backend does in one HAL cycle).
//               The joint is never advanced by the node itself in this mode.
//   EMCY        on a fault (inject_fault, heartbeat loss) with 0x603F / 0x1001 updated; the
//               error reset `08n#0000000000000000` when a fault reset clears it.
//
// Units: 0x6071 / 0x6077 / 0x60B2 / 0x6072 in ‰ of the rated torque 0x6076 (mNm, motor side);
// joint torque = motor torque · N (0x6091, efficiency 1). 0x6064 = 0x6063 = motor encoder
// increments (0x608F, factor group identity). 0x606C in 0.001 rpm of the motor (0x60A9 =
// 0xFDB44700). Torque is applied only in Operation enabled with 0x6061 = 10 (CST); statusword
// bit 12 is set only in CST mode. Quick stop removes the torque (no ramp) [EDS].
//
// Supported modes: 0 (none) and 10 (CST); 0x6502 = bit 9. 0x6061 follows 0x6060 on write.
// 0x605A may be written only in Switch on disabled (0x08000022 otherwise).
//
// Object dictionary (type, access: c const / ro / rw, range when narrower than the type,
// default; PDO: R = RPDO-mappable, T = TPDO-mappable — TPDOs also take the R objects):
//   0x1000      U32 c   0x00020192 device type (CiA 402 servo drive)
//   0x1001      U8  ro  error register (generic | class bit while a fault is active)
//   0x1005      U32 rw  0x80 COB-ID SYNC (bit 30 producer / bit 29 refused: 0x06090030)
//   0x1014      U32 ro  0x80+n COB-ID EMCY
//   0x1016:1    U32 rw  0 heartbeat consumer (node << 16 | ms; bits 31–24 must be 0)
//   0x1017      U16 rw  0 heartbeat producer, ms
//   0x1018:1..4 U32 c   identity (DriveConfig)
//   0x1400+k    :1 U32 rw COB-ID (RPDO1 0x200+n valid, 2–4 invalid), :2 U8 rw type 255,
//               :5 U16 rw event timer ms (RPDO deadline → EMCY 0x8250)
//   0x1600+k    :0 U8 rw 0..8 (RPDO1: 1), :1..8 U32 rw entries (RPDO1: 0x60400010)
//   0x1800+k    :1 U32 rw COB-ID (TPDO1 0x180+n valid, 2–4 invalid), :2 U8 rw type 255,
//               :3 U16 rw inhibit, :5 U16 rw event timer, :6 U8 rw SYNC start (stored only)
//   0x1A00+k    :0 U8 rw 0..8 (TPDO1: 1), :1..8 U32 rw entries (TPDO1: 0x60410010)
//   0x603F      U16 ro  T  error code (last fault's EMCY code)
//   0x6007      I16 rw  0..3, 1 abort connection option
//   0x6040      U16 rw  R  controlword
//   0x6041      U16 ro  T  statusword
//   0x605A      I16 rw  0..8, 2 quick stop option
//   0x6060      I8  rw  R  {0, 10}, 0 modes of operation;  0x6061 I8 ro T display
//   0x6063/64   I32 ro  T  position actual (internal / value), increments
//   0x606C      I32 ro  T  velocity actual, 0.001 rpm
//   0x6071      I16 rw  R  target torque ‰;  0x60B2 I16 rw R torque offset ‰
//   0x6072      U16 rw  max torque ‰ (DriveConfig, default 3000)
//   0x6076      U32 c   rated torque mNm (DriveConfig, default 640)
//   0x6077      I16 ro  T  torque actual ‰
//   0x608F:1/2  U32 c   encoder increments per motor revolution [EDS] (DriveConfig / 1)
//   0x6091:1/2  U32 c   gear ratio motor revs / shaft revs (DriveConfig)
//   0x60A8      U32 c   0 [EDS] (position in raw increments);  0x60A9 U32 c 0xFDB44700
//   0x60C2:1    U8  rw  1..255, 1;  :2 I8 rw −6..−1, −3 interpolation period (1 ms)
//   0x6502      U32 c   0x200 supported modes (CST)
//
// Not thread-safe; one thread drives a node. on_frame/on_sync/on_time do not allocate.
#pragma once

#include <array>
#include <cstdint>
#include <optional>

#include "hal/can/canopen/cia402_slave.h"
#include "hal/can/canopen/nmt.h"
#include "hal/can/canopen/pdo.h"
#include "sim/can/emulated_node.h"
#include "sim/can/joint_plant.h"
#include "sim/can/object_dictionary.h"
#include "sim/can/sdo_server.h"

namespace torquelab::can::emulator {

/// How one emulated drive departs from the ideal one: behaviours of real drives a master must
/// cope with, selectable per node (the arm emulator takes them from can.yaml,
/// joints[].emulate; docs/real-drives.md). All off = the ideal drive above.
struct DriveProfile {
  bool u32_replies = false;             // SDO uploads of 1- and 2-byte objects answered as 4 bytes (sdo_serve)
  bool tpdo2_valid = false;             // TPDO2 valid by default: 0x280+n, type 254, {0x606C velocity}
                                        // (Elmo's default mapping has TPDO2 valid)
  bool optional_absent = false;         // 0x1018:2..4, 0x608F, 0x6091, 0x6092, 0x1006, 0x1007 absent
                                        // (all optional in CiA 301/402; only 0x1018:1 is mandatory)
  uint32_t feed_num = 1, feed_den = 1;  // 0x6092:1/2 feed constant; ≠ 1: 0x6064 in user units,
                                        // 0x6064 = 0x6063 · feed_num / feed_den (0x6063 stays raw)
  int64_t fault_reset_hold_ns = 0;      // bit 7 must stay set this long before a fault clears (0: the edge)
  int64_t brake_engage_ns = 0;          // the holding brake closes this long after the drive leaves
                                        // Operation enabled; meanwhile the joint is unpowered and free
                                        // (it sags under gravity). Applied by the arm's PlantJoints.
};

struct DriveConfig {
  int node = 1;                         // 1..127
  uint32_t rated_torque_mNm = 640;      // 0x6076
  uint16_t max_torque_permille = 3000;  // 0x6072 default
  uint32_t encoder_increments = 65536;  // 0x608F:1 [EDS] (per 0x608F:2 = 1 motor revolution)
  uint32_t gear_motor_revs = 1;         // 0x6091:1 (N = sub1 / sub2)
  uint32_t gear_shaft_revs = 1;         // 0x6091:2
  uint32_t vendor_id = 0x00000000;      // 0x1018:1..4
  uint32_t product_code = 0x00000402;
  uint32_t revision = 0x00010000;
  uint32_t serial = 0;
  DriveProfile profile;
};

class DriveNode final : public EmulatedNode, private SdoWriteHooks {
 public:
  /// Throws std::invalid_argument for a node-id outside 1..127 or a zero encoder/gear value.
  DriveNode(const DriveConfig& config, JointPlant& joint, FrameSink& sink);

  void power_on() override;
  void on_frame(const can_frame& f) override;
  void on_time(int64_t now_ns) override;
  void set_time(int64_t now_ns) override { now_ns_ = now_ns; }
  int64_t next_deadline_ns() const override;
  /// One SYNC (also called by on_frame for a frame on the 0x1005 COB-ID).
  void on_sync();

  /// Lockstep mode (see the header comment). Configuration time.
  void set_lockstep(bool on) { lockstep_ = on; }
  /// Real time: advance the joint at each SYNC by the time since the previous one (as
  /// received), not by the interpolation period — a real arm moves for the time that passed,
  /// so a late SYNC shows in the positions. Off by default (one 0x60C2 period per SYNC).
  void set_real_time_motion(bool on) { real_time_motion_ = on; }
  bool lockstep() const { return lockstep_; }
  /// Lockstep: a SYNC has been latched and waits for its answer.
  bool answer_pending() const { return answer_pending_; }
  /// Lockstep: sample the joint (advanced by the owner) and send the TPDOs of the latched SYNC.
  void answer_sync();

  /// A drive fault (e.g. 0x2310 over-current): Fault reaction active now, Fault at the next
  /// SYNC, EMCY sent now. With `persists`, fault reset is refused until clear_fault().
  void inject_fault(uint16_t emcy_code, bool persists = false);
  void clear_fault() { slave_.clear_fault_condition(); }

  int node() const { return config_.node; }
  canopen::NmtState nmt_state() const { return nmt_; }
  canopen::DriveState drive_state() const { return slave_.state(); }
  uint16_t statusword() const { return static_cast<uint16_t>(od_.get(0x6041, 0)); }
  /// Synchronous PDOs dropped because the sync window (0x1007) had closed.
  uint64_t outside_window() const { return outside_window_; }
  /// Test hooks for the fault tests: stop producing heartbeats (a drive whose heartbeat is
  /// lost), and reboot (power cycle: boot-up frame, dictionary back to defaults).
  void set_heartbeat_muted(bool on) { heartbeat_muted_ = on; }
  void reboot() { power_on(); }
  /// Test hook: SDO writes of index:sub are refused with `abort` (0 = accept again), as a
  /// drive refuses a value it does not support.
  void refuse_write(uint16_t index, uint8_t sub, uint32_t abort) {
    refused_index_ = index;
    refused_sub_ = sub;
    refused_abort_ = abort;
  }
  const ObjectDictionary& od() const { return od_; }

 private:
  struct Pdo {
    canopen::PdoLayout layout;
    bool valid = false;
    uint16_t can_id = 0;
    uint8_t type = 0;
    // RPDO: data received, waiting for the next SYNC
    bool pending = false;
    can_frame last{};
    bool deadline_armed = false;
    int64_t last_rx_ns = 0;
    // TPDO
    int sync_count = 0;
    bool sent_once = false;
  };

  void build_dictionary();
  uint32_t validate_write(const OdEntry& e, int64_t value) override;
  void after_write(const OdEntry& e) override;
  uint32_t check_mapping_entry(bool rpdo, uint32_t entry) const;
  void rebuild_pdo(bool rpdo, int k);
  void rebuild_all_pdos();
  void boot();
  void on_nmt(const can_frame& f);
  void on_rpdo(int k, const can_frame& f);
  void apply_rpdo(int k, const can_frame& f);
  void sample();
  void send_tpdos();
  void send_emcy(uint16_t code, uint8_t error_register);
  void fresh_slave();
  double cycle_period_s() const;
  double gear_ratio() const;
  double inc_per_rev() const;
  int64_t od_or(uint16_t index, uint8_t sub, int64_t absent) const;

  DriveConfig config_;
  JointPlant& joint_;
  FrameSink& sink_;
  ObjectDictionary od_;
  canopen::Cia402Slave slave_;
  canopen::NmtState nmt_ = canopen::NmtState::BootUp;
  bool powered_ = false;
  std::array<Pdo, 4> rpdo_{}, tpdo_{};
  bool rpdo_length_error_ = false;
  bool lockstep_ = false;
  bool answer_pending_ = false;
  bool heartbeat_muted_ = false;
  uint16_t refused_index_ = 0;
  uint8_t refused_sub_ = 0;
  uint32_t refused_abort_ = 0;
  bool real_time_motion_ = false;
  // time, from on_time()
  int64_t now_ns_ = 0;
  int64_t next_heartbeat_ns_ = 0;
  // heartbeat consumer (0x1016:1)
  bool consumer_armed_ = false;
  int64_t consumer_last_ns_ = 0;
  // SYNC consumer (0x1006 timeout, 0x1007 window)
  int64_t last_sync_ns_ = 0;
  bool sync_seen_ = false;
  bool sync_timeout_sent_ = false;
  uint64_t outside_window_ = 0;
};

}  // namespace torquelab::can::emulator
