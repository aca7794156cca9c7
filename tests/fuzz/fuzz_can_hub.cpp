// libFuzzer target: the userspace CAN hub's protocol (hal/can/port/hub*.{h,cpp}, docs/canopen.md
// §12). One Hub runs in this process on its own bus; client A writes raw SEQPACKET records of any
// size and content to it (what any local process can do), port C sends frames through HubPort,
// port B receives through HubPort with fuzzed filters, error mask and recv-own.
//
// Input: [B's filters: count, then (id, mask) u32 pairs][mode][error mask u32][recv-own]
//        then records [op][...]: op & 1 = 0: A sends a raw record of (u8 % 74) bytes
//                                op & 1 = 1: C sends the next frame (fuzz_input.h layout, any len)
//        then [bus name length][bus name]: check_bus_name / address_of on it.
// Promises checked beyond the sanitizers, after each input has settled (both senders' last
// frames echoed back):
//   - B receives exactly the 16-byte records (from A and from C) that its filters and error mask
//     accept, each once, with __pad = 0 and not marked own;
//   - every other record from A (not 16 bytes, or len > 8) is counted by the hub as malformed,
//     and HubPort refuses to send a frame with len > 8 (EINVAL, as SocketCAN);
//   - every frame B yields is one a SocketCAN socket could deliver: len ≤ 8;
//   - a bus name is accepted exactly when it is 1..64 characters of [A-Za-z0-9_.-].
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "fuzz_input.h"
#include "hal/can/port/filter.h"
#include "hal/can/port/hub.h"
#include "hal/can/port/hub_port.h"
#include "hal/can/port/hub_protocol.h"

namespace {
using namespace torquelab::can;
using torquelab::fuzz::fail;
using torquelab::fuzz::Input;
constexpr const char* kTarget = "fuzz_can_hub";
constexpr canid_t kSentinelA = 0x7FF, kSentinelC = 0x7FE;

/// The sentinel frame of one input: its id and a serial number in the data, so a fuzzed frame
/// with the same id is not taken for it.
can_frame sentinel(canid_t id, uint64_t serial) {
  can_frame f{};
  f.can_id = id;
  f.len = 8;
  std::memcpy(f.data, &serial, sizeof serial);
  return f;
}

struct Bus {
  std::string name = "fuzz-hub-" + std::to_string(::getpid());
  Hub hub{name};
  int a = -1;  // raw client
  std::unique_ptr<HubPort> b, c;

  Bus() {
    hub.start();
    const hub_protocol::Address addr = hub_protocol::address_of(name);
    a = ::socket(AF_UNIX, SOCK_SEQPACKET | SOCK_CLOEXEC, 0);
    if (a < 0 || ::connect(a, reinterpret_cast<const sockaddr*>(&addr.addr), addr.length) < 0)
      fail(kTarget, "cannot connect the raw client");
    b = std::make_unique<HubPort>(name);
    c = std::make_unique<HubPort>(name);
    c->set_recv_own(true);
  }

