// CanBackend: the HAL backend "can" (hal/devices.h) over CanMaster. hold_by_torque() is false:
// on hardware the hold is each drive's CiA 402 quick stop.
//
//   bring_up(timeout)  blocking, off the real-time path: runs the §9 sequence on every drive
//                      (paced by the cycle), throws std::runtime_error with the failing drive's
//                      message (node, object, abort text, frames).
//   read()             collect the TPDOs answered to the last SYNC, run the watchdogs.
//   write()            send the RPDOs, then SYNC (and the F/T request).
// Ports come from a factory (default open_can_port: SocketCanPort or HubPort by bus kind), the
// time from a clock (default CLOCK_MONOTONIC), so tests can substitute either.
//
// Lockstep (config.lockstep, CanMaster's lockstep): the time is the master's bus time (SYNCs ×
// period), whatever clock is given; bring_up() runs its next cycle as soon as the bus is
// quiet (CanMaster::bringup_quiet), or after one cycle period of wall time when it is not (a
// node that does not answer: its timeouts then run out on bus time; `timeout` bounds the
// whole bring-up in wall time, as in real time); read() waits for every answer (a few seconds
// of wall time at most, then CanLockstepTimeout naming the nodes).
#pragma once

#include <chrono>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "hal/can/master/can_config.h"
#include "hal/can/master/can_master.h"
#include "hal/devices.h"

namespace torquelab::can::master {

using PortFactory = std::function<std::unique_ptr<CanPort>(const CanBackendConfig::Bus&)>;
using Clock = std::function<int64_t()>;  // monotonic ns

/// SocketCanPort for kind "socketcan", HubPort for "hub". Throws CanPortError.
std::unique_ptr<CanPort> open_can_port(const CanBackendConfig::Bus& bus);

class CanBackend final : public hal::Backend {
 public:
  /// Opens the ports and configures the master (bus budget included). Throws
  /// std::invalid_argument / CanPortError with the reason.
  explicit CanBackend(const CanBackendConfig& config, PortFactory ports = open_can_port, Clock clock = {});

  void bring_up(std::chrono::milliseconds timeout = std::chrono::milliseconds(10'000));

  std::string name() const override { return "can"; }
  std::vector<hal::Drive*> drives() override { return drives_; }
  hal::ForceTorqueSensor* ft_sensor() override { return master_->ft(); }
  void read() override {
    sync_answered_ns_ = sync_sent_ns_;  // read() collects the answers to the last SYNC
    master_->read(now());
  }
  void write() override {
    const int64_t t = now();
    master_->write(t);
    sync_sent_ns_ = t;
  }
  /// The SYNC this cycle's samples answer (the drives sample on it), on CLOCK_MONOTONIC; the
  /// wake-up before the first SYNC, in lockstep (bus time) and with a clock of a test's own.
  SampleTime sample_time() const override {
    if (sync_answered_ns_ < 0 || lockstep() || !monotonic_clock_) return {};
    return {SampleTime::Clock::Monotonic, sync_answered_ns_};
  }
  bool hold_by_torque() const override { return false; }
  std::string velocity_source() const override { return velocity_source_; }  // can.yaml velocity_estimate
  hal::LinkStats link_stats() const override;
  /// HAL RESET: CanMaster::reset, then — when a drive rebooted — its bring-up runs to its end
  /// here, in cycles of its own (SYNC, RPDOs of the others, heartbeats: paced by the cycle in
  /// real time, on bus time in lockstep), at most 5 s; a drive still not up is latched in
  /// Fault with the bring-up's words. Blocks: off the real-time path (the HAL is DISABLED).
  /// A bus whose port failed (hub gone, interface unplugged) is reopened first with the port
  /// factory — `ip link set can0 down/up` or a restarted hub then recovers with RESET, no HAL
  /// restart — and its drives run their bring-up again; a bus that still cannot be opened
  /// stays latched (last_reopen_error()).
  void reset() override;
  const std::string& last_reopen_error() const { return reopen_error_; }

  CanMaster& master() { return *master_; }
  bool lockstep() const { return master_->config().lockstep; }

 private:
  int64_t now() const { return lockstep() ? master_->bus_time_ns() : clock_(); }

  bool monotonic_clock_ = false;  // clock_ is CLOCK_MONOTONIC (no clock was given); before clock_
  Clock clock_;
  int64_t sync_sent_ns_ = -1, sync_answered_ns_ = -1;  // clock_ ns of the last SYNC / the one read() answered
  PortFactory ports_;
  std::vector<CanBackendConfig::Bus> buses_;
  std::string velocity_source_;
  std::string reopen_error_;
  std::unique_ptr<CanMaster> master_;
  std::vector<hal::Drive*> drives_;
};

}  // namespace torquelab::can::master
