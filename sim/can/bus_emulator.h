// BusEmulator: puts emulated nodes (DriveNode, AtiNode, …) on one CanPort — the userspace hub
// (HubPort) on machines without kernel CAN, or SocketCAN — and pumps frames between the bus
// and the nodes. Every received frame goes to every node (each ignores what is not its own);
// the nodes' frames go out through the port. Frames one node sends are not fed to the other
// nodes of the same emulator (no node here listens to another node).
//
// Time: pump() takes it as an argument (CLOCK_MONOTONIC ns in run()). A full transmit queue
// drops the frame and counts it (the bus is not blocked for the sake of one node).
//
// Threading: one thread calls pump()/run(); stats() from the same thread, or after run().
#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>
#include <string>
#include <vector>

#include "sim/can/emulated_node.h"
#include "hal/can/port/can_port.h"

namespace torquelab::can::emulator {

struct BusEmulatorStats {
  uint64_t received = 0;    // frames read from the port
  uint64_t sent = 0;        // frames the nodes sent that the port accepted
  uint64_t tx_dropped = 0;  // refused for a full transmit queue
  uint64_t tx_errors = 0;   // refused for another reason
  uint64_t syncs = 0;       // SYNC frames read (COB-ID 0x080, DLC 0 or 1)
};

class BusEmulator {
 public:
  explicit BusEmulator(CanPort& port);
  BusEmulator(const BusEmulator&) = delete;
  BusEmulator& operator=(const BusEmulator&) = delete;

  /// Where the nodes of this bus send their frames: pass it to their constructors.
  FrameSink& sink() { return sink_; }
  /// Adds a node (not owned; it must outlive the emulator). Before power_on().
  void attach(EmulatedNode& node) { nodes_.push_back(&node); }

  /// Sets the time and powers every node on (boot-up frames).
  void power_on(int64_t now_ns);
  /// Reads every queued frame into the nodes, then lets time pass for them. Returns the
  /// number of frames read, or −1 on a port error (last_error() says which).
  int pump(int64_t now_ns);
  /// Lets time pass for every node without reading the port (lockstep: bus time moved on).
  void tick(int64_t now_ns);
  /// The earliest of the nodes' next deadlines (EmulatedNode::next_deadline_ns; INT64_MAX: none).
  int64_t next_deadline_ns() const;
  /// pump() in two halves, for an owner that interleaves several buses in time order (the
  /// arm emulator in real time): take() reads every queued frame into `out` (appended;
  /// counted as pump() counts them; −1 on a port error), feed() hands one to the nodes (at its
  /// stamp when set_frame_stamps), then tick(now).
  int take(std::vector<ReceivedFrame>& out);
  void feed(const ReceivedFrame& rx);
  /// power_on(), then pump() whenever the port is readable or every `tick`, until `stop` is
  /// set (e.g. by a signal handler). False on a port error (last_error()).
  bool run(const std::atomic<bool>& stop, std::chrono::milliseconds tick = std::chrono::milliseconds(1));

  const BusEmulatorStats& stats() const { return sink_.stats; }
  const std::string& last_error() const { return last_error_; }

  /// Stamp each frame with its port's receive stamp (the hub's local port: when the sender put
  /// it on the bus) instead of pump()'s time: a node then sees a SYNC at the time it was sent.
  void set_frame_stamps(bool on) { frame_stamps_ = on; }

 private:
  int next(ReceivedFrame& rx);  // one frame, counted: 1, 0 when none is queued, −1 on an error
  bool frame_stamps_ = false;
  struct PortSink final : FrameSink {
    explicit PortSink(CanPort& p) : port(p) {}
    void send(const can_frame& f) override;
    CanPort& port;
    BusEmulatorStats stats;
  };

  CanPort& port_;
  PortSink sink_;
  std::vector<EmulatedNode*> nodes_;
  std::string last_error_;
};

}  // namespace torquelab::can::emulator
