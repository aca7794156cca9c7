// CanPort: one raw CAN channel, the lowest layer of the CAN backend (docs/architecture.md §3).
//
// Two implementations stand behind this interface and the code above cannot tell which it
// talks to (docs/canopen.md §11, §12):
//   SocketCanPort  PF_CAN / SOCK_RAW / CAN_RAW on a kernel interface (can0, vcan0, …)
//   HubPort        a client of the userspace hub (hal/can/port/hub.h) on machines whose kernel
//                  has no CAN support; same framing, same delivery rules.
//
// Contract shared by both:
//   - One frame is one classical `struct can_frame` (16 bytes, CAN_MTU). CAN FD is not used.
//   - send() and receive() never block: the descriptor is non-blocking. Wait for input with
//     poll()/epoll() on fd() (POLLIN); a readable fd may still yield `empty` when every queued
//     frame was rejected by the filters.
//   - send() and receive() do not allocate and do not throw: they are safe on the real-time
//     path. A full transmit queue is `tx_queue_full` (the kernel's ENOBUFS): drop the stale
//     command rather than queue it (§11 "TX back-pressure").
//   - Receive timestamps are CLOCK_MONOTONIC (std::chrono::steady_clock on Linux), taken in
//     userspace right after the frame is dequeued, for both implementations.
//   - Filters follow the kernel rule (hal/can/port/filter.h); defaults as the kernel's:
//     one filter {0, 0} (accept all), error mask 0 (no error frames), own frames not received.
//   - Configuration (set_filters, set_error_mask, set_recv_own) happens off the real-time path;
//     bad values throw std::invalid_argument, a failing system call throws CanPortError.
//   - A port is used from one thread at a time.
#pragma once

#include <linux/can.h>
#include <linux/can/error.h>
#include <poll.h>

#include <chrono>
#include <cstddef>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

namespace torquelab::can {

// How a list of filters combines: the kernel default is OR; CAN_RAW_JOIN_FILTERS makes it AND.
enum class FilterMode : uint8_t { any = 0, join = 1 };

enum class SendResult : uint8_t {
  ok = 0,
  tx_queue_full = 1,  // ENOBUFS from the kernel, EAGAIN from the hub: frame not sent
  error = 2,          // anything else: see error_number / message()
};

struct SendStatus {
  SendResult result = SendResult::ok;
  int error_number = 0;        // errno of the failing call, 0 if not from a call
  const char* operation = "";  // static text naming what failed, e.g. "write"
  bool ok() const { return result == SendResult::ok; }
  std::string message() const;  // for logs and status messages (allocates)
};

enum class ReceiveResult : uint8_t {
  frame = 0,  // `out` holds a frame
  empty = 1,  // nothing (more) to read now
  error = 2,  // see error_number / message(); the port is probably unusable
};

struct ReceiveStatus {
  ReceiveResult result = ReceiveResult::empty;
  int error_number = 0;
  const char* operation = "";
  bool has_frame() const { return result == ReceiveResult::frame; }
  std::string message() const;
};

struct ReceivedFrame {
  can_frame frame{};                            // __pad/__res0 are 0, as the kernel delivers them
  std::chrono::nanoseconds monotonic_stamp{0};  // CLOCK_MONOTONIC when dequeued
  bool own = false;                             // sent by this very port (needs recv-own on)
};

// Opening or configuring a port failed. The message names the port, the errno text and what
// to do about it.
class CanPortError : public std::runtime_error {
 public:
  CanPortError(std::string port, int error_number, const std::string& message);
  const std::string& port() const { return port_; }
  int error_number() const { return error_number_; }

 private:
  std::string port_;
  int error_number_;
};

// The clock of ReceivedFrame::monotonic_stamp: CLOCK_MONOTONIC, in ns since its epoch.
std::chrono::nanoseconds monotonic_now();

// Waits until one of `fds` (pollfd with events set) is ready or `timeout` passes: ppoll with
// a timespec, so a wait of 500 µs is 500 µs — poll() takes whole milliseconds and rounds it up
// to 1 ms (the HAL's LCM wait does the same, hal_lcm.cpp). Returns ppoll's result (0 on
// timeout, −1 with errno; EINTR counts as 0). timeout ≤ 0: no wait. Real-time safe. Used for
// both port kinds (SocketCAN and hub): the wait is on their descriptors.
int wait_readable(pollfd* fds, std::size_t count, std::chrono::nanoseconds timeout);

class CanPort {
 public:
  virtual ~CanPort() = default;
  CanPort() = default;
  CanPort(const CanPort&) = delete;
  CanPort& operator=(const CanPort&) = delete;

  // Interface name (SocketCAN) or bus name (hub).
  virtual const std::string& name() const = 0;

  // Queue one frame for transmission. Real-time safe.
  virtual SendStatus send(const can_frame& frame) = 0;

  // Dequeue one frame that passes this port's filters / error mask (frames that do not are
  // consumed and discarded). Real-time safe.
  virtual ReceiveStatus receive(ReceivedFrame& out) = 0;

  // Pollable descriptor (POLLIN: frames queued, POLLOUT: room to send).
  virtual int fd() const = 0;

  // Replace the data-frame filters. An empty list receives no data frames (error frames are
  // governed by the error mask alone). At most CAN_RAW_FILTER_MAX (512) filters.
  virtual void set_filters(const std::vector<can_filter>& filters, FilterMode mode) = 0;

  // Error classes to receive (CAN_ERR_* bits, CAN_ERR_MASK = all; 0 = none, the default).
  virtual void set_error_mask(can_err_mask_t mask) = 0;

  // Also receive the frames this port sent, flagged `own` (CAN_RAW_RECV_OWN_MSGS).
  virtual void set_recv_own(bool on) = 0;
};

}  // namespace torquelab::can
