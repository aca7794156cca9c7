// What real CiA 402 drives do that the ideal emulated one did not (issue 25, docs/real-drives.md),
// seen from the bus: the real CAN master (CanBackend, lockstep) against the arm emulator, with
// a listener on every hub that records every frame (the test's independent view of the bus).
//
// Sources of the expected behaviour, in our words:
//  - CiA 402 §8.3 / docs/canopen.md §9 step 6: a drive with automatic brake control (Elmo, Nanotec,
//    Synapticon manuals: the brake opens on entering Operation enabled and closes on leaving it)
//    must not be enabled at 0 torque by the bring-up; the operator's enable sends 0x000F with
//    the holding torque in the same RPDO.
//  - CiA 402 transition 5 (Disable operation 0x0007): the drive stops and closes its brake while
//    powered; transition 9 (Disable voltage 0x0000) removes power at once.
#include <gtest/gtest.h>
#include <poll.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <map>
#include <memory>
#include <mutex>
#include <thread>

#include "can/port/port_test_support.h"
#include "hal/can/canopen/cia402.h"
#include "hal/can/canopen/cob_id.h"
#include "hal/can/master/can_backend.h"
#include "hal/can/port/hub.h"
#include "hal/can/port/hub_port.h"
#include "model/model.h"
#include "robots/description/robot.h"
#include "sim/can/arm/arm_emulator.h"

namespace torquelab::can::emulator::arm {
namespace {

using master::CanBackend;
using master::CanBackendConfig;

constexpr int kJoints = 7;

/// The iiwa14 with its friction, ripple and sensor noise off (`sim: plant: ideal`).
RobotDescription iiwa() {
  RobotDescription r = load_robot(std::string(TORQUELAB_SOURCE_DIR) + "/robots/iiwa14/robot.yaml");
  r.config.sim = ideal_sim(r.config.sim);
  return r;
}

CanBackendConfig test_config(const std::string& tag) {
  CanBackendConfig c = master::load_can_config(std::string(TORQUELAB_SOURCE_DIR) + "/tests/sim/can/arm/data/can.yaml");
  std::map<std::string, std::string> renamed;
  for (auto& b : c.buses) {
    renamed[b.name] = test::bus_name(tag + "-" + b.name);
    b.name = renamed[b.name];
  }
  for (auto& j : c.joints) j.bus = renamed.at(j.bus);
  if (c.ft) c.ft->bus = renamed.at(c.ft->bus);
  c.lockstep = true;
  return c;
}

// A frame seen on a bus by the listener, with the bus index.
struct Seen {
  int bus;
  can_frame f;
};

struct Rig {
  RobotDescription robot = iiwa();
  CanBackendConfig cfg;
  std::vector<std::unique_ptr<Hub>> hubs;
  std::vector<std::unique_ptr<HubPort>> spies;
  std::unique_ptr<ArmEmulator> emu;
  std::unique_ptr<CanBackend> backend;
  std::vector<hal::Drive*> drives;
  std::atomic<bool> stop{false};
  std::thread server, listener;
  std::mutex m;
  std::vector<Seen> seen;

