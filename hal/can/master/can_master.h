// CanMaster: the CANopen master of the CAN backend (docs/architecture.md §3; docs/canopen.md §5–§9, §13).
// Owns the buses (one CanPort each), the CiA 402 drives and optionally an ATI F/T sensor.
//
// Configuration (constructor): node-ids unique per bus and ≠ the master's, bus indices valid,
// the cycle representable in 0x60C2, and the bus budget of every bus: Σ worst-case bits per
// cycle (SYNC + per drive RPDO1 4 B + TPDO1 8 B, + the ATI sample) ≤ 80 % of bitrate · T
// (canopen::check_bus_budget). Violations throw std::invalid_argument with the numbers.
//
// Bring-up (off the real-time path): start_bringup(), then step_bringup(now) in a loop until
// it returns Done or Failed; it runs a Bringup per drive, all drives at once, and from the
// first NMT start on produces SYNC each cycle and the master heartbeat (0x700 + master node).
// The F/T sensor's calibration is read meanwhile (AtiFtSensor::calibration_requests), and its
// first sample taken once the drives are up: Done has a sample of every device.
//
// Which SYNC a frame answers: every port receives its own frames (set_recv_own), and the echo
// of a SYNC marks where that SYNC stood in the bus's order. A drive answers every SYNC once, in
// order, so its answers are numbered in order, never beyond the SYNC whose echo they follow: a
// late drive's burst gets its SYNCs one by one (a steady lag — a SYNC the drive never got —
// is resynchronised after 5 reads and counted missing). The master keeps the send time of its
// last 64 SYNCs per bus: the sample's time is its SYNC's (velocity over the real interval,
// Cia402Drive::on_tpdo), its age at a read is now − that time. A port that does not echo
// (none seen yet on the bus) falls back to "the last SYNC sent".
//
// Cycle (the HAL protocol of hal/devices.h):
//   read(now)   drain every bus (waiting at most rx_wait_ns for the TPDOs answered to the last
//               SYNC); TPDO1 → drive, EMCY → drive fault with its text (communication warnings
//               0x8100/0x8110/0x8120/0x8140/0x8220/0x8240, which a CiA 402 drive sends while it
//               runs on, are counted and kept as the last warning, not a fault; 0x8210 and
//               0x8250 — the drive no longer takes 0x6071 and keeps the last torque — latch one), heartbeat →
//               consumer, an error frame (bus-off, controller problem) or a port error → fault
//               of every drive on that bus. Then each drive is classified for this cycle
//               (DriveLink): on time (its answer to the last SYNC is in), or not; an answer
//               arriving after its cycle read counts late, a SYNC never answered (a later
//               answer came first) counts missing — neither is a fault. Faults are latched
//               (Cia402Drive::latch_fault, naming node and cause) for what real stacks fault
//               on: EMCY; a statusword fault; boot-up or any NMT state but Operational in a
//               heartbeat; heartbeat silence > heartbeat_timeout_ms; TPDO1 silence (sample
//               age) > tpdo_timeout_ns; a bus error. A drive entering Fault gets an SDO read
//               of 0x603F (its error code).
//   write(now)  RPDO1 of every drive, then SYNC on every bus, then the F/T request; the master
//               heartbeat when due. A full TX queue drops the frame (counted, never queued).
//   reset(now)  (HAL RESET) a drive that rebooted runs its whole bring-up again, inside the
//               cycles that follow (it stays in Fault until the bring-up is done).
// Time is an argument (monotonic ns); read()/write() do not allocate except when a fault is
// latched (its message) or a recovery bring-up runs.
//
// Lockstep (config.lockstep; the emulated arm only — a real arm is always real time): the
// same frames, but the waiting differs and the time is bus time.
//   bus time    syncs() × cycle_ns (bus_time_ns()): every SYNC the master sends advances it by
//               one period. Pass it as now_ns (CanBackend does): the heartbeat consumer and
//               producer, the SDO and bring-up timeouts then all run on it.
//   bring-up    SYNC goes out on every bus at every bring-up cycle (so every bus counts the same
//               SYNCs), and bringup_quiet() says when the next cycle may run: no drive awaits a
//               frame (boot-up, SDO reply, the TPDO1 of the last SYNC). The bring-up then takes
//               the same cycles on every run.
//   read()      waits until every drive's TPDO1 answering the last SYNC and the F/T sample are
//               in. Still missing after lockstep_guard_ns of wall time: throws
//               CanLockstepTimeout naming the silent nodes (not a drive fault: nothing is
//               latched). Every answer is on time in this mode; there is no TPDO silence.