  /// Waits (up to 2 s) until A reads back the echo of `s`; drops what else A reads.
  void settle_a(const can_frame& s) {
    for (int i = 0; i < 2000; ++i) {
      pollfd p{a, POLLIN, 0};
      if (::poll(&p, 1, 1) <= 0) continue;
      can_frame f{};
      if (::recv(a, &f, sizeof f, MSG_DONTWAIT) == static_cast<ssize_t>(sizeof f) && f.can_id == s.can_id &&
          f.__pad == hub_protocol::kOwnEchoMarker && std::memcmp(f.data, s.data, 8) == 0)
        return;
    }
    fail(kTarget, "the hub did not echo client A's sentinel within 2 s");
  }
  /// Waits until C receives its own `s` back.
  void settle_c(const can_frame& s) {
    for (int i = 0; i < 2000; ++i) {
      pollfd p{c->fd(), POLLIN, 0};
      if (::poll(&p, 1, 1) <= 0) continue;
      ReceivedFrame r;
      while (c->receive(r).has_frame())
        if (r.own && r.frame.can_id == s.can_id && std::memcmp(r.frame.data, s.data, 8) == 0) return;
    }
    fail(kTarget, "the hub did not echo port C's sentinel within 2 s");
  }
};

Bus& bus() {
  static Bus b;
  return b;
}

bool valid_name(const std::string& s) {
  if (s.empty() || s.size() > hub_protocol::kMaxBusName) return false;
  for (char ch : s)
    if (!((ch >= 'a' && ch <= 'z') || (ch >= 'A' && ch <= 'Z') || (ch >= '0' && ch <= '9') || ch == '_' || ch == '-' ||
          ch == '.'))
      return false;
  return true;
}

uint64_t malformed_from(const Hub& hub, std::size_t client) {
  const auto s = hub.stats();
  return s.size() > client ? s[client].malformed : 0;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  Bus& w = bus();
  Input in(data, size);

  std::vector<can_filter> filters(in.u8() % 5);
  for (auto& f : filters) f = {in.u32(), in.u32()};
  const FilterMode mode = in.u8() & 1 ? FilterMode::join : FilterMode::any;
  const can_err_mask_t err_mask = in.u32();
  const bool recv_own = in.u8() & 1;
  w.b->set_filters(filters, mode);
  w.b->set_error_mask(err_mask);
  w.b->set_recv_own(recv_own);

  const uint64_t malformed_before = malformed_from(w.hub, 0);
  uint64_t malformed_sent = 0;
  std::vector<can_frame> expected;  // what B must receive, in order
  const size_t records = in.u8() % 32;
  for (size_t k = 0; k < records && in.left() > 0; ++k) {
    if ((in.u8() & 1) == 0) {
      unsigned char record[CANFD_MTU + 1] = {};
      const size_t n = in.u8() % sizeof record;
      const auto bytes = in.take(n);
      std::memcpy(record, bytes.data(), bytes.size());
      if (n == 0) continue;  // a zero-length record reads as end of connection (hub.h)
      if (::send(w.a, record, n, MSG_NOSIGNAL) != static_cast<ssize_t>(n)) fail(kTarget, "send from A failed");
      can_frame f;
      std::memcpy(&f, record, sizeof f);
      if (n != CAN_MTU || f.len > CAN_MAX_DLEN) {  // hub.h: not a CAN frame, counted as malformed
        ++malformed_sent;
        continue;
      }
      f.__pad = 0;
      if (delivers(filters, mode, err_mask, f)) expected.push_back(f);
    } else {
      can_frame f{};
      f.can_id = in.u32();
      f.len = in.u8();
      for (auto& x : f.data) x = in.u8();
      const SendStatus st = w.c->send(f);
      if (f.len > CAN_MAX_DLEN) {  // no CAN frame: refused as PF_CAN refuses it
        if (st.ok() || st.error_number != EINVAL) fail(kTarget, "HubPort sent a frame with len > 8");
        continue;
      }
      if (!st.ok()) fail(kTarget, "send from C failed");
      f.__pad = 0;
      if (delivers(filters, mode, err_mask, f)) expected.push_back(f);
    }
  }
  // Settle both senders: each sentinel is echoed only after the hub forwarded what came before.
  static uint64_t serial = 0;
  ++serial;
  const can_frame sa = sentinel(kSentinelA, serial), sc = sentinel(kSentinelC, serial);
  if (::send(w.a, &sa, sizeof sa, MSG_NOSIGNAL) != static_cast<ssize_t>(sizeof sa)) fail(kTarget, "sentinel A");
  if (!w.c->send(sc).ok()) fail(kTarget, "sentinel C");
  for (const can_frame& f : {sa, sc})
    if (delivers(filters, mode, err_mask, f)) expected.push_back(f);
  w.settle_a(sa);
  w.settle_c(sc);

  // B's records from A and from C interleave in an order of the hub's choosing: compare as sets.
  std::vector<can_frame> got;
  ReceivedFrame r;
  while (w.b->receive(r).has_frame()) {
    if (r.own) fail(kTarget, "port B reported a frame it did not send as own");
    if (r.frame.__pad != 0) fail(kTarget, "port B delivered a frame with __pad set");
    if (r.frame.len > CAN_MAX_DLEN)
      fail(kTarget, "port B delivered a frame with len " + std::to_string(r.frame.len) + " (SocketCAN: at most 8)");
    got.push_back(r.frame);
  }
  std::vector<bool> used(expected.size(), false);
  for (const can_frame& g : got) {
    bool found = false;
    for (size_t i = 0; i < expected.size() && !found; ++i)
      if (!used[i] && std::memcmp(&expected[i], &g, sizeof g) == 0) used[i] = found = true;
    if (!found) fail(kTarget, "port B received a frame its filters do not accept or nobody sent");
  }
  for (size_t i = 0; i < expected.size(); ++i)
    if (!used[i]) fail(kTarget, "port B lost an accepted frame");
  if (malformed_from(w.hub, 0) - malformed_before != malformed_sent)
    fail(kTarget, "the hub counted " + std::to_string(malformed_from(w.hub, 0) - malformed_before) +
                      " malformed records from A, " + std::to_string(malformed_sent) + " were sent");

  const std::string name = in.text(in.u8() % 80);
  bool accepted = true;
  try {
    hub_protocol::check_bus_name(name);
    (void)hub_protocol::address_of(name);
    (void)hub_protocol::printable_address(name);
  } catch (const std::invalid_argument&) {
    accepted = false;
  }
  if (accepted != valid_name(name)) fail(kTarget, "bus name '" + name + "' judged wrongly");
  return 0;
}