  explicit Rig(CanBackendConfig c) : cfg(std::move(c)) {
    for (const auto& b : cfg.buses) {
      hubs.push_back(std::make_unique<Hub>(b.name));
      hubs.back()->start();
      spies.push_back(std::make_unique<HubPort>(b.name));
    }
    listener = std::thread([this] { listen(); });
    emu = std::make_unique<ArmEmulator>(robot, cfg, sim::PlantOptions{}, /*lockstep=*/true);
    backend = std::make_unique<CanBackend>(cfg);
    drives = backend->drives();
    EXPECT_TRUE(test::wait_until([&] {
      for (auto& h : hubs)
        if (h->client_count() != 3) return false;
      return true;
    }));
    emu->power_on(0);
    serve();
  }
  ~Rig() {
    backend.reset();
    halt();
    stop = true;
    listener.join();
  }
  std::atomic<bool> stop_server{false};
  void serve() {
    stop_server = false;
    server = std::thread([this] { emu->serve(stop_server); });
  }
  void halt() {
    if (!server.joinable()) return;
    stop_server = true;
    server.join();
  }
  void listen() {
    std::vector<pollfd> fds;
    for (auto& s : spies) fds.push_back({s->fd(), POLLIN, 0});
    while (!stop) {
      for (auto& p : fds) p.revents = 0;
      ::poll(fds.data(), fds.size(), 5);
      for (size_t b = 0; b < spies.size(); ++b) {
        ReceivedFrame rf;
        while (spies[b]->receive(rf).has_frame()) {
          std::lock_guard<std::mutex> lock(m);
          seen.push_back({static_cast<int>(b), rf.frame});
        }
      }
    }
  }
  // Waits until the listener has caught up (every frame sent so far is in `seen`): lockstep,
  // nothing is in flight after a read(), so a short quiet spell is enough.
  std::vector<Seen> take() {
    std::this_thread::sleep_for(std::chrono::milliseconds(30));
    std::lock_guard<std::mutex> lock(m);
    std::vector<Seen> out;
    out.swap(seen);
    return out;
  }
  void cycle() {
    backend->write();
    backend->read();
  }
  int bus_of(int joint) const {
    for (size_t b = 0; b < cfg.buses.size(); ++b)
      if (cfg.buses[b].name == cfg.joints[joint].bus) return static_cast<int>(b);
    return -1;
  }
  // g(q) at the drives' positions, from the model (the test's own gravity, not the HAL's).
  std::vector<double> gravity() {
    Model model(robot);
    ModelData d = model.make_data();
    VectorN q(kJoints), qd = VectorN::Zero(kJoints);
    for (int i = 0; i < kJoints; ++i) q[i] = drives[i]->read().position;
    model.compute(q, qd, d);
    return std::vector<double>(d.g.data(), d.g.data() + kJoints);
  }
};

uint16_t u16(const can_frame& f, int at) { return static_cast<uint16_t>(f.data[at] | (f.data[at + 1] << 8)); }

// From the bus: through bring-up and 50 disabled cycles no drive's statusword says Operation
// enabled and no RPDO1 carries 0x000F; on enable, the first RPDO1 with 0x000F of every node
// carries the holding torque g(q) in ‰ of rated torque at the motor (t = g / (N η τ_rated)),
// and the arm then holds still.
TEST(RealDrives, NoDriveEnabledBeforeEnableAndTheFirstEnabledTorqueIsTheHoldingTorque) {
  Rig rig(test_config("enable"));
  const std::vector<double> home = rig.robot.config.home;
  rig.backend->bring_up(std::chrono::milliseconds(10'000));
  for (int k = 0; k < 50; ++k) {
    for (auto* d : rig.drives) d->write_torque(0);
    rig.cycle();
  }
  int tpdos = 0, rpdos = 0;
  for (const Seen& s : rig.take()) {
    const auto info = canopen::classify_cob_id(s.f.can_id & CAN_SFF_MASK);
    if (info.service == canopen::CobService::Tpdo && info.pdo_number == 1 && s.f.len >= 2) {
      ++tpdos;
      EXPECT_NE(canopen::decode_statusword(u16(s.f, 0)), canopen::DriveState::OperationEnabled)
          << "bus " << s.bus << " node " << info.node << " statusword 0x" << std::hex << u16(s.f, 0);
    }
    if (info.service == canopen::CobService::Rpdo && info.pdo_number == 1 && s.f.len >= 2) {
      ++rpdos;
      EXPECT_FALSE(u16(s.f, 0) & canopen::controlword_bits::kEnableOperation)
          << "bus " << s.bus << " node " << info.node << " controlword 0x" << std::hex << u16(s.f, 0);
    }
  }
  EXPECT_GT(tpdos, 50 * kJoints);
  EXPECT_GT(rpdos, 50 * kJoints);
  for (int i = 0; i < kJoints; ++i) {
    EXPECT_EQ(rig.drives[i]->state(), hal::DriveState::Disabled) << i;
    EXPECT_EQ(rig.emu->drive(i).drive_state(), canopen::DriveState::SwitchedOn) << i;
    EXPECT_TRUE(rig.emu->joints().braked(i)) << i;
    // Braked all along: the arm has not moved from home (to the encoder's resolution).
    EXPECT_NEAR(rig.drives[i]->read().position, home[i], 2e-6) << i;
  }

  const std::vector<double> g = rig.gravity();
  for (int i = 0; i < kJoints; ++i) {
    rig.drives[i]->enable();
    rig.drives[i]->write_torque(g[i]);
  }
  rig.cycle();
  std::vector<bool> found(kJoints, false);
  for (const Seen& s : rig.take()) {
    const auto info = canopen::classify_cob_id(s.f.can_id & CAN_SFF_MASK);
    if (info.service != canopen::CobService::Rpdo || info.pdo_number != 1) continue;
    for (int i = 0; i < kJoints; ++i) {
      if (found[i] || rig.bus_of(i) != s.bus || rig.cfg.joints[i].node != info.node) continue;
      ASSERT_EQ(u16(s.f, 0), 0x000F) << "joint " << i << ": the enabling frame";
      const auto& j = rig.cfg.joints[i];
      const double expected = g[i] / (j.gear_ratio * j.efficiency) / (j.rated_torque_mNm * 1e-3) * 1000.0;
      EXPECT_NEAR(static_cast<int16_t>(u16(s.f, 2)), expected, 0.5 + 1e-9)
          << "joint " << i << ": the holding torque rides with 0x000F (g = " << g[i] << " N m)";
      found[i] = true;
    }
  }
  for (int i = 0; i < kJoints; ++i) EXPECT_TRUE(found[i]) << "no enabling RPDO1 for joint " << i;
  // Held from the first enabled cycle on: 300 cycles of g(q), the arm stays at home.
  double drift = 0;
  for (int k = 0; k < 300; ++k) {
    const std::vector<double> gk = rig.gravity();
    for (int i = 0; i < kJoints; ++i) rig.drives[i]->write_torque(gk[i]);
    rig.cycle();
    for (int i = 0; i < kJoints; ++i) drift = std::max(drift, std::abs(rig.drives[i]->read().position - home[i]));
  }
  for (int i = 0; i < kJoints; ++i) EXPECT_EQ(rig.drives[i]->state(), hal::DriveState::Enabled) << i;
  EXPECT_LT(drift, 1e-4) << "the arm sagged after enable";
  std::printf("enable: max drift %.2e rad over 300 cycles after enable\n", drift);
}

// Disable from Operation enabled sends Disable operation 0x0007 (never 0x0000). With a drive
// profile whose brake takes 30 ms to close, the unpowered joint sags under gravity for those
// 30 ms and then stops: the plant feels the brake, not the state machine alone.
TEST(RealDrives, DisableSends0x0007AndAnUnpoweredJointSagsUntilItsBrakeHolds) {
  CanBackendConfig c = test_config("sag");
  constexpr int kEngageMs = 30;
  c.joints[1].emulate.brake_engage_ms = kEngageMs;  // iiwa joint 2 carries the arm's weight
  Rig rig(c);
  rig.backend->bring_up(std::chrono::milliseconds(10'000));
  rig.cycle();
  for (int i = 0; i < kJoints; ++i) rig.drives[i]->enable();
  for (int k = 0; k < 20; ++k) {
    const std::vector<double> g = rig.gravity();
    for (int i = 0; i < kJoints; ++i) rig.drives[i]->write_torque(g[i]);
    rig.cycle();
  }
  for (int i = 0; i < kJoints; ++i) ASSERT_EQ(rig.drives[i]->state(), hal::DriveState::Enabled) << i;
  rig.take();
  const double q0 = rig.drives[1]->read().position;
  for (auto* d : rig.drives) d->disable();
  std::vector<double> q;
  for (int k = 0; k < 100; ++k) {
    for (auto* d : rig.drives) d->write_torque(0);
    rig.cycle();
    q.push_back(rig.drives[1]->read().position);
  }
  for (const Seen& s : rig.take()) {
    const auto info = canopen::classify_cob_id(s.f.can_id & CAN_SFF_MASK);
    if (info.service == canopen::CobService::Rpdo && info.pdo_number == 1) {
      EXPECT_EQ(u16(s.f, 0), 0x0007) << "bus " << s.bus << " node " << info.node;
    }
  }
  EXPECT_EQ(rig.emu->drive(1).drive_state(), canopen::DriveState::SwitchedOn);
  EXPECT_TRUE(rig.emu->joints().braked(1));
  EXPECT_TRUE(rig.emu->joints().braked(0));
  // Sagged while the brake was open, then held: no motion over the last 50 cycles.
  const double sag = std::abs(q[kEngageMs + 10] - q0);
  EXPECT_GT(sag, 1e-4) << "the unpowered joint did not sag";
  EXPECT_EQ(q.back(), q[50]) << "the brake did not hold";
  // Free fall from rest for ≈ kEngageMs under a constant angular acceleration bounds it:
  // sag ≤ ½ α t² with α ≤ |g_2| / M_22 at home; the sag is of that order (within a factor 3).
  Model model(rig.robot);
  ModelData d = model.make_data();
  VectorN qh(kJoints), z = VectorN::Zero(kJoints);
  for (int i = 0; i < kJoints; ++i) qh[i] = rig.robot.config.home[i];
  model.compute(qh, z, d);
  const double t = (kEngageMs + 1) * 1e-3, alpha = std::abs(d.g[1]) / d.M(1, 1);
  std::printf("sag: joint 2 fell %.3e rad in %d ms (free-fall estimate %.3e rad)\n", sag, kEngageMs,
              0.5 * alpha * t * t);
  EXPECT_LT(sag, 3 * 0.5 * alpha * t * t);
  EXPECT_GT(sag, 0.5 * alpha * t * t / 3);
}

using Identity = CanBackendConfig::Joint::Identity;

// Drives as shipped: one answers every SDO upload as U32 (python-canopen truncates such
// replies), one has TPDO2 valid by default (Elmo's default mapping), one lacks the optional
// objects (CiA 301/402: only 0x1018:1 of the identity is mandatory; 0x608F, 0x6091, 0x6092,
// 0x1006, 0x1007 are optional), one all three. Bring-up comes through, identities match
// can.yaml, and after it no TPDO2 is on the bus (the bus budget counts TPDO1 and RPDO1 only).
TEST(RealDrives, DrivesAsShippedComeUpAndTheirUnmappedPdosAreDisabled) {
  CanBackendConfig c = test_config("shipped");
  for (int i = 0; i < kJoints; ++i) c.joints[i].identity = Identity{0x9A, 0x100u + i, 0x10002u, 7000u + i};
  c.joints[0].emulate.u32_replies = true;
  c.joints[1].emulate.tpdo2_valid = true;
  c.joints[2].emulate.optional_objects_absent = true;
  c.joints[2].identity = Identity{0x9A, {}, {}, {}};  // only the vendor can be checked
  c.joints[3].emulate.u32_replies = c.joints[3].emulate.tpdo2_valid = c.joints[3].emulate.optional_objects_absent =
      true;
  c.joints[3].identity = Identity{0x9A, {}, {}, {}};
  Rig rig(c);
  ASSERT_NO_THROW(rig.backend->bring_up(std::chrono::milliseconds(10'000)));
  rig.take();
  for (int k = 0; k < 50; ++k) rig.cycle();
  int tpdo2 = 0;
  for (const Seen& s : rig.take()) {
    const auto info = canopen::classify_cob_id(s.f.can_id & CAN_SFF_MASK);
    if (info.service == canopen::CobService::Tpdo && info.pdo_number == 2) ++tpdo2;
  }
  EXPECT_EQ(tpdo2, 0) << "a TPDO the master does not map is still valid";
  for (int i = 0; i < kJoints; ++i) {
    EXPECT_EQ(rig.emu->drive(i).drive_state(), canopen::DriveState::SwitchedOn) << i;
    EXPECT_TRUE(rig.backend->master().bringup(i).done()) << i;
  }
  EXPECT_EQ(rig.backend->master().bringup(0).parameters().max_torque_permille, rig.cfg.joints[0].max_torque_permille);
  EXPECT_EQ(rig.backend->master().bringup(1).parameters().serial, 7001u);
}

// A drive that scales 0x6064 into user units (feed constant 0x6092 ≠ 1) is refused at
// bring-up, naming the objects: every angle would be wrong otherwise (docs/canopen.md §8.6).
TEST(RealDrives, DriveScalingPositionsIntoUserUnitsIsRefusedNamingTheObjects) {
  CanBackendConfig c = test_config("feed");
  c.joints[4].emulate.feed_num = 3600;
  Rig rig(c);
  try {
    rig.backend->bring_up(std::chrono::milliseconds(10'000));
    FAIL() << "bring-up accepted a drive in user units";
  } catch (const std::runtime_error& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("node 3"), std::string::npos) << m;
    EXPECT_NE(m.find("0x6092 = 3600/1"), std::string::npos) << m;
    EXPECT_NE(m.find("0x6064"), std::string::npos) << m;
  }
}

// Two joints whose drives answer on each other's node-ids (swapped at installation): the
// identity of each differs from can.yaml's and bring-up refuses it before any torque, as
// ros2_canopen's boot check does.
TEST(RealDrives, SwappedNodeIdsAreCaughtByTheIdentityCheck) {
  CanBackendConfig c = test_config("swap");
  c.joints[0].identity = Identity{0x9A, 0x11, {}, {}};
  c.joints[1].identity = Identity{0x9A, 0x22, {}, {}};
  c.joints[0].emulate.identity = Identity{0x9A, 0x22, {}, {}};  // joint 2's drive on joint 1's node-id
  c.joints[1].emulate.identity = Identity{0x9A, 0x11, {}, {}};
  Rig rig(c);
  try {
    rig.backend->bring_up(std::chrono::milliseconds(10'000));
    FAIL() << "bring-up accepted swapped drives";
  } catch (const std::runtime_error& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("0x1018:02 product code is 0x00000022 on the drive but 0x00000011"), std::string::npos) << m;
    EXPECT_NE(m.find("swapped node-ids"), std::string::npos) << m;
  }
}

// A drive that clears a fault only while controlword bit 7 is held 20 ms: the master's reset
// holds the bit until the statusword leaves Fault (python-canopen holds it up to 0.4 s), so
// RESET brings the drive back to Switched on; a 1-cycle pulse never would.
TEST(RealDrives, FaultResetHoldsBit7UntilADriveThatNeedsItHeldLeavesFault) {
  CanBackendConfig c = test_config("reset");
  c.joints[3].emulate.fault_reset_hold_ms = 20;
  Rig rig(c);
  rig.backend->bring_up(std::chrono::milliseconds(10'000));
  rig.cycle();
  rig.halt();
  rig.emu->drive(3).inject_fault(0x2310);
  rig.serve();
  for (int k = 0; k < 5 && rig.drives[3]->state() != hal::DriveState::Fault; ++k) rig.cycle();
  ASSERT_EQ(rig.drives[3]->state(), hal::DriveState::Fault);
  rig.take();
  rig.backend->reset();
  for (int k = 0; k < 100; ++k) rig.cycle();
  EXPECT_EQ(rig.emu->drive(3).drive_state(), canopen::DriveState::SwitchedOn);
  EXPECT_EQ(rig.drives[3]->state(), hal::DriveState::Disabled) << rig.backend->master().drive(3).fault_message();
  int longest = 0, run = 0;
  for (const Seen& s : rig.take()) {
    const auto info = canopen::classify_cob_id(s.f.can_id & CAN_SFF_MASK);
    if (info.service != canopen::CobService::Rpdo || info.pdo_number != 1 || s.bus != rig.bus_of(3) ||
        info.node != rig.cfg.joints[3].node)
      continue;
    run = (u16(s.f, 0) & 0x80) ? run + 1 : 0;
    longest = std::max(longest, run);
  }
  EXPECT_GE(longest, 20) << "bit 7 was not held for the drive's 20 ms";
  EXPECT_LT(longest, 30) << "bit 7 held on after the drive left Fault";
}

}  // namespace
}  // namespace torquelab::can::emulator::arm