#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "hal/can/master/ati_ft_sensor.h"
#include "hal/can/master/bringup.h"
#include "hal/can/master/cia402_drive.h"
#include "hal/can/master/sdo_client.h"
#include "hal/can/port/can_port.h"

namespace torquelab::can::master {

struct CanMasterConfig {
  struct Bus {
    std::string name;  // interface (SocketCAN) or hub bus name
    int64_t bitrate_bps = 1'000'000;
  };
  // Every bus is a hub of the emulated arm (torquelab-arm-emulator): a late answer there is this
  // PC's doing, and the fault messages say so.
  bool emulated = false;
  struct DriveEntry {
    Cia402DriveConfig drive;  // drive.cycle_ns is overwritten with cycle_ns
    int bus = 0;              // index into buses
    // Expected identity 0x1018:1..4 (nullopt = not checked), see BringupConfig.
    std::optional<uint32_t> identity_vendor, identity_product, identity_revision, identity_serial;
  };
  struct FtEntry {
    AtiFtConfig sensor;
    int bus = 0;
  };

  std::vector<Bus> buses;
  std::vector<DriveEntry> drives;
  std::optional<FtEntry> ft;
  int64_t cycle_ns = 1'000'000;  // SYNC period
  int master_node = 1;
  uint16_t drive_heartbeat_ms = 20;    // 0x1017 written to every drive
  uint16_t heartbeat_timeout_ms = 60;  // master's consumer: a drive silent longer → Fault (3×)
  uint16_t master_heartbeat_ms = 10;   // the master's own heartbeat period
  // 0x1016:1 timeout in every drive: a dead master's last torque acts this long at most
  // before the drive's 0x6007 reaction (quick stop), plus one heartbeat period.
  uint16_t drive_watch_master_ms = 30;
  int64_t tpdo_timeout_ns = 10'000'000;  // a drive's sample older than this → Fault
  uint32_t sync_window_us = 0;           // 0x1007 written to every drive, 0 = not used: the
                                         // RPDO1 goes out just before the SYNC that latches it,
                                         // after any window of the previous SYNC
  int64_t rx_wait_ns = 0;                // read(): wait this long at most for the cycle's TPDOs
  int load_limit_percent = 80;
  int64_t boot_timeout_ns = 2'000'000'000;
  int64_t sdo_timeout_ns = 300'000'000;
  int64_t state_timeout_ns = 500'000'000;
  int64_t fault_reset_hold_ns = 400'000'000;  // a fault reset holds bit 7 at most this long
  bool lockstep = false;                      // see the header comment
  int64_t lockstep_guard_ns = 5'000'000'000;  // wall time a lockstep read() waits at most
  /// Real time: each SYNC is dated `now` + the time elapsed since the cycle began, read from
  /// the clock at its send (a thread held up inside write() would otherwise date it too early).
  /// false: dated at the caller's `now` alone — a caller on virtual time whose clock must be
  /// the only one (the frame-level tests).
  bool date_sync_at_send = true;
};

/// A lockstep read() whose answers did not all arrive within the guard (names the nodes).
class CanLockstepTimeout : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Configuration errors (empty = fine), bus budget included, each naming the value.
std::vector<std::string> check_master_config(const CanMasterConfig& c);

/// How one drive's TPDO1s kept up with the SYNCs (see the header comment).
struct DriveLink {
  uint64_t on_time = 0;  // reads that had the answer to the last SYNC
  uint64_t late = 0;     // answers that arrived after their cycle had read
  uint64_t missing = 0;  // SYNCs never answered
  int streak = 0;        // consecutive reads without a fresh answer, now
  int longest_streak = 0;
  int64_t age_ns = 0;  // at the last read: now − the SYNC the sample answers
  int64_t max_age_ns = 0;
};

/// SYNC send intervals, 10 µs buckets up to 20 ms (the last bucket takes the rest).
class SyncIntervals {
 public:
  void add(int64_t ns);
  uint64_t count() const { return count_; }
  double percentile_us(double p) const;  // nearest rank, bucket centre; 0 when empty
  double max_us() const { return static_cast<double>(max_ns_) * 1e-3; }

