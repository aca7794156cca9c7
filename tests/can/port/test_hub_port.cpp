// The userspace hub (thread) + HubPort reproduce the SocketCAN delivery rules of
// docs/canopen.md §11/§12. Each test uses its own bus name; clients are connected one at a
// time so that hub client id k is the k-th port created.
#include <gtest/gtest.h>
#include <linux/can/error.h>
#include <sys/socket.h>
#include <unistd.h>

#include <chrono>
#include <cstring>
#include <ctime>
#include <memory>
#include <thread>
#include <vector>

#include "hal/can/port/hub.h"
#include "hal/can/port/hub_port.h"
#include "hal/can/port/hub_protocol.h"
#include "port_test_support.h"

namespace torquelab::can {
namespace {

using test::bus_name;
using test::frame;
using test::receive_within;
using test::same_bytes;
using test::wait_until;

// Connect a port and wait until the hub has accepted it (fixes the client id order).
std::unique_ptr<HubPort> join(Hub& hub, std::size_t expected_clients) {
  auto port = std::make_unique<HubPort>(hub.bus());
  EXPECT_TRUE(wait_until([&] { return hub.client_count() == expected_clients; }));
  return port;
}

// Wait until the hub has handed `count` records to client `id` (delivered or dropped), so
// every one of them is either in that client's socket queue or counted as lost.
bool settled(const Hub& hub, std::size_t id, uint64_t count) {
  return wait_until([&] {
    const auto s = hub.stats();
    return s.size() > id && s[id].frames_delivered + s[id].frames_dropped + s[id].echoes_dropped >= count;
  });
}

// Everything the port yields now (the caller has made sure the queue is settled).
std::vector<ReceivedFrame> drain(CanPort& port) {
  std::vector<ReceivedFrame> got;
  ReceivedFrame r;
  while (port.receive(r).has_frame()) got.push_back(r);
  return got;
}

std::vector<canid_t> ids(const std::vector<ReceivedFrame>& frames) {
  std::vector<canid_t> out;
  for (const auto& f : frames) out.push_back(f.frame.can_id);
  return out;
}

TEST(HubPort, FrameReachesEveryOtherClientButNotTheSender) {
  Hub hub(bus_name("deliver"));
  hub.start();
  auto a = join(hub, 1), b = join(hub, 2), c = join(hub, 3);

  const can_frame x = frame(0x181, {0x11, 0x22, 0x33});
  ASSERT_TRUE(a->send(x).ok());
  ReceivedFrame rb, rc, ra;
  ASSERT_TRUE(receive_within(*b, rb));
  ASSERT_TRUE(receive_within(*c, rc));
  EXPECT_TRUE(same_bytes(rb.frame, x));
  EXPECT_TRUE(same_bytes(rc.frame, x));
  EXPECT_FALSE(rb.own);
  EXPECT_FALSE(rc.own);

  // B answers only after it has X, and the hub finishes one record (copies and echo) before
  // reading the next: so if A had been given X, it would come before Y.
  const can_frame y = frame(0x201, {0xAA});
  ASSERT_TRUE(b->send(y).ok());
  ASSERT_TRUE(receive_within(*a, ra));
  EXPECT_TRUE(same_bytes(ra.frame, y));
  ASSERT_TRUE(receive_within(*c, rc));
  EXPECT_TRUE(same_bytes(rc.frame, y));

  // Likewise B does not get Y back: the next thing B sees is Z from C.
  const can_frame z = frame(0x301, {});
  ASSERT_TRUE(c->send(z).ok());
  ASSERT_TRUE(receive_within(*b, rb));
  EXPECT_TRUE(same_bytes(rb.frame, z));
}

TEST(HubPort, OwnFrameOnlyWithRecvOwnAndFlaggedOwn) {
  Hub hub(bus_name("own"));
  hub.start();
  auto a = join(hub, 1), b = join(hub, 2);

  a->set_recv_own(true);
  const can_frame x = frame(0x123, {1, 2, 3, 4, 5, 6, 7, 8});
  ASSERT_TRUE(a->send(x).ok());
  ReceivedFrame ra, rb;
  ASSERT_TRUE(receive_within(*a, ra));
  EXPECT_TRUE(ra.own);
  EXPECT_TRUE(same_bytes(ra.frame, x));  // marker byte zeroed, the rest untouched
  EXPECT_EQ(ra.frame.__pad, 0);
  ASSERT_TRUE(receive_within(*b, rb));
  EXPECT_FALSE(rb.own);
  EXPECT_TRUE(same_bytes(rb.frame, x));

  // recv-own off again: A's echo of Y is dropped, so B's later Z is the first thing A sees.
  a->set_recv_own(false);
  const can_frame y = frame(0x124, {9});
  ASSERT_TRUE(a->send(y).ok());
  ASSERT_TRUE(receive_within(*b, rb));
  const can_frame z = frame(0x125, {10});
  ASSERT_TRUE(b->send(z).ok());
  ASSERT_TRUE(receive_within(*a, ra));
  EXPECT_TRUE(same_bytes(ra.frame, z));
  EXPECT_FALSE(ra.own);
}

TEST(HubPort, ReceiveTimestampIsMonotonicClockAtDequeue) {
  Hub hub(bus_name("stamp"));
  hub.start();
  auto a = join(hub, 1), b = join(hub, 2);
  timespec before{}, after{};
  ::clock_gettime(CLOCK_MONOTONIC, &before);
  ASSERT_TRUE(a->send(frame(0x10, {1})).ok());
  ReceivedFrame r;
  ASSERT_TRUE(receive_within(*b, r));
  ::clock_gettime(CLOCK_MONOTONIC, &after);
  const auto ns = [](const timespec& t) { return int64_t{t.tv_sec} * 1'000'000'000 + t.tv_nsec; };
  EXPECT_GE(r.monotonic_stamp.count(), ns(before));
  EXPECT_LE(r.monotonic_stamp.count(), ns(after));
}

// A 16-byte record whose len is above 8 is no CAN frame (the kernel refuses to send one): the
// hub drops and counts it, and HubPort refuses to send it, so no port hands one to a codec.
// (Found by tests/fuzz/fuzz_can_hub: a raw client's len-33 record reached the other port.)
TEST(HubPort, AFrameLongerThanEightBytesIsNeitherSentNorDelivered) {
  Hub hub(bus_name("len9"));
  hub.start();
  auto a = join(hub, 1), b = join(hub, 2);
  const auto address = hub_protocol::address_of(hub.bus());
  const int raw = ::socket(AF_UNIX, SOCK_SEQPACKET | SOCK_CLOEXEC, 0);
  ASSERT_GE(raw, 0);
  ASSERT_EQ(::connect(raw, reinterpret_cast<const sockaddr*>(&address.addr), address.length), 0);
  ASSERT_TRUE(wait_until([&] { return hub.client_count() == 3; }));

  can_frame too_long = frame(0x181, {1, 2, 3, 4, 5, 6, 7, 8});
  too_long.len = 33;
  const SendStatus st = a->send(too_long);
  EXPECT_EQ(st.result, SendResult::error);
  EXPECT_EQ(st.error_number, EINVAL);
  ASSERT_EQ(::send(raw, &too_long, sizeof too_long, 0), 16);
  const can_frame good = frame(0x42, {0x42});
  ASSERT_EQ(::send(raw, &good, sizeof good, 0), 16);
  ReceivedFrame r;
  ASSERT_TRUE(receive_within(*b, r));
  EXPECT_TRUE(same_bytes(r.frame, good)) << "the len-33 record was delivered";
  EXPECT_FALSE(b->receive(r).has_frame());
  EXPECT_EQ(hub.stats()[2].malformed, 1u);
  EXPECT_EQ(hub.stats()[2].frames_received, 1u);
  ::close(raw);
}

// A raw client whose socket stamps each record as it is queued to it (SO_TIMESTAMPNS).
int stamped_client(const Hub& hub) {
  const auto address = hub_protocol::address_of(hub.bus());
  const int fd = ::socket(AF_UNIX, SOCK_SEQPACKET | SOCK_CLOEXEC, 0);
  const int on = 1;
  if (fd < 0 || ::setsockopt(fd, SOL_SOCKET, SO_TIMESTAMPNS, &on, sizeof on) < 0 ||
      ::connect(fd, reinterpret_cast<const sockaddr*>(&address.addr), address.length) < 0)
    ADD_FAILURE() << "cannot connect a raw client to " << hub.bus() << ": " << std::strerror(errno);
  return fd;
}

struct Stamped {
  can_frame frame{};
  int64_t ns = -1;  // CLOCK_REALTIME when the hub queued it to this client
};
// The next record queued to `fd` (which must hold one), with its kernel stamp.
Stamped recv_stamped(int fd) {
  Stamped out;
  iovec iov{&out.frame, sizeof out.frame};
  alignas(cmsghdr) unsigned char control[CMSG_SPACE(sizeof(timespec))];
  msghdr m{};
  m.msg_iov = &iov;
  m.msg_iovlen = 1;
  m.msg_control = control;
  m.msg_controllen = sizeof control;
  if (::recvmsg(fd, &m, MSG_DONTWAIT) != static_cast<ssize_t>(sizeof out.frame)) {
    ADD_FAILURE() << "no record queued";
    return out;
  }
  for (cmsghdr* c = CMSG_FIRSTHDR(&m); c; c = CMSG_NXTHDR(&m, c))
    if (c->cmsg_level == SOL_SOCKET && c->cmsg_type == SCM_TIMESTAMPNS) {
      timespec ts;
      std::memcpy(&ts, CMSG_DATA(c), sizeof ts);
      out.ns = int64_t{ts.tv_sec} * 1'000'000'000 + ts.tv_nsec;
    }
  return out;
}

// As on a SocketCAN bus, a sender that has read its own echo may rely on every other client
// having the frame: a master that sees its SYNC echoed knows the drives have it. The kernel's
// stamps on the two receiving sockets show the order in which the hub queued them. Both clients
// send in the same service() turn, the first-connected first, so the hub (which used to send
// each client's queue in connection order) would have echoed the first client's frames before
// the second had them. (Found by tests/fuzz/fuzz_can_hub: "port B lost an accepted frame".)
TEST(HubPort, AnEchoLeavesTheHubOnlyAfterEveryOtherClientHasTheFrame) {
  Hub hub(bus_name("echo-order"));  // serviced from this thread: one turn relays both bursts
  const int a = stamped_client(hub), b = stamped_client(hub);
  hub.service();
  ASSERT_EQ(hub.client_count(), 2u);
  constexpr int kEach = 5;
  for (int k = 0; k < kEach; ++k) {
    const can_frame fa = frame(0x100 + k, {uint8_t(k)}), fb = frame(0x200 + k, {uint8_t(k)});
    ASSERT_EQ(::send(a, &fa, sizeof fa, 0), 16);
    ASSERT_EQ(::send(b, &fb, sizeof fb, 0), 16);
  }
  hub.service();
  // Each client's queue, in order: its own echoes and the other's copies, as the hub relayed them
  // (A's records first: A is client 0).
  std::vector<Stamped> at_a, at_b;
  for (int k = 0; k < 2 * kEach; ++k) {
    at_a.push_back(recv_stamped(a));
    at_b.push_back(recv_stamped(b));
  }
  int checked = 0;
  for (const auto& [sender, other] : {std::pair{&at_a, &at_b}, std::pair{&at_b, &at_a}})
    for (const Stamped& echo : *sender) {
      if (echo.frame.__pad != hub_protocol::kOwnEchoMarker) continue;
      for (const Stamped& copy : *other)
        if (copy.frame.can_id == echo.frame.can_id) {
          ++checked;
          EXPECT_LE(copy.ns, echo.ns) << "frame 0x" << std::hex << echo.frame.can_id
                                      << " was echoed to its sender before the other client had it";
        }
    }
  EXPECT_EQ(checked, 2 * kEach);
  ::close(a);
  ::close(b);
}

TEST(HubPort, RecordsAreSixteenByteFramesPreservedByteForByte) {
  Hub hub(bus_name("records"));
  hub.start();
  auto a = join(hub, 1), b = join(hub, 2);
  // A raw client on the wire, to see the records themselves.
  const auto address = hub_protocol::address_of(hub.bus());
  const int raw = ::socket(AF_UNIX, SOCK_SEQPACKET | SOCK_CLOEXEC, 0);
  ASSERT_GE(raw, 0);
  ASSERT_EQ(::connect(raw, reinterpret_cast<const sockaddr*>(&address.addr), address.length), 0);
  ASSERT_TRUE(wait_until([&] { return hub.client_count() == 3; }));

  std::vector<can_frame> sent;
  for (uint8_t len = 0; len <= 8; ++len) {
    can_frame f{};
    f.can_id = (len % 2 ? 0x1ABCDE00u | CAN_EFF_FLAG : 0x700u) + len;
    f.len = len;
    for (uint8_t i = 0; i < len; ++i) f.data[i] = static_cast<uint8_t>(0xF0 ^ (len * 16 + i));
    sent.push_back(f);
  }
  can_frame rtr{};
  rtr.can_id = 0x7E5 | CAN_RTR_FLAG;
  rtr.len = 8;  // an RTR requests 8 bytes and carries none
  sent.push_back(rtr);
  for (const can_frame& f : sent) ASSERT_TRUE(a->send(f).ok());

  for (const can_frame& f : sent) {
    ReceivedFrame r;
    ASSERT_TRUE(receive_within(*b, r));
    EXPECT_TRUE(same_bytes(r.frame, f)) << std::hex << f.can_id;
    alignas(8) unsigned char record[100];
    const ssize_t n = ::recv(raw, record, sizeof record, 0);
    ASSERT_EQ(n, 16);
    EXPECT_EQ(std::memcmp(record, &f, 16), 0);
  }

  // Records that are not 16 bytes are discarded and counted; the next good one goes through.
  const unsigned char short_record[8] = {1, 2, 3, 4, 5, 6, 7, 8};
  unsigned char long_record[20] = {};
  ASSERT_EQ(::send(raw, short_record, sizeof short_record, 0), 8);
  ASSERT_EQ(::send(raw, long_record, sizeof long_record, 0), 20);
  const can_frame good = frame(0x42, {0x42});
  ASSERT_EQ(::send(raw, &good, sizeof good, 0), 16);
  ReceivedFrame r;
  ASSERT_TRUE(receive_within(*b, r));
  EXPECT_TRUE(same_bytes(r.frame, good));
  EXPECT_EQ(hub.stats()[2].malformed, 2u);
  EXPECT_EQ(hub.stats()[2].frames_received, 1u);

  // The wire convention: the raw sender gets its own record back with the marker in __pad.
  alignas(8) unsigned char echo[100];
  ASSERT_EQ(::recv(raw, echo, sizeof echo, 0), 16);
  can_frame echoed;
  std::memcpy(&echoed, echo, 16);
  EXPECT_EQ(echoed.__pad, hub_protocol::kOwnEchoMarker);
  echoed.__pad = 0;
  EXPECT_TRUE(same_bytes(echoed, good));
  ::close(raw);
}

TEST(HubPort, FiltersApplyPerClientWithTheKernelRule) {
  Hub hub(bus_name("filters"));
  hub.start();
  auto a = join(hub, 1);
  auto range = join(hub, 2);    // 0x180..0x1FF
  auto joined = join(hub, 3);   // odd IDs in 0x100..0x1FF
  auto nothing = join(hub, 4);  // empty list
  auto all = join(hub, 5);      // default
  range->set_filters({{0x180, 0x780}}, FilterMode::any);
  joined->set_filters({{0x100, 0x700}, {0x001, 0x001}}, FilterMode::join);
  nothing->set_filters({}, FilterMode::any);

  const std::vector<canid_t> sent = {0x100, 0x101, 0x180, 0x1FF, 0x200, 0x181};
  for (canid_t id : sent) ASSERT_TRUE(a->send(frame(id, {})).ok());
  for (std::size_t id = 1; id <= 4; ++id) ASSERT_TRUE(settled(hub, id, sent.size()));

  EXPECT_EQ(ids(drain(*range)), (std::vector<canid_t>{0x180, 0x1FF, 0x181}));
  EXPECT_EQ(ids(drain(*joined)), (std::vector<canid_t>{0x101, 0x1FF, 0x181}));
  EXPECT_TRUE(drain(*nothing).empty());
  EXPECT_EQ(ids(drain(*all)), sent);
}

TEST(HubPort, ErrorFramesOnlyToClientsWhoseMaskMatches) {
  Hub hub(bus_name("errors"));
  hub.start();
  auto controller = join(hub, 1);  // the test "controller" that injects error frames
  auto none = join(hub, 2), busoff_only = join(hub, 3), every = join(hub, 4), errors_no_data = join(hub, 5);
  busoff_only->set_error_mask(CAN_ERR_BUSOFF);
  every->set_error_mask(CAN_ERR_MASK);
  errors_no_data->set_error_mask(CAN_ERR_BUSOFF);
  errors_no_data->set_filters({}, FilterMode::any);

  can_frame busoff{};
  busoff.can_id = CAN_ERR_FLAG | CAN_ERR_BUSOFF;
  busoff.len = CAN_ERR_DLC;
  can_frame warning{};
  warning.can_id = CAN_ERR_FLAG | CAN_ERR_CRTL;
  warning.len = CAN_ERR_DLC;
  warning.data[1] = CAN_ERR_CRTL_RX_WARNING;
  const can_frame heartbeat = frame(0x705, {0x05});
  for (const can_frame& f : {busoff, warning, heartbeat}) ASSERT_TRUE(controller->send(f).ok());
  for (std::size_t id = 1; id <= 4; ++id) ASSERT_TRUE(settled(hub, id, 3));

  EXPECT_EQ(ids(drain(*none)), (std::vector<canid_t>{0x705}));
  EXPECT_EQ(ids(drain(*busoff_only)), (std::vector<canid_t>{busoff.can_id, 0x705}));
  const auto got = drain(*every);
  ASSERT_EQ(ids(got), (std::vector<canid_t>{busoff.can_id, warning.can_id, 0x705}));
  EXPECT_TRUE(same_bytes(got[1].frame, warning));  // class detail in data[1] preserved
  EXPECT_EQ(ids(drain(*errors_no_data)), (std::vector<canid_t>{busoff.can_id}));
}

TEST(HubPort, FullReceiverLosesFramesCountedWhileSenderAndBusCarryOn) {
  Hub hub(bus_name("full"));
  hub.start();
  auto sender = join(hub, 1), stuck = join(hub, 2), listener = join(hub, 3);

  // Far more than a receive queue holds (§12: a few hundred 16-byte records).
  constexpr uint32_t kFrames = 3000;
  std::chrono::nanoseconds longest_send{0};
  int tx_full = 0;
  for (uint32_t seq = 0; seq < kFrames;) {
    can_frame f = frame(0x200, {});
    f.len = 4;
    std::memcpy(f.data, &seq, 4);
    const auto t0 = std::chrono::steady_clock::now();
    const SendStatus s = sender->send(f);
    longest_send = std::max(longest_send, std::chrono::steady_clock::now() - t0);
    if (s.ok()) {
      ++seq;
    } else {
      ASSERT_EQ(s.result, SendResult::tx_queue_full) << s.message();
      ++tx_full;  // the hub is behind: wait for room, as a caller would poll for POLLOUT
      pollfd p{sender->fd(), POLLOUT, 0};
      ::poll(&p, 1, 100);
    }
  }
  // Non-blocking: no call waited for the hub (generous bound for a loaded 2-core machine).
  EXPECT_LT(longest_send, std::chrono::milliseconds(100));
  ASSERT_TRUE(wait_until([&] { return hub.stats()[0].frames_received == kFrames; }));
  ASSERT_TRUE(settled(hub, 1, kFrames));
  ASSERT_TRUE(settled(hub, 2, kFrames));

  const HubClientStats s = hub.stats()[1];
  EXPECT_GT(s.frames_dropped, 0u);
  EXPECT_GT(s.frames_delivered, 0u);
  EXPECT_EQ(s.frames_delivered + s.frames_dropped, kFrames);

  // The listener drains its queue; then, with `stuck` still full, a new frame still reaches
  // it: one full receiver does not stall the bus.
  drain(*listener);
  const can_frame probe = frame(0x300, {0x99});
  ASSERT_TRUE(sender->send(probe).ok());
  ReceivedFrame r;
  ASSERT_TRUE(receive_within(*listener, r));
  EXPECT_TRUE(same_bytes(r.frame, probe));
  ASSERT_TRUE(wait_until([&] { return hub.stats()[1].frames_dropped == s.frames_dropped + 1; }));

  // What the stuck client finally reads is exactly what the hub says it delivered: the first
  // frames, in order, with no gap (the loss is the tail, once its queue was full).
  const auto got = drain(*stuck);
  ASSERT_EQ(got.size(), s.frames_delivered);
  for (uint32_t i = 0; i < got.size(); ++i) {
    uint32_t seq;
    std::memcpy(&seq, got[i].frame.data, 4);
    ASSERT_EQ(seq, i);
  }
  std::printf("receive queue held %llu frames, %llu dropped; sender saw tx-full %d times\n",
              static_cast<unsigned long long>(s.frames_delivered), static_cast<unsigned long long>(s.frames_dropped),
              tx_full);
}

TEST(HubPort, HubThatDoesNotDrainGivesTxQueueFull) {
  // A fake hub: listens on the bus address, accepts, never reads.
  const std::string bus = bus_name("nodrain");
  const auto address = hub_protocol::address_of(bus);
  const int listener = ::socket(AF_UNIX, SOCK_SEQPACKET | SOCK_CLOEXEC, 0);
  ASSERT_GE(listener, 0);
  ASSERT_EQ(::bind(listener, reinterpret_cast<const sockaddr*>(&address.addr), address.length), 0);
  ASSERT_EQ(::listen(listener, 4), 0);
  HubPort port(bus);
  const int accepted = ::accept(listener, nullptr, nullptr);
  ASSERT_GE(accepted, 0);

  int ok = 0;
  SendStatus s;
  const auto t0 = std::chrono::steady_clock::now();
  for (int i = 0; i < 100000; ++i) {
    s = port.send(frame(0x080, {}));
    if (!s.ok()) break;
    ++ok;
  }
  const auto elapsed = std::chrono::steady_clock::now() - t0;
  EXPECT_EQ(s.result, SendResult::tx_queue_full) << s.message();
  EXPECT_GT(ok, 0);
  EXPECT_LT(ok, 100000);
  EXPECT_LT(elapsed, std::chrono::seconds(5));
  EXPECT_NE(s.message().find("tx queue full"), std::string::npos);
  // Still full on the next try, and each try returns at once.
  EXPECT_EQ(port.send(frame(0x080, {})).result, SendResult::tx_queue_full);
  ::close(accepted);
  ::close(listener);
}

TEST(HubPort, TwoBusesDoNotHearEachOther) {
  Hub left(bus_name("left")), right(bus_name("right"));
  left.start();
  right.start();
  auto l1 = join(left, 1), l2 = join(left, 2);
  auto r1 = join(right, 1), r2 = join(right, 2);

  ASSERT_TRUE(l1->send(frame(0x111, {1})).ok());
  ASSERT_TRUE(r1->send(frame(0x222, {2})).ok());
  ReceivedFrame got;
  ASSERT_TRUE(receive_within(*l2, got));
  EXPECT_EQ(got.frame.can_id, 0x111u);
  ASSERT_TRUE(receive_within(*r2, got));
  EXPECT_EQ(got.frame.can_id, 0x222u);
  ASSERT_TRUE(settled(left, 1, 1));
  ASSERT_TRUE(settled(right, 1, 1));
  EXPECT_TRUE(drain(*l2).empty());
  EXPECT_TRUE(drain(*r2).empty());
  EXPECT_EQ(left.stats()[0].frames_received + left.stats()[1].frames_received, 1u);
  EXPECT_EQ(right.stats()[0].frames_received + right.stats()[1].frames_received, 1u);
}

TEST(HubPort, ClientThatLeavesIsForgottenAndTheBusGoesOn) {
  Hub hub(bus_name("leave"));
  hub.start();
  auto a = join(hub, 1);
  { auto b = join(hub, 2); }
  ASSERT_TRUE(wait_until([&] { return hub.client_count() == 1; }));
  EXPECT_FALSE(hub.stats()[1].connected);
  auto c = join(hub, 2);
  ASSERT_TRUE(a->send(frame(0x77, {7})).ok());
  ReceivedFrame r;
  ASSERT_TRUE(receive_within(*c, r));
  EXPECT_EQ(r.frame.can_id, 0x77u);
}

TEST(HubPort, PortSeesTheHubGoAway) {
  auto hub = std::make_unique<Hub>(bus_name("gone"));
  hub->start();
  auto a = join(*hub, 1);
  hub.reset();
  ReceivedFrame r;
  const ReceiveStatus s = a->receive(r);
  EXPECT_EQ(s.result, ReceiveResult::error);
  EXPECT_NE(s.message().find("closed"), std::string::npos) << s.message();
  EXPECT_EQ(a->send(frame(0x1, {})).result, SendResult::error);
}

TEST(HubPort, OpeningWithoutAHubThrowsWithAdvice) {
  const std::string bus = bus_name("nohub");
  try {
    HubPort port(bus);
    FAIL() << "connected to a bus nobody serves";
  } catch (const CanPortError& e) {
    const std::string what = e.what();
    EXPECT_EQ(e.port(), bus);
    EXPECT_EQ(e.error_number(), ECONNREFUSED);
    EXPECT_NE(what.find(bus), std::string::npos) << what;
    EXPECT_NE(what.find(std::strerror(ECONNREFUSED)), std::string::npos) << what;
    EXPECT_NE(what.find("torquelab-can-hub --bus " + bus), std::string::npos) << what;
  }
}

TEST(HubPort, SecondHubOnTheSameBusIsRefused) {
  Hub first(bus_name("twice"));
  try {
    Hub second(first.bus());
    FAIL() << "two hubs on one bus";
  } catch (const CanPortError& e) {
    EXPECT_EQ(e.error_number(), EADDRINUSE);
    EXPECT_NE(std::string(e.what()).find("another hub"), std::string::npos) << e.what();
  }
}

TEST(HubPort, BadBusNamesAndFilterCountsAreRejectedByValue) {
  EXPECT_THROW({ Hub h(""); }, std::invalid_argument);
  EXPECT_THROW({ Hub h("has/slash"); }, std::invalid_argument);
  EXPECT_THROW({ HubPort p(std::string(65, 'x')); }, std::invalid_argument);
  try {
    HubPort port("bad name");
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("'bad name'"), std::string::npos) << e.what();
  }
  Hub hub(bus_name("limits"));
  hub.start();
  HubPort port(hub.bus());
  EXPECT_NO_THROW(port.set_filters(std::vector<can_filter>(512, can_filter{0, 0}), FilterMode::any));
  EXPECT_THROW(port.set_filters(std::vector<can_filter>(513, can_filter{0, 0}), FilterMode::any),
               std::invalid_argument);
}

}  // namespace
}  // namespace torquelab::can

