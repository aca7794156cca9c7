// Helpers shared by the CAN port tests: unique bus names, frames, bounded waits.
#pragma once

#include <linux/can.h>
#include <poll.h>
#include <unistd.h>

#include <chrono>
#include <cstring>
#include <functional>
#include <initializer_list>
#include <string>
#include <thread>

#include "hal/can/port/can_port.h"

namespace torquelab::can::test {

// Tests run in parallel (one process per test, and maybe other checkouts at once): the pid
// plus a per-test tag keeps every bus name distinct.
inline std::string bus_name(const std::string& tag) {
  std::string name = "t";
  name += std::to_string(::getpid());
  name += "-";
  name += tag;
  return name;
}

inline can_frame frame(canid_t id, std::initializer_list<uint8_t> data) {
  can_frame f{};
  f.can_id = id;
  f.len = static_cast<uint8_t>(data.size());
  std::size_t i = 0;
  for (uint8_t b : data) f.data[i++] = b;
  return f;
}

inline bool same_bytes(const can_frame& a, const can_frame& b) { return std::memcmp(&a, &b, sizeof a) == 0; }

// Poll until `port` yields a frame or `timeout` passes.
inline bool receive_within(CanPort& port, ReceivedFrame& out,
                           std::chrono::milliseconds timeout = std::chrono::milliseconds(2000)) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  for (;;) {
    const ReceiveStatus s = port.receive(out);
    if (s.has_frame()) return true;
    if (s.result == ReceiveResult::error) return false;
    const auto left =
        std::chrono::duration_cast<std::chrono::milliseconds>(deadline - std::chrono::steady_clock::now());
    if (left.count() <= 0) return false;
    pollfd p{port.fd(), POLLIN, 0};
    ::poll(&p, 1, static_cast<int>(left.count()) + 1);
  }
}

inline bool wait_until(const std::function<bool()>& condition,
                       std::chrono::milliseconds timeout = std::chrono::milliseconds(3000)) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  while (!condition()) {
    if (std::chrono::steady_clock::now() > deadline) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  return true;
}

}  // namespace torquelab::can::test
