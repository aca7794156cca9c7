// CanMaster / CanBackend with fake CST nodes on the userspace hub: bring-up, the 1 kHz cycle
// against a closed form, heartbeat loss, EMCY, missing TPDOs, and the bus budget
// (docs/canopen.md §5–§9, §13).
#include <gtest/gtest.h>
#include <sys/prctl.h>

#include <algorithm>

#include <chrono>
#include <cstdio>
#include <cmath>
#include <thread>

#include "can/master/fake_cst_node.h"
#include "can/port/port_test_support.h"
#include "hal/can/master/can_backend.h"
#include "hal/can/port/hub.h"
#include "support/sanitized.h"
#include "support/alloc_guard.h"

namespace torquelab::can::master {
namespace {

using test::FakeCstNode;
using test::HubNode;

CanBackendConfig one_joint(const std::string& bus, int64_t rx_wait_us) {
  CanBackendConfig c;
  c.cycle_hz = 1000;
  c.rx_wait_us = rx_wait_us;
  c.buses.push_back({bus, "hub", 1'000'000, ""});
  CanBackendConfig::Joint j;
  j.name = "joint_a1";
  j.bus = bus;
  j.node = 5;
  j.encoder_counts_per_rev = 65536;
  j.gear_ratio = 100;
  j.rated_torque_mNm = 640;
  c.joints.push_back(j);
  return c;
}

// Hub must run before the ports connect: start it in a helper member order.
struct HubRunner {
  Hub hub;
  explicit HubRunner(const std::string& bus) : hub(bus) { hub.start(); }
};

// Bring-up leaves the drives in Switched on (docs/canopen.md §9 step 6): the HAL's ENABLE
// enables them. This does what the HAL does then, at zero torque: enable() and cycle until
// every drive reports Enabled.
void enable_all(CanBackend& backend) {
  for (hal::Drive* d : backend.drives()) d->enable();
  for (int i = 0; i < 20; ++i) {
    bool all = true;
    for (hal::Drive* d : backend.drives()) all = all && d->state() == hal::DriveState::Enabled;
    if (all) return;
    backend.read();
    for (hal::Drive* d : backend.drives()) d->write_torque(0);
    backend.write();
  }
  ADD_FAILURE() << "drives not enabled within 20 cycles";
}

struct HubRig {
  std::string bus;
  HubRunner runner;
  HubNode node;
  CanBackend backend;
  explicit HubRig(const std::string& tag, int64_t rx_wait_us = 1'000'000, bool enable = true)
      : bus(test::bus_name(tag)), runner(bus), node(bus, 5), backend(one_joint(bus, rx_wait_us)) {
    EXPECT_TRUE(test::wait_until([&] { return runner.hub.client_count() == 2; }));
    backend.bring_up(std::chrono::milliseconds(5000));
    if (enable) enable_all(backend);
  }
  hal::Drive& drive() { return *backend.drives()[0]; }
  Cia402Drive& cia() { return backend.master().drive(0); }
  void cycle(double torque) {
    backend.read();
    drive().write_torque(torque);
    backend.write();
  }
};

TEST(CanBackend, NameAndHold) {
  HubRig rig("name", 1'000'000, /*enable=*/false);
  EXPECT_EQ(rig.backend.name(), "can");
  EXPECT_FALSE(rig.backend.hold_by_torque());
  EXPECT_EQ(rig.backend.ft_sensor(), nullptr);
  ASSERT_EQ(rig.backend.drives().size(), 1u);
  EXPECT_EQ(rig.drive().name(), "joint_a1");
  // Bring-up ends in Switched on, not Operation enabled (docs/canopen.md §9 step 6: a drive with
  // automatic brake control would open its brake at 0 torque).
  EXPECT_EQ(rig.drive().state(), hal::DriveState::Disabled);
  EXPECT_EQ(rig.node.with([](FakeCstNode& n) { return n.state(); }), canopen::DriveState::SwitchedOn);
  enable_all(rig.backend);
  EXPECT_EQ(rig.drive().state(), hal::DriveState::Enabled);
  EXPECT_EQ(rig.node.with([](FakeCstNode& n) { return n.state(); }), canopen::DriveState::OperationEnabled);
}

TEST(CanBackend, ConstantTorqueGivesTheClosedFormMotionOneCycleLate) {
  HubRig rig("motion");
  // τ = 1.6 N·m at the joint = 25 ‰ of 640 mNm through N = 100 (exact in ‰); I = 0.5 kg·m².
  const double tau = 1.6, inertia = 0.5, a = tau / inertia, dt = 1e-3;
  const double rad_per_inc = 2 * M_PI / (65536.0 * 100);
  const int n = 300;
  int64_t prev_sync_ns = 0;
  for (int i = 0; i < n; ++i) {
    rig.backend.read();
    const hal::JointSample s = rig.drive().read();
    // Cycle i reads the TPDO1 sampled at SYNC i−1; the torque first sent in cycle 0 acts
    // from SYNC 0 on: q = ½ a ((i−1) T)².
    const double t = std::max(0, i - 1) * dt;
    ASSERT_NEAR(s.position, 0.5 * a * t * t, rad_per_inc) << "cycle " << i;
    if (i >= 1) {
      ASSERT_NEAR(s.torque, tau, 1e-12) << "cycle " << i;
    }
    // q̇ over the real SYNC interval (the master's send times; this loop is not paced): the
    // closed-form positions' difference divided by it.
    if (i >= 3) {
      const double t_prev = std::max(0, i - 2) * dt;
      const double h = (rig.cia().sample_sync_ns() - prev_sync_ns) * 1e-9;
      ASSERT_GT(h, 0) << "cycle " << i;
      ASSERT_NEAR(s.velocity, 0.5 * a * (t * t - t_prev * t_prev) / h, 2 * rad_per_inc / h) << "cycle " << i;
    }
    prev_sync_ns = rig.cia().sample_sync_ns();
    rig.drive().write_torque(tau);
    rig.backend.write();
  }
  EXPECT_EQ(rig.drive().state(), hal::DriveState::Enabled);
  const auto& st = rig.backend.master().stats();
  EXPECT_EQ(st.links[0].missing, 0u);
  EXPECT_EQ(st.tx_dropped[0], 0u);
  // Once the TPDO1 of the last SYNC is in, the node has integrated n cycles: one more than
  // the master had seen in its last cycle.
  rig.backend.read();
  EXPECT_NEAR(rig.drive().read().position, 0.5 * a * ((n - 1) * dt) * ((n - 1) * dt), rad_per_inc);
  const double q_node = rig.node.with([](FakeCstNode& f) { return f.position_rad(); });
  EXPECT_NEAR(q_node, 0.5 * a * (n * dt) * (n * dt), 1e-9);
}

TEST(CanBackend, ThreeDrivesOnTwoBusesMoveIndependently) {
  // Node-id 2 exists on both buses: the buses are separate CANopen networks.
  const std::string a = test::bus_name("mb-a"), b = test::bus_name("mb-b");
  HubRunner ha(a), hb(b);
  HubNode n_a2(a, 2), n_a3(a, 3), n_b2(b, 2);
  CanBackendConfig c = one_joint(a, 1'000'000);
  c.buses.push_back({b, "hub", 1'000'000, ""});
  c.joints[0].node = 2;
  c.joints.push_back(c.joints[0]);
  c.joints[1].name = "joint_a2";
  c.joints[1].node = 3;
  c.joints.push_back(c.joints[0]);
  c.joints[2].name = "joint_a3";
  c.joints[2].bus = b;
  CanBackend backend(c);
  ASSERT_TRUE(test::wait_until([&] { return ha.hub.client_count() == 3 && hb.hub.client_count() == 2; }));
  backend.bring_up(std::chrono::milliseconds(5000));
  enable_all(backend);
  const std::vector<hal::Drive*> d = backend.drives();
  ASSERT_EQ(d.size(), 3u);
  const double tau[3] = {1.6, -0.64, 3.2};  // 25, −10, 50 ‰: exact
  const int n = 100;
  for (int i = 0; i < n; ++i) {
    backend.read();
    for (int k = 0; k < 3; ++k) d[k]->write_torque(tau[k]);
    backend.write();
  }
  backend.read();
  const double t = (n - 1) * 1e-3, rad_per_inc = 2 * M_PI / (65536.0 * 100);
  for (int k = 0; k < 3; ++k) {
    EXPECT_EQ(d[k]->state(), hal::DriveState::Enabled) << d[k]->name();
    EXPECT_NEAR(d[k]->read().position, 0.5 * tau[k] / 0.5 * t * t, rad_per_inc) << d[k]->name();
  }
}

TEST(CanBackend, CycleDoesNotAllocate) {
  HubRig rig("alloc");
  for (int i = 0; i < 5; ++i) rig.cycle(1.0);
  hal::Drive& d = rig.drive();  // Backend::drives() returns a vector: fetch it off the loop
  torquelab::testing::AllocationGuard guard;
  for (int i = 0; i < 200; ++i) {
    rig.backend.read();
    const hal::JointSample s = d.read();
    d.write_torque(1.0 + 1e-3 * s.position);
    rig.backend.write();
  }
  EXPECT_EQ(guard.count(), 0u);
  EXPECT_EQ(rig.drive().state(), hal::DriveState::Enabled);
}

TEST(CanBackend, HeartbeatLossFaultsTheDriveWithAMessage) {
  HubRig rig("hb", 100'000);
  for (int i = 0; i < 350; ++i) {  // ≥ 3 heartbeat periods: heartbeats keep it alive
    rig.cycle(0);
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  ASSERT_EQ(rig.drive().state(), hal::DriveState::Enabled) << rig.cia().fault_message();
  rig.node.with([](FakeCstNode& f) {
    f.set_heartbeat(false);
    return 0;
  });
  const auto t0 = std::chrono::steady_clock::now();
  while (rig.drive().state() != hal::DriveState::Fault &&
         std::chrono::steady_clock::now() - t0 < std::chrono::seconds(2)) {
    rig.cycle(0);
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  const double silent_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  ASSERT_EQ(rig.drive().state(), hal::DriveState::Fault);
  EXPECT_EQ(rig.drive().fault_code(), 0x8130);
  EXPECT_NE(rig.cia().fault_message().find("node 5 (joint_a1): heartbeat lost: silent for"), std::string::npos)
      << rig.cia().fault_message();
  EXPECT_NE(rig.cia().fault_message().find("consumer timeout 60 ms"), std::string::npos);
  // The last heartbeat came ≤ 20 ms before silence began; the timeout is 60 ms.
  EXPECT_GE(silent_s, 0.040);
  EXPECT_LE(silent_s, 0.400);
  rig.cycle(0);
  EXPECT_EQ(rig.cia().last_controlword(), 0x0002);  // hold on hardware = quick stop
}

TEST(CanBackend, EmcyFaultsTheDriveWithItsText) {
  HubRig rig("emcy");
  for (int i = 0; i < 5; ++i) rig.cycle(0.5);
  rig.node.inject_fault(0x2310, 0x03);
  for (int i = 0; i < 200 && rig.drive().fault_code() != 0x2310; ++i) {
    rig.cycle(0.5);
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  ASSERT_EQ(rig.drive().state(), hal::DriveState::Fault);
  EXPECT_EQ(rig.drive().fault_code(), 0x2310);
  const std::string m = rig.cia().fault_message();
  EXPECT_NE(m.find("node 5: EMCY 0x2310"), std::string::npos) << m;
  EXPECT_NE(m.find("over-current"), std::string::npos) << m;
  // Recovery: enable() resets the fault through the 402 walk and the drive runs again.
  rig.drive().enable();
  for (int i = 0; i < 20 && rig.drive().state() != hal::DriveState::Enabled; ++i) rig.cycle(0);
  EXPECT_EQ(rig.drive().state(), hal::DriveState::Enabled) << rig.cia().fault_message();
}

TEST(CanBackend, FaultWithoutEmcyIsReportedWithTheCodeReadFrom603F) {
  HubRig rig("603f");
  for (int i = 0; i < 5; ++i) rig.cycle(0);
  rig.node.inject_fault_without_emcy(0x7121);  // motor blocked
  for (int i = 0; i < 300 && rig.drive().fault_code() != 0x7121; ++i) {
    rig.cycle(0);
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  EXPECT_EQ(rig.drive().state(), hal::DriveState::Fault);
  EXPECT_EQ(rig.drive().fault_code(), 0x7121);
  EXPECT_NE(rig.cia().fault_message().find("node 5: drive in fault (statusword 0x0218, error code 0x7121)"),
            std::string::npos)
      << rig.cia().fault_message();
  // The master never resets a fault by itself: it holds with quick stop until enable().
  for (int i = 0; i < 20; ++i) rig.cycle(1.0);
  EXPECT_EQ(rig.drive().state(), hal::DriveState::Fault);
  EXPECT_EQ(rig.cia().last_controlword(), 0x0002);
  rig.drive().enable();
  for (int i = 0; i < 20 && rig.drive().state() != hal::DriveState::Enabled; ++i) rig.cycle(0);
  EXPECT_EQ(rig.drive().state(), hal::DriveState::Enabled);
  EXPECT_EQ(rig.drive().fault_code(), 0);
}

// Real time over the hub: a node that stops answering SYNC is counted cycle by cycle (stale
// streak), and faults once it has owed its TPDO1 for longer than tpdo_timeout (10 ms), not
// before, naming the node.
TEST(CanBackend, SilentTpdosAreCountedThenFaultAfterTheTimeout) {
  HubRig rig("tpdo", 100);  // read() waits 0.1 ms at most for the TPDO1
  // The first SYNC left unanswered may be the last one sent before the node falls silent (its
  // answer still in flight when set_tpdo(false) runs): time the silence from that cycle.
  for (int i = 0; i < 4; ++i) rig.cycle(0);
  const auto t0 = std::chrono::steady_clock::now();
  rig.cycle(0);
  ASSERT_EQ(rig.backend.master().stats().links[0].missing, 0u);
  rig.node.with([](FakeCstNode& f) {
    f.set_tpdo(false);
    return 0;
  });
  auto ms_since = [&] {
    return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  };
  double faulted_at = -1;
  while (ms_since() < 500) {
    rig.cycle(0);
    if (rig.drive().state() == hal::DriveState::Fault) {
      faulted_at = ms_since();
      break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  ASSERT_GT(faulted_at, 0) << "no fault within 500 ms";
  EXPECT_GE(faulted_at, 10.0);
  EXPECT_GE(rig.backend.master().stats().links[0].longest_streak, 3);
  EXPECT_NE(rig.cia().fault_message().find("node 5 (joint_a1) on bus " + rig.bus + ": no TPDO1 for"), std::string::npos)
      << rig.cia().fault_message();
  EXPECT_EQ(rig.drive().fault_code(), 0x8100);
}

// read() waits at most rx_wait_us for the TPDOs of the last SYNC, to the microsecond: ppoll
// with a timespec (as hal_lcm.cpp waits on LCM), not poll() in whole ms, which turned
// `rx_wait_us: 500` into 1 ms (measured 1092–1108 µs with one TPDO missing, issue 25 item 10).
// With the timer slack at 1 ns (the kernel's default 50 µs slack would add up to 50 µs), no
// wait ends early, and the quarter of the 40 waits that the host served best overshoot by less
// than 250 µs, the median by less than 400 µs: poll()'s rounding put every one of them 500 µs
// late or more. The bounds tell the two apart with room for a loaded host's wake-ups (in CI,
// beside the other tests, p25 66 µs; it failed a p25 bound of 50 µs there once). How close to
// the microsecond it is, measured quiet and loaded: docs/real-drives.md.
TEST(CanBackend, ReadWaitIsHonouredInMicrosecondsNotWholeMilliseconds) {
  ASSERT_EQ(::prctl(PR_SET_TIMERSLACK, 1UL, 0UL, 0UL, 0UL), 0);
  const std::string bus = test::bus_name("wait");
  HubRunner runner(bus);
  HubNode node(bus, 5);
  CanBackendConfig c = one_joint(bus, 500);
  c.tpdo_timeout_ms = 1000;  // the silence must not fault (a faulted drive is not waited for)
  CanBackend backend(c);
  ASSERT_TRUE(test::wait_until([&] { return runner.hub.client_count() == 2; }));
  backend.bring_up(std::chrono::milliseconds(5000));
  enable_all(backend);
  node.with([](FakeCstNode& f) {
    f.set_tpdo(false);
    return 0;
  });
  backend.read();  // an answer in flight before the node fell silent
  backend.write();
  std::vector<double> over_us;
  for (int i = 0; i < 40; ++i) {
    const auto t0 = std::chrono::steady_clock::now();
    backend.read();
    const double us = std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count();
    backend.write();
    ASSERT_NE(backend.drives()[0]->state(), hal::DriveState::Fault) << backend.master().drive(0).fault_message();
    EXPECT_GE(us, 500.0) << "read " << i << " returned before its wait";
    over_us.push_back(us - 500.0);
  }
  std::sort(over_us.begin(), over_us.end());
  const double p25 = over_us[over_us.size() / 4], median = over_us[over_us.size() / 2];
  std::printf("read() with rx_wait_us 500 and the TPDO missing: overshoot p25 %.1f us, median %.1f us, max %.1f us\n",
              p25, median, over_us.back());
  // An instrumented build's slowdown scales the bound (its ppoll is the same: the check still
  // tells a µs wait from the 1 ms rounding of the old poll).
  EXPECT_LT(p25, 250.0 * torquelab::testing::kWallClockFactor);
  EXPECT_LT(median, 400.0 * torquelab::testing::kWallClockFactor);
}

// A state's time in real time is when the drives sampled: on the SYNC the samples answer, the one
// the last write() sent, not the HAL's wake-up (a late write moves the SYNC, and the velocity
// observer divides by the states' time). Before any SYNC, and with a clock of the caller's own,
// the HAL's wake-up stands.
TEST(CanBackend, TheSamplesAreDatedByTheSyncTheyAnswer) {
  const std::string bus = test::bus_name("stamp");
  HubRunner runner(bus);
  HubNode node(bus, 5);
  CanBackend backend(one_joint(bus, 0));
  ASSERT_TRUE(test::wait_until([&] { return runner.hub.client_count() == 2; }));
  backend.bring_up(std::chrono::milliseconds(5000));
  backend.read();
  EXPECT_EQ(backend.sample_time().clock, hal::Backend::SampleTime::Clock::Wake) << "no SYNC sent by the backend yet";
  for (int i = 0; i < 5; ++i) {
    const int64_t before = monotonic_now().count();
    backend.write();
    const int64_t after = monotonic_now().count();
    std::this_thread::sleep_for(std::chrono::milliseconds(2));  // a read well after the SYNC
    backend.read();
    const auto st = backend.sample_time();
    ASSERT_EQ(st.clock, hal::Backend::SampleTime::Clock::Monotonic);
    EXPECT_GE(st.ns, before) << "cycle " << i;
    EXPECT_LE(st.ns, after) << "cycle " << i << ": dated after its SYNC went out";
  }
  CanBackend own_clock(one_joint(bus, 0), open_can_port, [] { return int64_t{42}; });
  own_clock.write();
  own_clock.read();
  EXPECT_EQ(own_clock.sample_time().clock, hal::Backend::SampleTime::Clock::Wake);
}

// A bus that goes away (its hub exits: on SocketCAN, an interface that disappears): the next
// read fails on that port, and every drive on it faults naming the bus and the error — the
// HAL then holds; nothing is sent on the dead port any more, and the backend keeps running.
TEST(CanBackend, BusGoneFaultsEveryDriveOnItNamingTheBus) {
  const std::string bus = test::bus_name("gone");
  auto hub = std::make_unique<Hub>(bus);
  hub->start();
  HubNode node(bus, 5);
  CanBackend backend(one_joint(bus, 1000));
  ASSERT_TRUE(test::wait_until([&] { return hub->client_count() == 2; }));
  backend.bring_up(std::chrono::milliseconds(5000));
  enable_all(backend);
  for (int i = 0; i < 5; ++i) {
    backend.read();
    backend.write();
  }
  ASSERT_EQ(backend.drives()[0]->state(), hal::DriveState::Enabled);
  hub.reset();  // the bus is gone
  for (int i = 0; i < 5; ++i) {
    backend.read();
    backend.write();
  }
  EXPECT_EQ(backend.drives()[0]->state(), hal::DriveState::Fault);
  EXPECT_EQ(backend.drives()[0]->fault_code(), 0x8140);
  const std::string m = backend.master().drive(0).fault_message();
  EXPECT_NE(m.find("node 5 (joint_a1): bus " + bus + ": port error"), std::string::npos) << m;
}

// The bus comes back (issue 25 item 12): after `ip link set can0 down/up` a SocketCAN socket
// works again, and ENODEV (unplugged) needs a new socket; here the hub exits and a new one
// starts under the same name. RESET reopens the port and runs the drive's bring-up again (it
// may have lost its configuration), so the drive is back in Switched on without a HAL restart.
TEST(CanBackend, ResetReopensABusThatCameBack) {
  const std::string bus = test::bus_name("back");
  auto hub = std::make_unique<Hub>(bus);
  hub->start();
  auto node = std::make_unique<HubNode>(bus, 5);
  CanBackend backend(one_joint(bus, 1000));
  ASSERT_TRUE(test::wait_until([&] { return hub->client_count() == 2; }));
  backend.bring_up(std::chrono::milliseconds(5000));
  enable_all(backend);
  node.reset();
  hub.reset();  // the bus is gone
  for (int i = 0; i < 5; ++i) {
    backend.read();
    backend.write();
  }
  ASSERT_EQ(backend.drives()[0]->state(), hal::DriveState::Fault);
  hub = std::make_unique<Hub>(bus);  // back
  hub->start();
  node = std::make_unique<HubNode>(bus, 5);
  ASSERT_TRUE(test::wait_until([&] { return hub->client_count() == 1; }));
  backend.reset();
  EXPECT_EQ(backend.last_reopen_error(), "");
  for (int i = 0; i < 5; ++i) {
    backend.read();
    backend.write();
  }
  EXPECT_EQ(backend.drives()[0]->state(), hal::DriveState::Disabled) << backend.master().drive(0).fault_message();
  EXPECT_EQ(node->with([](FakeCstNode& n) { return n.state(); }), canopen::DriveState::SwitchedOn);
  enable_all(backend);
  EXPECT_EQ(backend.drives()[0]->state(), hal::DriveState::Enabled);
}

// Lockstep: the master waits for every answer (bus time: one cycle per SYNC); a node that
// stops answering is an error naming the node after the wall-clock guard, not a drive fault.
TEST(CanBackend, LockstepWaitsForEveryAnswerThenNamesTheSilentNode) {
  const std::string bus = test::bus_name("lockstep");
  HubRunner runner(bus);
  HubNode node(bus, 5);
  CanBackendConfig c = one_joint(bus, 0);
  c.lockstep = true;
  c.lockstep_guard_ms = 300;
  CanBackend backend(c);
  ASSERT_TRUE(test::wait_until([&] { return runner.hub.client_count() == 2; }));
  backend.bring_up(std::chrono::milliseconds(5000));
  const uint64_t s0 = backend.master().syncs();
  for (int i = 0; i < 20; ++i) {
    backend.write();
    backend.read();  // returns only with this SYNC's TPDO1
    EXPECT_TRUE(backend.master().fresh(0)) << i;
  }
  EXPECT_EQ(backend.master().syncs(), s0 + 20);
  EXPECT_EQ(backend.master().bus_time_ns(), static_cast<int64_t>(s0 + 20) * 1'000'000);
  EXPECT_EQ(backend.master().stats().links[0].missing, 0u);
  EXPECT_EQ(backend.master().stats().links[0].late, 0u);
  node.with([](FakeCstNode& f) {
    f.set_tpdo(false);
    return 0;
  });
  backend.write();
  try {
    backend.read();
    FAIL() << "a silent node must end the lockstep read";
  } catch (const CanLockstepTimeout& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("node 5 (joint_a1) on bus " + bus + ": no TPDO1"), std::string::npos) << m;
    EXPECT_NE(m.find("300 ms"), std::string::npos) << m;
  }
  EXPECT_NE(backend.drives()[0]->state(), hal::DriveState::Fault) << "not a drive fault";
}

TEST(CanBackend, BringupFailureIsReportedWithTheSdoAbort) {
  const std::string bus = test::bus_name("abort");
  HubRunner runner(bus);
  HubNode node(bus, 5);
  node.with([](FakeCstNode& f) {
    f.abort_on(0x6060, 0, 0x06090030);
    return 0;
  });
  CanBackend backend(one_joint(bus, 0));
  ASSERT_TRUE(test::wait_until([&] { return runner.hub.client_count() == 2; }));
  try {
    backend.bring_up(std::chrono::milliseconds(3000));
    FAIL() << "bring-up should fail";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("node 5: writing 0x6060:00 = 10 (CST) refused: abort 0x06090030"),
              std::string::npos)
        << e.what();
  }
}

// §13: RPDO 4 B + TPDO 8 B per drive = (55 + 40) + (55 + 80) = 230 worst-case bits, SYNC 55;
// 80 % of 1 Mbit/s · 1 ms = 800 bits.
CanMasterConfig drives_on_one_bus(int n, bool ft) {
  CanMasterConfig c;
  c.buses.push_back({"can0", 1'000'000});
  for (int i = 0; i < n; ++i) {
    CanMasterConfig::DriveEntry e;
    char name[16];
    std::snprintf(name, sizeof name, "j%d", i);
    e.drive.name = name;
    e.drive.node = 2 + i;
    e.drive.inc_per_rev = 65536;
    e.drive.rated_torque_mNm = 640;
    c.drives.push_back(e);
  }
  if (ft) c.ft = CanMasterConfig::FtEntry{};
  return c;
}

TEST(BusBudget, ThreeDrivesAt1kHzAcceptedFourRefusedWithTheNumbers) {
  EXPECT_TRUE(check_master_config(drives_on_one_bus(3, false)).empty());  // 55 + 3·230 = 745 bits
  const auto err = check_master_config(drives_on_one_bus(4, false));      // 55 + 4·230 = 975 bits
  ASSERT_EQ(err.size(), 1u);
  EXPECT_NE(err[0].find("bus 'can0'"), std::string::npos) << err[0];
  EXPECT_NE(err[0].find("97.5 %"), std::string::npos) << err[0];
  EXPECT_NE(err[0].find("975 bits"), std::string::npos) << err[0];
  EXPECT_NE(err[0].find("4 drives"), std::string::npos) << err[0];
  EXPECT_NE(err[0].find("80 %"), std::string::npos) << err[0];
  // An ATI sample (305 bits worst case) does not fit beside 3 drives: 1050 bits.
  const auto ft = check_master_config(drives_on_one_bus(3, true));
  ASSERT_EQ(ft.size(), 1u);
  EXPECT_NE(ft[0].find("1050 bits"), std::string::npos) << ft[0];
  // At 500 Hz (1600 bits at 80 %) the four fit: 975 bits.
  auto slow = drives_on_one_bus(4, false);
  slow.cycle_ns = 2'000'000;
  EXPECT_TRUE(check_master_config(slow).empty());
}

TEST(BusBudget, BackendRefusesBeforeOpeningAnyPort) {
  CanBackendConfig c = one_joint("can0", 0);
  for (int i = 1; i < 4; ++i) {
    CanBackendConfig::Joint j = c.joints[0];
    j.name = "joint_a" + std::to_string(i + 1);
    j.node = 5 + i;
    c.joints.push_back(j);
  }
  int opened = 0;
  auto factory = [&](const CanBackendConfig::Bus&) -> std::unique_ptr<CanPort> {
    ++opened;
    return nullptr;
  };
  try {
    CanBackend b(c, factory);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("975 bits"), std::string::npos) << e.what();
  }
  EXPECT_EQ(opened, 0);
}

TEST(CanMasterConfig, DuplicateNodeAndMasterNodeAreRefused) {
  auto c = drives_on_one_bus(2, false);
  c.drives[1].drive.node = c.drives[0].drive.node;
  c.drives[0].drive.name = "a";
  auto err = check_master_config(c);
  ASSERT_FALSE(err.empty());
  EXPECT_NE(err[0].find("node-id 2 is used twice on bus 'can0'"), std::string::npos) << err[0];
  c = drives_on_one_bus(1, false);
  c.drives[0].drive.node = 1;
  err = check_master_config(c);
  ASSERT_FALSE(err.empty());
  EXPECT_NE(err[0].find("is the master's own"), std::string::npos) << err[0];
}

}  // namespace
}  // namespace torquelab::can::master