namespace torquelab::can {
namespace {

// The hub's local port (the arm emulator's side of its own hubs): a frame a socket client
// sent is handed on with the time it was sent (the kernel's stamp), not the time the owner
// got round to servicing the hub; the owner's frames reach the socket clients after flush().
TEST(HubLocalPort, FramesCarryTheTimeTheirSenderPutThemOnTheBus) {
  Hub hub(test::bus_name("local"));
  auto local = hub.local_port();
  HubPort client(hub.bus());
  hub.service();  // accepts the client
  can_frame f{};
  f.can_id = 0x80;
  const auto sent = monotonic_now();
  ASSERT_TRUE(client.send(f).ok());
  std::this_thread::sleep_for(std::chrono::milliseconds(30));  // the owner is late
  hub.service();
  ReceivedFrame rx;
  ASSERT_TRUE(local->receive(rx).has_frame());
  EXPECT_EQ(rx.frame.can_id, 0x80u);
  EXPECT_LT(std::abs((rx.monotonic_stamp - sent).count()), 5'000'000) << "stamped at the send, not 30 ms later";
  // The owner's answer reaches the client once flushed.
  can_frame answer{};
  answer.can_id = 0x185;
  answer.len = 2;
  ASSERT_TRUE(local->send(answer).ok());
  hub.flush();
  ASSERT_TRUE(test::wait_until([&] { return client.receive(rx).has_frame(); }));
  EXPECT_EQ(rx.frame.can_id, 0x185u);
}

}  // namespace
}  // namespace torquelab::can
