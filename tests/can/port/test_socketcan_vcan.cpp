// SocketCAN on a real kernel's vcan interface: what the kernel's CAN layer does that the hub
// reproduces (own-frame flag, filters), what it does that no stand-in shows (an interface taken
// down and brought up under a running master, txqueuelen), and link_kind, which lets the HAL run
// lockstep on vcan only. scripts/test-socketcan runs this in a VM with Debian's kernel, on vcan0
// (TORQUELAB_VCAN names another). Without kernel CAN, or without the interface, every test that
// needs it is SKIPPED with the reason (never passed). The down/up test runs `ip link` on the
// interface, so it needs root and refuses any interface whose link kind is not vcan.
#include <gtest/gtest.h>
#include <linux/can/raw.h>
#include <net/if.h>
#include <poll.h>
#include <spawn.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "can/master/fake_cst_node.h"
#include "hal/can/master/can_backend.h"
#include "hal/can/port/filter.h"
#include "hal/can/port/socketcan_port.h"

namespace torquelab::can {
namespace {

std::string vcan() {
  const char* name = std::getenv("TORQUELAB_VCAN");
  return name && *name ? name : "vcan0";
}

// Empty when vcan() can be opened and is a vcan; else why not (the skip reason).
std::string unavailable() {
  try {
    SocketCanPort probe(vcan());
  } catch (const std::exception& e) {
    return std::string("needs a kernel with SocketCAN and ") + vcan() +
           " (`ip link add dev vcan0 type vcan && ip link set vcan0 up`; scripts/test-socketcan boots one): " +
           e.what();
  }
  const std::string kind = link_kind(vcan());
  if (kind != "vcan") return vcan() + " has link kind '" + kind + "', not vcan: these tests need a virtual bus";
  return {};
}

#define REQUIRE_VCAN()                                         \
  do {                                                         \
    if (const std::string why = unavailable(); !why.empty()) { \
      GTEST_SKIP() << why;                                     \
    }                                                          \
  } while (0)

bool receive_within(CanPort& port, ReceivedFrame& out, int timeout_ms) {
  for (int waited = 0; waited <= timeout_ms; waited += 5) {
    const auto s = port.receive(out);
    if (s.has_frame()) return true;
    if (s.result == ReceiveResult::error) return false;
    pollfd p{port.fd(), POLLIN, 0};
    ::poll(&p, 1, 5);
  }
  return false;
}

can_frame frame(canid_t id, uint8_t len = 1) {
  can_frame f{};
  f.can_id = id;
  f.len = len;
  for (int i = 0; i < len; ++i) f.data[i] = static_cast<uint8_t>(id + i);
  return f;
}

// Runs iproute2's `ip` with these words (no shell: a busybox sh would run its own `ip` applet,
// which lacks txqueuelen); its exit status, or −1.
int ip(const std::vector<std::string>& words) {
  std::vector<char*> argv{const_cast<char*>("ip")};
  for (const auto& w : words) argv.push_back(const_cast<char*>(w.c_str()));
  argv.push_back(nullptr);
  pid_t pid = 0;
  if (::posix_spawnp(&pid, "ip", nullptr, nullptr, argv.data(), environ) != 0) return -1;
  int status = 0;
  if (::waitpid(pid, &status, 0) != pid) return -1;
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

// Linux: the echo of a frame a socket sent reaches that socket only with CAN_RAW_RECV_OWN_MSGS,
// and recvmsg flags it MSG_CONFIRM (sent by this socket) and MSG_DONTROUTE (sent on this host);
// another socket on the same interface gets the frame with neither flag.
TEST(SocketCanVcan, OwnFrameEchoIsFlaggedMsgConfirmByTheKernel) {
  REQUIRE_VCAN();
  const unsigned index = ::if_nametoindex(vcan().c_str());
  auto raw_socket = [&] {
    const int s = ::socket(PF_CAN, SOCK_RAW | SOCK_NONBLOCK | SOCK_CLOEXEC, CAN_RAW);
    sockaddr_can a{};
    a.can_family = AF_CAN;
    a.can_ifindex = static_cast<int>(index);
    EXPECT_EQ(::bind(s, reinterpret_cast<sockaddr*>(&a), sizeof a), 0) << std::strerror(errno);
    return s;
  };
  const int sender = raw_socket(), other = raw_socket();
  const int on = 1;
  ASSERT_EQ(::setsockopt(sender, SOL_CAN_RAW, CAN_RAW_RECV_OWN_MSGS, &on, sizeof on), 0);
  const can_frame f = frame(0x321, 8);
  ASSERT_EQ(::write(sender, &f, sizeof f), static_cast<ssize_t>(sizeof f));
  auto receive = [](int s, can_frame& out) -> std::optional<int> {
    pollfd p{s, POLLIN, 0};
    if (::poll(&p, 1, 1000) != 1) return std::nullopt;
    iovec iov{&out, sizeof out};
    msghdr m{};
    m.msg_iov = &iov;
    m.msg_iovlen = 1;
    if (::recvmsg(s, &m, 0) != static_cast<ssize_t>(sizeof out)) return std::nullopt;
    return m.msg_flags;
  };
  can_frame got{};
  const auto own_flags = receive(sender, got);
  ASSERT_TRUE(own_flags.has_value()) << "no echo on the sender with CAN_RAW_RECV_OWN_MSGS";
  EXPECT_TRUE(*own_flags & MSG_CONFIRM);
  EXPECT_TRUE(*own_flags & MSG_DONTROUTE);
  EXPECT_EQ(std::memcmp(&got, &f, sizeof f), 0);
  const auto other_flags = receive(other, got);
  ASSERT_TRUE(other_flags.has_value());
  EXPECT_FALSE(*other_flags & MSG_CONFIRM);
  EXPECT_TRUE(*other_flags & MSG_DONTROUTE);  // still sent on this host
  ::close(sender);
  ::close(other);

  // The port reads the same flag: own on the sender's echo, not on the other port's copy.
  SocketCanPort a(vcan()), b(vcan());
  a.set_recv_own(true);
  ASSERT_TRUE(a.send(f).ok());
  ReceivedFrame r;
  ASSERT_TRUE(receive_within(a, r, 1000));
  EXPECT_TRUE(r.own);
  ASSERT_TRUE(receive_within(b, r, 1000));
  EXPECT_FALSE(r.own);
}

// Linux: CAN_RAW_FILTER / CAN_RAW_JOIN_FILTERS decide per socket in the kernel which frames it
// receives; the hub's userspace rule (filter.h) must decide the same for every frame.
TEST(SocketCanVcan, KernelFiltersAgreeWithTheHubsRule) {
  REQUIRE_VCAN();
  const std::vector<std::pair<std::vector<can_filter>, FilterMode>> cases = {
      {{{0x080, CAN_SFF_MASK}, {0x180, 0x780}}, FilterMode::any},
      {{{0x100, 0x700 | CAN_EFF_FLAG}}, FilterMode::any},
      {{{0x123 | CAN_INV_FILTER, CAN_SFF_MASK}}, FilterMode::any},
      {{{0x000, 0x001}, {0x100, 0x100}}, FilterMode::join},
      {{{0x12345 | CAN_EFF_FLAG, CAN_EFF_MASK | CAN_EFF_FLAG}}, FilterMode::any},
      {{}, FilterMode::any},
  };
  std::vector<can_frame> sent;
  for (canid_t id : {0x000u, 0x001u, 0x07Fu, 0x080u, 0x081u, 0x101u, 0x123u, 0x180u, 0x1FFu, 0x200u, 0x301u, 0x7FFu})
    sent.push_back(frame(id));
  sent.push_back(frame(0x12345 | CAN_EFF_FLAG));
  sent.push_back(frame(0x100 | CAN_EFF_FLAG));
  sent.push_back(frame(0x080 | CAN_RTR_FLAG, 0));
  for (size_t c = 0; c < cases.size(); ++c) {
    SocketCanPort tx(vcan()), rx(vcan());
    rx.set_filters(cases[c].first, cases[c].second);
    std::vector<canid_t> expected, got;
    for (const can_frame& f : sent) {  // vcan delivers at write time: all are queued at rx after the loop
      ASSERT_TRUE(tx.send(f).ok());
      if (accepts(cases[c].first, cases[c].second, f)) expected.push_back(f.can_id);
    }
    ReceivedFrame r;
    while (receive_within(rx, r, 200)) got.push_back(r.frame.can_id);
    EXPECT_EQ(got, expected) << "filter case " << c;
  }
}

// Linux: `ip link set vcan0 down` makes every bound CAN_RAW socket report ENETDOWN (and POLLERR),
// the socket stays bound and works again after `up`, and a socket opened while it is down sees
// IFF_UP clear. The master faults the drives on the bus naming it; RESET reopens the bus
// (CanBackend::reset, a new SocketCanPort) and runs the drive's bring-up again once it is up.
TEST(SocketCanVcan, InterfaceDownIsNamedAndResetReopensItAfterUp) {
  REQUIRE_VCAN();
  const std::string bus = vcan();
  struct BringBackUp {
    std::string bus;
    ~BringBackUp() { ip({"link", "set", bus, "up"}); }
  } guard{bus};
  using master::CanBackend;
  using master::CanBackendConfig;
  CanBackendConfig c;
  c.cycle_hz = 1000;
  c.rx_wait_us = 1000;
  // Wall-clock limits wide enough for a guest under plain emulation (scripts/test-socketcan):
  // this test is about the interface, not about timing.
  c.tpdo_timeout_ms = 1000;
  c.heartbeat_timeout_ms = 3000;
  c.drive_watch_master_ms = 3000;
  c.buses.push_back({bus, "socketcan", 1'000'000, ""});
  CanBackendConfig::Joint j;
  j.name = "joint_a1";
  j.bus = bus;
  j.node = 5;
  j.encoder_counts_per_rev = 65536;
  j.gear_ratio = 100;
  j.rated_torque_mNm = 640;
  c.joints.push_back(j);
  test::PortNode<SocketCanPort> node(bus, 5);
  CanBackend backend(c);
  backend.bring_up(std::chrono::milliseconds(5000));
  hal::Drive* d = backend.drives()[0];
  auto cycles = [&](int n) {
    for (int i = 0; i < n; ++i) {
      backend.read();
      if (d->state() == hal::DriveState::Enabled) d->write_torque(0);
      backend.write();
    }
  };
  d->enable();
  cycles(20);
  ASSERT_EQ(d->state(), hal::DriveState::Enabled) << backend.master().drive(0).fault_message();

  ASSERT_EQ(ip({"link", "set", bus, "down"}), 0) << "ip link set " << bus << " down (needs root)";
  cycles(5);
  EXPECT_EQ(d->state(), hal::DriveState::Fault);
  const std::string fault = backend.master().drive(0).fault_message();
  EXPECT_NE(fault.find("bus " + bus), std::string::npos) << fault;
  EXPECT_NE(fault.find(std::strerror(ENETDOWN)), std::string::npos) << fault;
  try {  // a port opened now says the interface is down, by name
    SocketCanPort late(bus);
    ADD_FAILURE() << "a SocketCanPort opened on a down interface";
  } catch (const CanPortError& e) {
    EXPECT_EQ(e.error_number(), ENETDOWN);
    EXPECT_NE(std::string(e.what()).find(bus + " is down"), std::string::npos) << e.what();
  }
  backend.reset();  // still down: the bus stays latched, with the reason
  EXPECT_NE(backend.last_reopen_error().find("bus " + bus + " could not be reopened"), std::string::npos)
      << backend.last_reopen_error();

  ASSERT_EQ(ip({"link", "set", bus, "up"}), 0);
  backend.reset();
  EXPECT_EQ(backend.last_reopen_error(), "");
  cycles(5);
  EXPECT_EQ(d->state(), hal::DriveState::Disabled) << backend.master().drive(0).fault_message();
  d->enable();
  cycles(20);
  EXPECT_EQ(d->state(), hal::DriveState::Enabled) << backend.master().drive(0).fault_message();
}

// Linux: vcan has no queue (txqueuelen 0 at creation, noqueue qdisc): a write is delivered to the
// other sockets at once, so however long the burst no write fails with ENOBUFS — the back-pressure
// a real controller's full queue gives (can_port.h, tx_queue_full) cannot be produced on vcan.
// SIOCGIFTXQLEN reads what `ip link set … txqueuelen` wrote and what sysfs shows.
TEST(SocketCanVcan, TxQueueLenIsTheKernelsAndVcanNeverPushesBack) {
  REQUIRE_VCAN();
  const std::string bus = vcan();
  auto txqueuelen = [&]() {
    const int s = ::socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
    ifreq ifr{};
    std::strncpy(ifr.ifr_name, bus.c_str(), IFNAMSIZ - 1);
    const int r = ::ioctl(s, SIOCGIFTXQLEN, &ifr);
    ::close(s);
    return r == 0 ? ifr.ifr_qlen : -1;
  };
  const int before = txqueuelen();
  ASSERT_GE(before, 0) << std::strerror(errno);
  std::ifstream sys("/sys/class/net/" + bus + "/tx_queue_len");
  int from_sysfs = -1;
  if (sys >> from_sysfs) {
    EXPECT_EQ(from_sysfs, before);
  }
  ASSERT_EQ(ip({"link", "set", bus, "txqueuelen", "3"}), 0) << "needs root";
  EXPECT_EQ(txqueuelen(), 3);
  SocketCanPort tx(bus), rx(bus);
  int full = 0;
  constexpr int kBurst = 2000;
  for (int i = 0; i < kBurst; ++i)
    if (!tx.send(frame(0x200 + (i & 0xFF))).ok()) ++full;
  EXPECT_EQ(full, 0) << "vcan pushed back on " << full << " of " << kBurst << " writes";
  int received = 0;
  ReceivedFrame r;
  while (receive_within(rx, r, 100)) ++received;
  EXPECT_GT(received, 0);
  EXPECT_LE(received, kBurst);  // the rest, if any, overflowed rx's receive buffer (dropped at rx)
  ip({"link", "set", bus, "txqueuelen", std::to_string(before)});
  EXPECT_EQ(txqueuelen(), before);
}

// link_kind reads IFLA_INFO_KIND over rtnetlink: "vcan" for a virtual bus; none for the loopback
// (which has no link info); a missing interface is ENODEV, named. The HAL allows lockstep only on
// the virtual kinds.
TEST(SocketCanLinkKind, VcanIsVirtualLoopbackHasNoKindMissingIsNamed) {
  EXPECT_EQ(link_kind("lo"), "");
  try {
    link_kind("nosuchcan9");
    ADD_FAILURE() << "no error for a missing interface";
  } catch (const CanPortError& e) {
    EXPECT_EQ(e.error_number(), ENODEV);
    EXPECT_NE(std::string(e.what()).find("nosuchcan9"), std::string::npos) << e.what();
  }
  EXPECT_TRUE(is_virtual_can_kind("vcan"));
  EXPECT_TRUE(is_virtual_can_kind("vxcan"));
  EXPECT_FALSE(is_virtual_can_kind("can"));
  EXPECT_FALSE(is_virtual_can_kind(""));
}

TEST(SocketCanLinkKind, VcanInterfaceReportsVcan) {
  REQUIRE_VCAN();  // (unavailable() itself checks the kind; this says it as a test)
  EXPECT_EQ(link_kind(vcan()), "vcan");
}

}  // namespace
}  // namespace torquelab::can
