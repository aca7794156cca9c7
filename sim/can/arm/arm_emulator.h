// ArmEmulator: the whole arm of a can.yaml on CAN — one DriveNode per joint (CiA 402, CST)
// on its bus, the ATI F/T node on the ft_sensor bus, all backed by one PlantJoints (one
// sim::Plant, dt = 1 / cycle_hz), one BusEmulator per bus on a HubPort. The hubs are not
// owned: the program (arm_emulator_main.cpp) or the test hosts them.
//
// Each drive is configured with exactly the master's conversion parameters
// (drive_config()): node, 0x608F = encoder_counts_per_rev (a whole number), 0x6091 = the
// gear ratio as a fraction, 0x6076 = rated_torque_mNm, 0x6072 = max_torque_permille; the
// gearbox efficiency and the position offset are applied in the joint adapter (plant_joints.h),
// so joint torque [N·m] and joint angle [rad] are the same on both sides.
// The F/T node answers with plant().ft() (sensor frame, N and N·m) at each request, in gauge
// counts of its own calibration (AtiConfig defaults: 1/32 N, 1/1000 N·m per count, 10^6 counts
// per unit), which it reports on the ATI opcodes 0x2 / 0x7 / 0x8 for the master to read.
//
// Lockstep (constructor flag; torquelab-arm-emulator --mode lockstep, with a lockstep CAN
// master): every timer of every node runs on bus time = SYNC rounds × period, and a SYNC round
// is answered as the simulated backend steps: each drive latches its RPDO at the SYNC (torque
// set, state machine stepped, DriveNode::set_lockstep), and once every bus has seen SYNC k the
// plant steps ONCE (PlantJoints::step_round), the nodes see bus time k · period, then every
// drive sends its TPDOs and the F/T node answers a request that followed SYNC k (deferred
// until then). So the answers to SYNC k show the plant after exactly one step under the
// torques sent before SYNC k. Nothing in this mode reads the clock or spins: run() blocks on
// the ports.
//
// Threading: one thread calls power_on / pump / run (and touches plant()).
#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "sim/can/arm/plant_joints.h"
#include "sim/can/ati_node.h"
#include "sim/can/bus_emulator.h"
#include "sim/can/drive_node.h"
#include "hal/can/port/hub.h"
#include "hal/can/master/can_config.h"
#include "robots/description/robot.h"

namespace torquelab::can::emulator::arm {

/// The DriveConfig of a can.yaml joint. Throws std::invalid_argument naming the joint for an
/// encoder resolution that is not a whole number in 1..2^32−1, a gear ratio with no fraction
/// a/b (b ≤ 10000) within 1e-12 relative, or a rated torque that is not a whole mNm.
DriveConfig drive_config(const master::CanBackendConfig::Joint& j);
/// The adapter's units of a can.yaml joint (efficiency, offset in rad).
PlantJoints::JointUnits joint_units(const master::CanBackendConfig::Joint& j);

class ArmEmulator {
 public:
  /// Connects a HubPort to every bus of `can` (a hub must serve each: CanPortError
  /// otherwise), builds the plant at the robot's home pose and the nodes. Throws
  /// std::invalid_argument for a joint count/name mismatch with the robot, a joint on an
  /// unknown bus, bad conversion parameters, an F/T sensor the robot does not have.
  /// `open_port` (default: a HubPort on the bus) gives the port of each bus.
  using PortOpener = std::function<std::unique_ptr<CanPort>(const std::string& bus)>;
  ArmEmulator(const RobotDescription& robot, const master::CanBackendConfig& can, sim::PlantOptions options = {},
              bool lockstep = false, PortOpener open_port = {});
  ~ArmEmulator();

