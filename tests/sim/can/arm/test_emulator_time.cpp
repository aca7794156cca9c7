// The emulated arm keeps its own time in real time (issue 21 item 5), seen from the bus.
//
// CiA 301 §7.2.8.3.2.2 (heartbeat consumer): a consumer whose producer stays silent longer than
// its 0x1016 time reports a heartbeat event; a CiA 402 drive then sends EMCY 0x8130 (life guard
// or heartbeat error) and takes the 0x6007 abort-connection reaction, here quick stop, which
// removes the motor torque. A real drive runs that timer on its own clock, so it fires at the
// timeout whether or not other frames arrive. The emulator once ran its nodes' timers only
// when a frame woke it (a poll of up to 100 ms): a master frozen mid-run was reported 101 ms
// after its last heartbeat, every drive at the same instant. Now the emulator sleeps no
// longer than its nodes' next deadline.
//
// The test: the real CANopen master (CanBackend, real time, master heartbeat 10 ms, drives
// watching it for 30 ms) brings the arm up on hubs, enables it at the holding torque and runs
// its 1 kHz cycle for 0.3 s; then it stops (as a master under SIGSTOP would). A listener on
// every bus stamps each frame: the master's last heartbeat, then each drive's EMCY 0x8130.
// The EMCYs must come 30 ± 3 ms after that heartbeat (the median over the drives; each one
// within 27–45 ms), and each drive must have left Operation enabled with its torque at zero. The emulator is served with a 100 ms poll cap, as the
// program's loop has, so a timer that waited for a frame would miss the bound by 70 ms.
#include <gtest/gtest.h>
#include <poll.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <map>
#include <memory>
#include <mutex>
#include <thread>

#include "can/port/port_test_support.h"
#include "hal/can/canopen/cob_id.h"
#include "hal/can/master/can_backend.h"
#include "hal/can/port/hub.h"
#include "hal/can/port/hub_port.h"
#include "model/model.h"
#include "robots/description/robot.h"
#include "sim/can/arm/arm_emulator.h"
#include "support/sanitized.h"

