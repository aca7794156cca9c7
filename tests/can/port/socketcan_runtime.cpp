// SocketCAN runtime check, a plain program for ctest (docs/canopen.md §12 test policy):
// opens vcan0, or the two cabled interfaces of TORQUELAB_CAN_PAIR; without kernel CAN or
// without them it says what it needs and exits 77 (ctest: skipped). Where CAN exists it runs a real loopback on the interface:
// two sockets, recv-own on the sender, filters and error mask set; exit 0 on success, 1 on
// a failed check.
#include <poll.h>

#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <string>

#include "hal/can/port/socketcan_port.h"

namespace {

using torquelab::can::CanPort;
using torquelab::can::CanPortError;
using torquelab::can::FilterMode;
using torquelab::can::ReceivedFrame;
using torquelab::can::SocketCanPort;

constexpr int kSkip = 77;
int failures = 0;

void check(bool ok, const char* what) {
  std::printf("%s: %s\n", ok ? "ok  " : "FAIL", what);
  if (!ok) ++failures;
}

bool receive_within(CanPort& port, ReceivedFrame& out, int timeout_ms) {
  for (int waited = 0; waited <= timeout_ms; waited += 10) {
    const auto s = port.receive(out);
    if (s.has_frame()) return true;
    if (s.result == torquelab::can::ReceiveResult::error) {
      std::printf("receive: %s\n", s.message().c_str());
      return false;
    }
    pollfd p{port.fd(), POLLIN, 0};
    ::poll(&p, 1, 10);
  }
  return false;
}

bool skippable(int e) { return e == EAFNOSUPPORT || e == EPROTONOSUPPORT || e == ENODEV; }

}  // namespace

int main() {
  // vcan0 (a virtual bus: the kernel completes every frame at once), or two real interfaces
  // cabled to each other, named by TORQUELAB_CAN_PAIR=canA:canB (each ACKs the other's frames).
  // Never a lone can0: on a real controller with on-chip echo and no other node to ACK, a
  // transmission never completes (the frame is retried until error passive), so the echo and
  // the loopback this test checks never come.
  std::string first = "vcan0", second = "vcan0";
  if (const char* pair = std::getenv("TORQUELAB_CAN_PAIR")) {
    const std::string p = pair;
    const auto colon = p.find(':');
    if (colon == std::string::npos || colon == 0 || colon + 1 == p.size()) {
      std::printf("FAIL: TORQUELAB_CAN_PAIR='%s': expected two interfaces cabled together, e.g. can0:can1\n", pair);
      return 1;
    }
    first = p.substr(0, colon);
    second = p.substr(colon + 1);
  }
  std::unique_ptr<SocketCanPort> a, b;
  try {
    a = std::make_unique<SocketCanPort>(first);
    b = std::make_unique<SocketCanPort>(second);
  } catch (const CanPortError& e) {
    if (!skippable(e.error_number())) {
      std::printf("FAIL: %s\n", e.what());
      return 1;
    }
    std::printf(
        "SKIPPED: this test needs vcan0 (`ip link add dev vcan0 type vcan && ip link set vcan0 up`) or two cabled "
        "interfaces named by TORQUELAB_CAN_PAIR=canA:canB; a lone can0 has no node to ACK its frames (%s)\n",
        e.what());
    return kSkip;
  }
  std::printf("SocketCAN loopback on %s\n", a->name().c_str());

  a->set_recv_own(true);
  a->set_error_mask(CAN_ERR_MASK);
  b->set_filters({{0x5A0, CAN_SFF_MASK | CAN_EFF_FLAG | CAN_RTR_FLAG}}, FilterMode::any);

  can_frame x{};
  x.can_id = 0x5A0;
  x.len = 8;
  for (int i = 0; i < 8; ++i) x.data[i] = static_cast<uint8_t>(0xA0 + i);
  can_frame other{};
  other.can_id = 0x5A1;
  other.len = 1;

  check(a->send(other).ok(), "send a frame b filters out");
  check(a->send(x).ok(), "send the frame b accepts");

  ReceivedFrame r;
  check(receive_within(*b, r, 1000), "b receives");
  check(std::memcmp(&r.frame, &x, sizeof x) == 0, "b gets the accepted frame byte for byte (0x5A1 filtered)");
  check(!r.own, "b's frame is not own");

  check(receive_within(*a, r, 1000) && r.own && r.frame.can_id == other.can_id, "a gets its first frame back, own");
  check(receive_within(*a, r, 1000) && r.own && std::memcmp(&r.frame, &x, sizeof x) == 0,
        "a gets its second frame back, own, byte for byte");

  a->set_recv_own(false);
  check(a->send(x).ok(), "send with recv-own off");
  check(receive_within(*b, r, 1000), "b receives it");
  check(!receive_within(*a, r, 200), "a does not get it back");

  return failures == 0 ? 0 : 1;
}