 private:
  static constexpr int kBuckets = 2000;
  std::array<uint64_t, kBuckets> buckets_{};
  uint64_t count_ = 0;
  int64_t max_ns_ = 0;
};

struct CanMasterStats {
  uint64_t cycles = 0;
  std::vector<DriveLink> links;               // per drive
  std::vector<uint64_t> tx_dropped;           // per bus, frames the port refused
  std::vector<uint64_t> bad_frames;           // per bus, frames of ours that did not decode
  std::vector<uint64_t> controller_warnings;  // per bus, CAN_ERR_CRTL warning / passive frames
  std::vector<std::string> last_send_error;   // per bus, the last send error other than a full queue
  uint64_t ft_missing = 0;                    // cycles without a complete F/T sample
  uint64_t emcy_warnings = 0;                 // communication EMCYs that were not a fault
  std::string last_warning;                   // the last one's text
  SyncIntervals sync_intervals;               // real time: between consecutive write()s
};

class CanMaster {
 public:
  enum class BringupStatus : uint8_t { Running, Done, Failed };

  /// `ports[i]` serves config.buses[i]. Throws std::invalid_argument (check_master_config).
  CanMaster(CanMasterConfig config, std::vector<std::unique_ptr<CanPort>> ports);

  void start_bringup(int64_t now_ns);
  /// Handles what arrived; runs a bring-up cycle (RPDO1s, SYNC) when now_ns has reached the
  /// next cycle.
  BringupStatus step_bringup(int64_t now_ns);
  /// The same, with the caller deciding whether a cycle runs now (lockstep: when
  /// bringup_quiet(), or when the caller's wall-clock pacing says so).
  BringupStatus step_bringup(int64_t now_ns, bool cycle_due);
  /// No drive awaits a frame during bring-up (see Bringup::awaiting_frame), and every drive
  /// already up has its TPDO1 for the last SYNC.
  bool bringup_quiet() const;
  /// SYNCs sent so far (every bus gets one per cycle in lockstep).
  uint64_t syncs() const { return syncs_; }
  /// Lockstep bus time: syncs() × cycle_ns.
  int64_t bus_time_ns() const { return static_cast<int64_t>(syncs_) * config_.cycle_ns; }
  /// Failed: the first drive's error (node, object, reply).
  const std::string& bringup_error() const { return bringup_error_; }
  const Bringup& bringup(size_t drive) const { return *bringups_[drive]; }

  void read(int64_t now_ns);
  void write(int64_t now_ns);
  /// After a HAL RESET: re-run the bring-up of drives that rebooted (see the header comment).
  void reset(int64_t now_ns);
  /// A port error latched the bus (bus gone: hub exited, interface unplugged or down).
  bool bus_failed(size_t bus) const { return bus_sync_[bus].failed; }
  /// Puts a freshly opened port on a failed bus (off the real-time path, before reset()): the
  /// bus's latch clears and its drives run their whole bring-up again at the next reset() —
  /// after the bus went away they may have lost their configuration.
  void replace_port(size_t bus, std::unique_ptr<CanPort> port);
  /// A drive's recovery bring-up is running.
  bool recovering(size_t drive) const { return recovering_[drive]; }
  bool any_recovering() const;
  /// Ends every recovery still running: the drive is latched in Fault with `why`.
  void abandon_recoveries(const std::string& why);
  /// The drive has an answer to the last SYNC sent on its bus.
  bool fresh(size_t drive) const;