namespace torquelab::can::emulator::arm {
namespace {

using master::CanBackend;
using master::CanBackendConfig;

constexpr int kJoints = 7;

struct Stamped {
  int bus;
  can_frame f;
  int64_t ns;  // CLOCK_MONOTONIC at the listener's receive
};

// The test can.yaml on this test's own hub names, in real time, with the shipped timing: the
// master beats every 10 ms, the drives watch it for 30 ms.
CanBackendConfig realtime_config(const std::string& tag) {
  CanBackendConfig cfg =
      master::load_can_config(std::string(TORQUELAB_SOURCE_DIR) + "/tests/sim/can/arm/data/can.yaml");
  std::map<std::string, std::string> renamed;
  for (auto& b : cfg.buses) {
    renamed[b.name] = test::bus_name(tag + "-" + b.name);
    b.name = renamed[b.name];
  }
  for (auto& j : cfg.joints) j.bus = renamed.at(j.bus);
  if (cfg.ft) cfg.ft->bus = renamed.at(cfg.ft->bus);
  cfg.lockstep = false;
  cfg.master_heartbeat_ms = 10;
  cfg.drive_watch_master_ms = 30;
  return cfg;
}

// The real master brings the arm up, enables it and holds it at g(q) for 0.3 s at 1 kHz; then
// it stops cycling (a frozen master). Returns its drives.
std::vector<hal::Drive*> bring_up_and_hold(CanBackend& backend, const RobotDescription& robot) {
  backend.bring_up(std::chrono::milliseconds(10'000));
  std::vector<hal::Drive*> drives = backend.drives();
  Model model(robot);
  ModelData d = model.make_data();
  VectorN q(kJoints), qd = VectorN::Zero(kJoints);
  for (int i = 0; i < kJoints; ++i) q[i] = drives[i]->read().position;
  model.compute(q, qd, d);
  for (int i = 0; i < kJoints; ++i) drives[i]->enable();
  auto next = std::chrono::steady_clock::now();
  for (int k = 0; k < 300; ++k) {
    for (int i = 0; i < kJoints; ++i) drives[i]->write_torque(d.g[i]);
    backend.write();
    backend.read();
    next += std::chrono::milliseconds(1);
    std::this_thread::sleep_until(next);
  }
  return drives;
}

TEST(EmulatorTime, AFrozenMasterIsReportedByEveryDriveAtItsHeartbeatTimeout) {
  const RobotDescription robot = load_robot(std::string(TORQUELAB_SOURCE_DIR) + "/robots/iiwa14/robot.yaml");
  CanBackendConfig cfg = realtime_config("owntime");

  std::vector<std::unique_ptr<Hub>> hubs;
  std::vector<std::unique_ptr<HubPort>> spies;
  for (const auto& b : cfg.buses) {
    hubs.push_back(std::make_unique<Hub>(b.name));
    hubs.back()->start();
    spies.push_back(std::make_unique<HubPort>(b.name));
  }
  std::atomic<bool> stop_listen{false};
  std::mutex m;
  std::vector<Stamped> seen;
  std::thread listener([&] {
    std::vector<pollfd> fds;
    for (auto& s : spies) fds.push_back({s->fd(), POLLIN, 0});
    while (!stop_listen) {
      for (auto& p : fds) p.revents = 0;
      ::poll(fds.data(), fds.size(), 5);
      for (size_t b = 0; b < spies.size(); ++b) {
        ReceivedFrame rf;
        while (spies[b]->receive(rf).has_frame()) {
          std::lock_guard<std::mutex> lock(m);
          seen.push_back({static_cast<int>(b), rf.frame, rf.monotonic_stamp.count()});
        }
      }
    }
  });
  auto emu = std::make_unique<ArmEmulator>(robot, cfg, sim::PlantOptions{}, /*lockstep=*/false);
  auto backend = std::make_unique<CanBackend>(cfg);
  ASSERT_TRUE(test::wait_until([&] {
    for (auto& h : hubs)
      if (h->client_count() != 3) return false;
    return true;
  }));
  std::atomic<bool> stop_emu{false};
  bool served = true;
  emu->power_on(monotonic_now().count());
  std::thread server([&] { served = emu->serve(stop_emu, /*poll_ms=*/100); });

  bring_up_and_hold(*backend, robot);
  int enabled = 0;
  for (int i = 0; i < kJoints; ++i) enabled += emu->drive(i).drive_state() == canopen::DriveState::OperationEnabled;
  // The master stops here: no more SYNCs, RPDOs or heartbeats.
  std::this_thread::sleep_for(std::chrono::milliseconds(150));
  stop_emu = true;
  server.join();
  stop_listen = true;
  listener.join();
  ASSERT_TRUE(served) << emu->last_error();
  EXPECT_EQ(enabled, kJoints) << "every drive enabled while the master ran";

  // Per bus, the master's last heartbeat; per node, its first EMCY 0x8130 after it.
  std::map<int, int64_t> last_master_hb;
  for (const Stamped& s : seen)
    if ((s.f.can_id & CAN_SFF_MASK) == 0x700u + cfg.master_node) last_master_hb[s.bus] = s.ns;
  ASSERT_EQ(last_master_hb.size(), cfg.buses.size()) << "the master's heartbeat on every bus";
  std::map<std::pair<int, int>, int64_t> emcy;  // (bus, node) → stamp
  for (const Stamped& s : seen) {
    const auto info = canopen::classify_cob_id(s.f.can_id & CAN_SFF_MASK);
    if (info.service != canopen::CobService::Emcy || s.f.len < 2) continue;
    const int code = s.f.data[0] | (s.f.data[1] << 8);
    if (code != 0x8130 || s.ns < last_master_hb[s.bus]) continue;
    emcy.emplace(std::make_pair(s.bus, static_cast<int>(info.node)), s.ns);
  }
  // The bound: the median over the drives within 30 ± 3 ms, and none later than 45 ms. The
  // listener and the emulator are threads of a shared host: one descheduled for a few ms shifts
  // a stamp (seen: 3 of 7 drives at 35 ms under a load of 4.5 on 2 cores), but a timer that
  // waits for a frame is 70 ms late on every drive. A sanitizer build's threads run later still.
  const double tol_ms = torquelab::testing::kSanitized ? 10.0 : 3.0, latest_ms = 45;
  std::vector<double> delays;
  int reported = 0;
  for (int i = 0; i < kJoints; ++i) {
    int bus = -1;
    for (size_t b = 0; b < cfg.buses.size(); ++b)
      if (cfg.buses[b].name == cfg.joints[i].bus) bus = static_cast<int>(b);
    auto it = emcy.find({bus, cfg.joints[i].node});
    if (it == emcy.end()) {
      ADD_FAILURE() << "joint " << i + 1 << " (node " << cfg.joints[i].node
                    << "): no EMCY 0x8130 after the master froze";
      continue;
    }
    ++reported;
    const double after_ms = (it->second - last_master_hb[bus]) * 1e-6;
    std::printf("joint %d: EMCY 0x8130 %.2f ms after the master's last heartbeat\n", i + 1, after_ms);
    delays.push_back(after_ms);
    EXPECT_GE(after_ms, cfg.drive_watch_master_ms - tol_ms) << "joint " << i + 1 << ": before its timeout";
    EXPECT_LE(after_ms, latest_ms) << "joint " << i + 1;
    EXPECT_NE(emu->drive(i).drive_state(), canopen::DriveState::OperationEnabled) << "joint " << i + 1;
    EXPECT_EQ(emu->joints().joint(i).torque(), 0.0) << "joint " << i + 1 << ": the torque is off";
  }
  EXPECT_EQ(reported, kJoints);
  if (!delays.empty()) {
    std::sort(delays.begin(), delays.end());
    EXPECT_NEAR(delays[delays.size() / 2], cfg.drive_watch_master_ms, tol_ms) << "the median over the drives";
  }
  backend.reset();
}

// With no SYNC the arm still moves (a real arm does not wait for its master): the same frozen
// master, joint 2's drive with a holding brake that closes 50 ms after the drive leaves
// Operation enabled (a drive profile, as some drives' brake closing times are), the others at
// once. From the freeze joint 2 keeps its last target, the holding torque, for the drives'
// 30 ms watch of the master, so the arm stays; then the quick stop takes the torque off and the
// others' brakes hold, so joint 2 alone falls under gravity until its brake closes:
// Δq₂ = −½ (g₂ / M₂₂) T² with T = 50 ms (M₂₂ of the whole model, the other joints locked; the
// 0.5 N·m·s/rad of viscous friction changes it by under 1 %). Before, the plant stepped on SYNCs
// only, and a dead master froze the emulated arm.
TEST(EmulatorTime, WithNoSyncTheArmMovesUnderTheDrivesTorquesUntilItsBrakesHold) {
  const RobotDescription robot = load_robot(std::string(TORQUELAB_SOURCE_DIR) + "/robots/iiwa14/robot.yaml");
  CanBackendConfig cfg = realtime_config("sag");
  constexpr int64_t kEngageMs = 50;  // longer: the tool reaches the table (at about 0.07 rad)
  cfg.joints[1].emulate.brake_engage_ms = kEngageMs;

  std::vector<std::unique_ptr<Hub>> hubs;
  for (const auto& b : cfg.buses) {
    hubs.push_back(std::make_unique<Hub>(b.name));
    hubs.back()->start();
  }
  auto emu = std::make_unique<ArmEmulator>(robot, cfg, sim::PlantOptions{}, /*lockstep=*/false);
  auto backend = std::make_unique<CanBackend>(cfg);
  ASSERT_TRUE(test::wait_until([&] {
    for (auto& h : hubs)
      if (h->client_count() != 2) return false;
    return true;
  }));
  std::atomic<bool> stop_emu{false};
  bool served = true;
  emu->power_on(monotonic_now().count());
  std::thread server([&] { served = emu->serve(stop_emu, /*poll_ms=*/100); });
  std::vector<hal::Drive*> drives = bring_up_and_hold(*backend, robot);
  Model model(robot);
  ModelData d = model.make_data();
  VectorN q(kJoints), qd = VectorN::Zero(kJoints);
  double q2_frozen = 0;
  for (int i = 0; i < kJoints; ++i) q[i] = drives[i]->read().position;
  q2_frozen = q[1];
  std::this_thread::sleep_for(std::chrono::milliseconds(400));  // watch 30 ms + brake 50 ms, and at rest
  stop_emu = true;
  server.join();
  ASSERT_TRUE(served) << emu->last_error();
  std::vector<double> qt(kJoints), qdt(kJoints);
  emu->joints().plant().true_joint_state(qt.data(), qdt.data());
  model.compute(q, qd, d);
  const double T = kEngageMs * 1e-3, expected = -0.5 * d.g[1] / d.M(1, 1) * T * T;
  const double fell = qt[1] - q2_frozen;
  std::printf("joint 2 after the master froze: moved %.4f rad (closed form %.4f rad), at rest %.2e rad/s\n", fell,
              expected, std::abs(qdt[1]));
  EXPECT_GT(std::abs(expected), 0.01) << "the test needs a visible fall";
  EXPECT_NEAR(fell, expected, 0.05 * std::abs(expected)) << "joint 2 fell for its brake's closing time";
  EXPECT_LT(std::abs(qdt[1]), 1e-6) << "the brake holds it";
  for (int i = 0; i < kJoints; ++i) {
    EXPECT_TRUE(emu->joints().braked(i)) << "joint " << i + 1;
    if (i != 1) {
      EXPECT_NEAR(qt[i], q[i], 2e-3) << "joint " << i + 1 << " was braked at once";
    }
  }
  backend.reset();
}

}  // namespace
}  // namespace torquelab::can::emulator::arm
