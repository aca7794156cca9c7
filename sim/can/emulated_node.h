// What a BusEmulator drives: a device on one CAN bus that reacts to frames and to the passing
// of time, and writes its own frames into a FrameSink. Nodes read no clock and own no socket:
// time is an argument, so tests step them deterministically.
#pragma once

#include <linux/can.h>

#include <cstdint>
#include <vector>

namespace torquelab::can::emulator {

class FrameSink {
 public:
  virtual ~FrameSink() = default;
  virtual void send(const can_frame& f) = 0;
};

/// A FrameSink that keeps the frames, for tests and for batching.
class FrameBuffer final : public FrameSink {
 public:
  void send(const can_frame& f) override { frames.push_back(f); }
  std::vector<can_frame> take() {
    std::vector<can_frame> out;
    out.swap(frames);
    return out;
  }
  std::vector<can_frame> frames;
};

class EmulatedNode {
 public:
  virtual ~EmulatedNode() = default;
  /// Power on: the node announces itself (a CANopen node sends its boot-up frame).
  virtual void power_on() = 0;
  /// A frame seen on the bus (the node ignores what is not addressed to it).
  virtual void on_frame(const can_frame& f) = 0;
  /// Time passes; now_ns is monotonic from any fixed origin (heartbeats, timeouts).
  virtual void on_time(int64_t now_ns) = 0;
  /// The time the frames that follow are stamped with, without running the timers: the bus
  /// hands a node what arrived before its timers look (a node woken late must not call a
  /// heartbeat lost that is waiting in its queue).
  virtual void set_time(int64_t now_ns) { (void)now_ns; }
  /// The earliest time on_time() has something to do (a heartbeat to send, a timeout to
  /// fire), on on_time()'s clock; INT64_MAX: none. A real-time owner sleeps until then at the
  /// latest, so a timer fires on its own deadline and not when a frame happens to wake it.
  virtual int64_t next_deadline_ns() const { return INT64_MAX; }
};

}  // namespace torquelab::can::emulator