  size_t drive_count() const { return drives_.size(); }
  Cia402Drive& drive(size_t i) { return *drives_[i]; }
  AtiFtSensor* ft() { return ft_.get(); }
  const CanMasterStats& stats() const { return stats_; }
  const CanMasterConfig& config() const { return config_; }
  CanPort& port(size_t bus) { return *ports_[bus]; }

 private:
  void send(size_t bus, const can_frame& f);
  // A write that failed with ENETDOWN / ENODEV: the bus is failed, its drives faulted naming it.
  void interface_gone(size_t bus, const SendStatus& st);
  void send_all(size_t bus, const std::vector<can_frame>& frames);
  void drain(int64_t now_ns, bool bringing_up);
  void dispatch(size_t bus, const ReceivedFrame& rf, int64_t now_ns, bool bringing_up);
  bool waiting_for_tpdos() const;
  void wait_lockstep(int64_t now_ns);
  void master_heartbeat(int64_t now_ns);
  void on_sync_echo(size_t bus);
  void on_answer(size_t drive, const can_frame& f, size_t bus);
  void bus_fault(size_t bus, const std::string& why);
  void sent_sync(size_t bus, int64_t now_ns);
  void step_recoveries(int64_t now_ns);
  static constexpr size_t kSyncRing = 64;
  struct BusSync {
    uint64_t sent = 0;      // SYNCs sent on the bus
    uint64_t echoed = 0;    // own SYNC echoes received
    bool echoes = false;    // the port echoes (seen one)
    uint64_t read_seq = 0;  // the SYNC the last read() judged
    std::array<int64_t, kSyncRing> sent_ns{};
    std::array<bool, kSyncRing> went_out{};
    bool failed = false;  // a port error was latched
    bool bus_off = false;
  };
  uint64_t answering(size_t bus) const { return bus_sync_[bus].echoes ? bus_sync_[bus].echoed : bus_sync_[bus].sent; }
  int64_t sync_time(size_t bus, uint64_t seq) const { return bus_sync_[bus].sent_ns[seq % kSyncRing]; }

  CanMasterConfig config_;
  std::vector<std::unique_ptr<CanPort>> ports_;
  std::vector<std::unique_ptr<Cia402Drive>> drives_;
  std::vector<std::unique_ptr<SdoClient>> sdo_;  // per bus, runtime reads (0x603F)
  std::vector<std::unique_ptr<Bringup>> bringups_;
  std::unique_ptr<AtiFtSensor> ft_;
  std::vector<std::array<int16_t, 128>> node_to_drive_;  // per bus, -1 = none
  std::vector<int64_t> last_heartbeat_ns_;               // per drive
  std::vector<BusSync> bus_sync_;                        // per bus
  std::vector<uint64_t> answered_;                       // per drive: SYNC seq of its last answer (0 none)
  std::vector<int> answers_;                             // per drive: answers since the last read
  std::vector<uint64_t> lag_;                            // per drive: SYNCs owed at the last read
  std::vector<int> steady_lag_;                          // per drive: reads with the same lag
  std::vector<bool> rebooted_;                           // per drive: a boot-up was seen since enable
  std::vector<bool> recovering_;                         // per drive: a recovery bring-up runs
  int64_t last_write_ns_ = -1;
  int64_t cycle_mono_ns_ = 0;  // CLOCK_MONOTONIC when the current write()/bring-up cycle began
  std::string bringup_error_;
  int64_t next_cycle_ns_ = 0;
  int64_t next_master_heartbeat_ns_ = 0;
  bool syncing_ = false;       // SYNC has been sent at least once
  bool operational_ = false;   // bring-up done: watchdogs on
  bool ft_requested_ = false;  // an F/T request went out with the last SYNC
  uint64_t syncs_ = 0;
  bool ft_first_requested_ = false;  // bring-up: the F/T sensor's first sample was asked for
  CanMasterStats stats_;
};

}  // namespace torquelab::can::master