  /// Powers every node on (boot-up frames).
  void power_on(int64_t now_ns);
  /// Pumps every bus once. Frames read, or −1 on a port error (last_error()). Lockstep:
  /// now_ns is not used (bus time), and every SYNC round completed by what was read is
  /// stepped and answered.
  int pump(int64_t now_ns);
  bool lockstep() const { return lockstep_; }
  /// Lockstep: SYNC rounds stepped (== joints().steps()); bus time = rounds() × period.
  uint64_t rounds() const { return rounds_; }
  /// power_on(), then pump() in a loop whenever a port is readable (poll of at most `poll_ms`)
  /// until `stop`. False on a port error.
  bool run(const std::atomic<bool>& stop, int poll_ms = 1);
  /// run() without the power_on(): serves the buses until `stop` (a test may stop it, touch
  /// the plant, and serve again).
  bool serve(const std::atomic<bool>& stop, int poll_ms = 1);
  /// The program's loop (torquelab-arm-emulator): the emulator owns the hubs of its buses and
  /// is their local client (Hub::local_port, passed as `open_port`), so one thread does it
  /// all: poll every hub's sockets, service() them (relay), pump the nodes. Real time: after a
  /// wake-up it waits `coalesce_ns` (default 100 µs) before servicing, so the master's burst
  /// of a cycle — RPDOs, SYNCs, the F/T request, sent back to back — is handled in one go: one
  /// or two wake-ups per cycle instead of one per frame (measured in bench/README.md).
  /// Lockstep: no wait (nothing is late). power_on() first. False on a hub error.
  bool serve_hubs(const std::vector<Hub*>& hubs, const std::atomic<bool>& stop, int64_t coalesce_ns = 100'000);
  /// serve_hubs: the longest poll that ended with a frame, and the longest turn after a wake-up
  /// (coalescing, relay, nodes, plant step), ns.
  int64_t longest_wait_ns() const { return longest_wait_ns_; }
  /// The earliest deadline of any node's timers, monotonic ns (INT64_MAX: none): in real time
  /// serve() and serve_hubs() wake by then at the latest.
  int64_t next_deadline_ns() const;
  int64_t longest_turn_ns() const { return longest_turn_ns_; }

  PlantJoints& joints() { return *joints_; }
  sim::Plant& plant() { return joints_->plant(); }
  DriveNode& drive(int i) { return *drives_.at(i); }
  AtiNode* ati() { return ati_.get(); }
  /// F/T samples the ATI node has taken (requests answered).
  uint64_t ft_samples() const { return ft_samples_; }
  const std::vector<std::string>& buses() const { return bus_names_; }
  std::vector<int> port_fds() const;
  const BusEmulatorStats& stats(int bus) const { return emus_.at(bus)->stats(); }
  const std::string& last_error() const { return last_error_; }

 private:
  std::vector<std::string> bus_names_;
  std::vector<std::unique_ptr<CanPort>> ports_;
  std::vector<std::unique_ptr<BusEmulator>> emus_;
  std::unique_ptr<PlantJoints> joints_;
  std::vector<std::unique_ptr<DriveNode>> drives_;
  std::unique_ptr<AtiNode> ati_;
  uint64_t ft_samples_ = 0;
  std::string last_error_;
  bool lockstep_ = false;
  int64_t period_ns_ = 1'000'000;
  // Real time: the plant moves when no SYNC comes (free_run): the SYNC count of every bus at
  // the last pump, when it last grew, and the time the plant has been moved to since.
  uint64_t syncs_seen_ = 0;
  int64_t moved_to_ns_ = -1;  // -1: no SYNC yet (the arm is still; nothing to move)
  void free_run(int64_t now_ns);
  bool free_running() const;
  int ft_bus_ = -1;
  uint64_t rounds_ = 0;
  int64_t longest_wait_ns_ = 0, longest_turn_ns_ = 0;
  std::chrono::nanoseconds wait_before_deadline(int64_t cap_ns) const;
  void complete_rounds();
  int pump_in_time_order(int64_t now_ns);
  std::vector<ReceivedFrame> batch_;
  std::vector<size_t> origin_, order_;
};

}  // namespace torquelab::can::emulator::arm
