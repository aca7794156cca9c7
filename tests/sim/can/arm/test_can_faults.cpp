// CAN faults end to end: the HAL loop (lockstep) over the CAN backend and the emulated iiwa14,
// all in this process — hubs the test hosts, the arm emulator serving them on a thread, the
// HAL loop on another, a client on LCM (udpm, ttl=0, one port per test) that answers every
// state with gravity compensation and a joint PD toward a goal away from home, so the arm is
// moving when the fault comes. Everything runs on bus time (one plant step per SYNC), so the
// fault's timing is exact: it is asserted in cycles.
//
// Each test: a fault mid-motion → the HAL's status is FAULT and its reason names the node (or
// the bus, or the sensor) and the cause; no published command torque is non-finite; the arm
// recovers by RESET + ENABLE (and moves again under the client's commands).
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <thread>

#include "can/port/port_test_support.h"
#include "hal/can/master/can_backend.h"
#include "hal/can/port/hub.h"
#include "hal/can/port/hub_port.h"
#include "hal/loop.h"
#include "lcmtypes/channels.h"
#include "model/model.h"
#include "robots/description/robot.h"
#include "sim/can/arm/arm_emulator.h"

namespace torquelab::can::emulator::arm {
namespace {

using master::CanBackend;
using master::CanBackendConfig;

constexpr int kJoints = 7;
const char* kPrefix = "CANF";

std::string url(int port) { return "udpm://239.255.76.67:" + std::to_string(port) + "?ttl=0"; }

CanBackendConfig test_config(const std::string& tag) {
  CanBackendConfig c = master::load_can_config(std::string(TORQUELAB_SOURCE_DIR) + "/tests/sim/can/arm/data/can.yaml");
  std::map<std::string, std::string> renamed;
  for (auto& b : c.buses) {
    renamed[b.name] = test::bus_name(tag + "-" + b.name);
    b.name = renamed[b.name];
  }
  for (auto& j : c.joints) j.bus = renamed.at(j.bus);
  if (c.ft) c.ft->bus = renamed.at(c.ft->bus);
  // The shipped timing (robots/iiwa14/can.yaml, the CanBackendConfig defaults).
  c.heartbeat_timeout_ms = 60;
  c.drive_heartbeat_ms = 20;
  c.master_heartbeat_ms = 10;
  c.drive_watch_master_ms = 30;
  c.tpdo_timeout_ms = 10;
  c.lockstep = true;
  return c;
}

/// The emulated arm, the CAN backend and the HAL loop, in lockstep.
struct Stack {
  RobotDescription robot = load_robot(std::string(TORQUELAB_SOURCE_DIR) + "/robots/iiwa14/robot.yaml");
  CanBackendConfig cfg;
  std::vector<std::unique_ptr<Hub>> hubs;
  std::unique_ptr<ArmEmulator> emu;
  std::atomic<bool> emu_stop{false};
  std::thread emu_thread;
  bool served_ok = true;
  std::unique_ptr<CanBackend> backend;
  lcm::LCM lcm;
  std::unique_ptr<hal::HalLoop> loop;
  std::atomic<bool> hal_stop{false};
  std::thread hal_thread;
  std::string hal_error;

  Stack(const std::string& tag, int port) : cfg(test_config(tag)), lcm(url(port)) {
    for (const auto& b : cfg.buses) {
      hubs.push_back(std::make_unique<Hub>(b.name));
      hubs.back()->start();
    }
    emu = std::make_unique<ArmEmulator>(robot, cfg, sim::PlantOptions{}, /*lockstep=*/true);
    backend = std::make_unique<CanBackend>(cfg);
    EXPECT_TRUE(test::wait_until([&] {
      for (auto& h : hubs)
        if (h->client_count() != 2) return false;
      return true;
    }));
    emu->power_on(0);
    serve();
    backend->bring_up(std::chrono::milliseconds(10'000));
    hal::LoopOptions o;
    o.prefix = kPrefix;
    o.mode = hal::TimingMode::Lockstep;
    o.watchdog_timeout = 2.0;  // wall time per answer in lockstep: generous under load
    o.status_rate = 50;
    o.max_sample_age = 0.02;
    loop = std::make_unique<hal::HalLoop>(*backend, robot, lcm, o);
    hal_thread = std::thread([this] {
      try {
        loop->run(hal_stop);
      } catch (const std::exception& e) {
        hal_error = e.what();
      }
    });
  }
  ~Stack() {
    hal_stop = true;
    if (hal_thread.joinable()) hal_thread.join();
    loop.reset();
    backend.reset();
    halt();
  }
  void serve() {
    emu_stop = false;
    emu_thread = std::thread([this] { served_ok = emu->serve(emu_stop) && served_ok; });
  }
  void halt() {
    if (!emu_thread.joinable()) return;
    emu_stop = true;
    emu_thread.join();
    EXPECT_TRUE(served_ok) << emu->last_error();
  }
  /// Runs `f` with the emulator's thread stopped (the nodes and the plant are not thread-safe).
  /// The HAL waits for the answers meanwhile (lockstep), so nothing moves.
  void with_emulator_stopped(const std::function<void()>& f) {
    halt();
    f();
    serve();
  }
};

/// A supervisor stand-in on LCM: τ = g(q) + Kp (q_goal − q) − Kd q̇ for every state.
struct Client {
  lcm::LCM lcm;
  Model model;
  ModelData data;
  std::vector<double> goal;
  std::vector<joint_state_t> states;
  std::optional<hal_status_t> status;
  int64_t lease = 0, next_id = 0;
  bool commanding = true;
  bool non_finite = false;

  Client(int port, const RobotDescription& robot) : lcm(url(port)), model(robot), data(model.make_data()) {
    goal = robot.config.home;
    lcm.subscribeFunction(channels::joint_state(kPrefix), &Client::on_state, this)->setQueueCapacity(10000);
    lcm.subscribeFunction(channels::hal_status(kPrefix), &Client::on_status, this)->setQueueCapacity(1000);
  }
  static void on_status(const lcm::ReceiveBuffer*, const std::string&, const hal_status_t* m, Client* c) {
    if (std::getenv("CANF_DEBUG") &&
        (!c->status || c->status->state != m->state || c->status->state_reason != m->state_reason)) {
      std::fprintf(stderr, "status at cycle %lld: state %d: %s; drives", static_cast<long long>(m->cycles), m->state,
                   m->state_reason.c_str());
      for (int i = 0; i < m->num_joints; ++i) std::fprintf(stderr, " %d/0x%X", m->drive_state[i], m->drive_fault[i]);
      std::fprintf(stderr, "; last error %s\n", m->last_error.c_str());
    }
    c->status = *m;
  }
  static void on_state(const lcm::ReceiveBuffer*, const std::string&, const joint_state_t* m, Client* c) {
    c->states.push_back(*m);
    for (double t : m->torque_applied) c->non_finite |= !std::isfinite(t);
    if (!c->commanding || !c->lease || m->hal_state != hal_status_t::STATE_ENABLED) return;
    VectorN q(kJoints), qd(kJoints);
    for (int i = 0; i < kJoints; ++i) {
      q[i] = m->position[i];
      qd[i] = m->velocity[i];
    }
    c->model.compute(q, qd, c->data);
    joint_command_t cmd{};
    cmd.state_seq = m->seq;
    cmd.lease = c->lease;
    cmd.num_joints = kJoints;
    cmd.torque.resize(kJoints);
    for (int i = 0; i < kJoints; ++i) {
      const double kp = i < 4 ? 60.0 : 6.0, kd = i < 4 ? 8.0 : 0.6;  // the wrist's links are light
      cmd.torque[i] = c->data.g[i] + kp * (c->goal[i] - q[i]) - kd * qd[i];
    }
    c->lcm.publish(channels::joint_command(kPrefix), &cmd);
  }
  bool pump(const std::function<bool()>& done, double seconds) {
    const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
    while (!done() && std::chrono::steady_clock::now() < end) lcm.handleTimeout(10);
    return done();
  }
  hal_status_t request(int8_t kind) {
    hal_request_t r{};
    r.request_id = ++next_id;
    r.kind = kind;
    r.requester = "test";
    r.lease = lease;
    lcm.publish(channels::hal_request(kPrefix), &r);
    EXPECT_TRUE(pump([&] { return status && status->request_id == r.request_id; }, 20))
        << "no answer to request kind " << int(kind);
    return status ? *status : hal_status_t{};
  }
  int8_t state() const { return status ? status->state : -1; }
  int64_t seq() const { return states.empty() ? -1 : states.back().seq; }
  /// Waits until `n` more states were published.
  bool run(int n, double seconds = 60) {
    const int64_t until = seq() + n;
    return pump([&] { return seq() >= until; }, seconds);
  }
};

/// Brings the stack up and the arm moving (joint 1 toward a goal 0.3 rad away).
void start_moving(Stack& s, Client& c) {
  ASSERT_TRUE(c.pump([&] { return !c.states.empty() && c.status; }, 20)) << "no state from the HAL";
  hal_status_t st = c.request(hal_request_t::ACQUIRE);
  ASSERT_TRUE(st.request_ok) << st.request_message;
  c.lease = st.lease;
  st = c.request(hal_request_t::ENABLE);
  ASSERT_TRUE(st.request_ok) << st.request_message;
  c.goal[0] += 0.3;  // base rotation: the tool stays at its height, clear of the table
  ASSERT_TRUE(c.run(150)) << s.hal_error;
  ASSERT_EQ(c.state(), int(hal_status_t::STATE_ENABLED)) << c.status->state_reason;
  ASSERT_GT(std::abs(c.states.back().velocity[0]), 0.05) << "the arm is moving when the fault comes";
}

/// Waits for FAULT; returns the state seq at which it was first published.
int64_t wait_fault(Stack& s, Client& c) {
  EXPECT_TRUE(c.pump([&] { return c.state() == hal_status_t::STATE_FAULT; }, 30)) << s.hal_error;
  for (const auto& m : c.states)
    if (m.hal_state == hal_status_t::STATE_FAULT) return m.seq;
  return -1;
}

/// RESET + ENABLE, then 300 cycles under the client's commands: still ENABLED, every drive
/// enabled, the arm at its goal.
void recover(Stack& s, Client& c) {
  hal_status_t st = c.request(hal_request_t::RESET);
  ASSERT_TRUE(st.request_ok) << st.request_message;
  EXPECT_EQ(st.state, int(hal_status_t::STATE_DISABLED)) << st.state_reason;
  st = c.request(hal_request_t::ENABLE);
  ASSERT_TRUE(st.request_ok) << st.request_message << " (state reason: " << st.state_reason << ")";
  ASSERT_TRUE(c.run(600)) << s.hal_error;
  ASSERT_TRUE(c.status);
  EXPECT_EQ(c.state(), int(hal_status_t::STATE_ENABLED)) << c.status->state_reason;
  for (int i = 0; i < kJoints; ++i) EXPECT_EQ(c.status->drive_state[i], int(hal_status_t::DRIVE_ENABLED)) << i;
  for (int i = 0; i < kJoints; ++i)
    EXPECT_NEAR(c.states.back().position[i], c.goal[i], 0.05) << "joint " << i << " back under control";
  EXPECT_FALSE(c.non_finite);
}

TEST(CanFaults, DriveEmcyMidMotionFaultsNamingNodeAndCodeThenRecovers) {
  Stack s("f-emcy", 7717);
  Client c(7717, s.robot);
  start_moving(s, c);
  const int64_t at = c.seq();
  s.with_emulator_stopped([&] { s.emu->drive(3).inject_fault(0x2310); });  // joint 4: over-current
  const int64_t faulted = wait_fault(s, c);
  EXPECT_LE(faulted - at, 3) << "the EMCY is handled in the cycle it arrives";
  const std::string reason = c.status->state_reason;
  EXPECT_NE(reason.find("drive fault: iiwa_joint_4"), std::string::npos) << reason;
  EXPECT_NE(reason.find("EMCY 0x2310"), std::string::npos) << reason;
  EXPECT_EQ(c.status->drive_fault[3], 0x2310);
  EXPECT_EQ(c.status->drive_state[3], int(hal_status_t::DRIVE_FAULT));
  EXPECT_FALSE(c.non_finite);
  recover(s, c);
}

TEST(CanFaults, OneDrivesHeartbeatLostFaultsWithinTheConsumerTimeThenRecovers) {
  Stack s("f-hb", 7718);
  Client c(7718, s.robot);
  start_moving(s, c);
  const int64_t at = c.seq();
  s.with_emulator_stopped([&] { s.emu->drive(1).set_heartbeat_muted(true); });
  const int64_t faulted = wait_fault(s, c);
  // The last heartbeat came ≤ 20 ms before the mute; the consumer allows 60 ms of silence.
  EXPECT_GE(faulted - at, 40);
  EXPECT_LE(faulted - at, 64);
  const std::string reason = c.status->state_reason;
  EXPECT_NE(reason.find("heartbeat lost"), std::string::npos) << reason;
  EXPECT_NE(reason.find("iiwa_joint_2"), std::string::npos) << reason;
  EXPECT_EQ(c.status->drive_fault[1], 0x8130);
  EXPECT_FALSE(c.non_finite);
  s.with_emulator_stopped([&] { s.emu->drive(1).set_heartbeat_muted(false); });
  recover(s, c);
}

TEST(CanFaults, DriveThatRebootsMidRunFaultsAndResetRunsItsBringupAgain) {
  Stack s("f-boot", 7719);
  Client c(7719, s.robot);
  start_moving(s, c);
  const int64_t at = c.seq();
  s.with_emulator_stopped([&] { s.emu->drive(5).reboot(); });  // joint 6: boot-up 0x704 (node 4 on can1)
  const int64_t faulted = wait_fault(s, c);
  EXPECT_LE(faulted - at, 3);
  const std::string reason = c.status->state_reason;
  EXPECT_NE(reason.find("iiwa_joint_6"), std::string::npos) << reason;
  EXPECT_NE(reason.find("rebooted"), std::string::npos) << reason;
  EXPECT_FALSE(c.non_finite);
  recover(s, c);  // RESET re-runs its whole bring-up (SDO configuration, NMT start, walk)
  EXPECT_EQ(s.emu->drive(5).nmt_state(), canopen::NmtState::Operational);
}

TEST(CanFaults, BusOffFaultsEveryDriveOnThatBusThenRecoversAfterTheRestart) {
  Stack s("f-busoff", 7720);
  Client c(7720, s.robot);
  start_moving(s, c);
  // The bus's "controller" reports bus-off (an error frame, as SocketCAN delivers it).
  HubPort controller(s.cfg.buses[1].name);
  can_frame e{};
  e.can_id = CAN_ERR_FLAG | CAN_ERR_BUSOFF;
  e.len = CAN_ERR_DLC;
  ASSERT_TRUE(controller.send(e).ok());
  wait_fault(s, c);
  const std::string reason = c.status->state_reason;
  EXPECT_NE(reason.find("bus " + s.cfg.buses[1].name + ": bus-off"), std::string::npos) << reason;
  for (int i = 0; i < kJoints; ++i) {
    const bool on_bus = s.cfg.joints[i].bus == s.cfg.buses[1].name;
    EXPECT_EQ(c.status->drive_state[i] == int(hal_status_t::DRIVE_FAULT), on_bus) << "joint " << i;
  }
  EXPECT_FALSE(c.non_finite);
  can_frame restarted{};
  restarted.can_id = CAN_ERR_FLAG | CAN_ERR_RESTARTED;
  restarted.len = CAN_ERR_DLC;
  ASSERT_TRUE(controller.send(restarted).ok());
  recover(s, c);
}

TEST(CanFaults, SensorReportingAFaultFaultsTheHalNamingItThenRecovers) {
  Stack s("f-ft", 7721);
  Client c(7721, s.robot);
  start_moving(s, c);
  const int64_t at = c.seq();
  s.with_emulator_stopped([&] { s.emu->ati()->set_status(0x0002); });  // a critical status bit
  const int64_t faulted = wait_fault(s, c);
  EXPECT_LE(faulted - at, 3);
  const std::string reason = c.status->state_reason;
  EXPECT_NE(reason.find("F/T sensor fault"), std::string::npos) << reason;
  EXPECT_NE(reason.find("status 0x00000002"), std::string::npos) << reason;
  EXPECT_FALSE(c.non_finite);
  s.with_emulator_stopped([&] { s.emu->ati()->set_status(0); });
  ASSERT_TRUE(c.run(20)) << s.hal_error;  // the HAL in FAULT still cycles (quick stop): fresh samples
  recover(s, c);
}

// An SDO abort during bring-up: the backend refuses to come up, naming the node, the object
// and the abort (the HAL exits with it; nothing was enabled).
TEST(CanFaults, SdoAbortDuringBringupNamesNodeObjectAndAbortCode) {
  CanBackendConfig cfg = test_config("f-sdo");
  std::vector<std::unique_ptr<Hub>> hubs;
  for (const auto& b : cfg.buses) {
    hubs.push_back(std::make_unique<Hub>(b.name));
    hubs.back()->start();
  }
  RobotDescription robot = load_robot(std::string(TORQUELAB_SOURCE_DIR) + "/robots/iiwa14/robot.yaml");
  ArmEmulator emu(robot, cfg, sim::PlantOptions{}, /*lockstep=*/true);
  emu.drive(2).refuse_write(0x6060, 0, 0x06090030);  // joint 3 refuses CST: value range exceeded
  CanBackend backend(cfg);
  ASSERT_TRUE(test::wait_until([&] {
    for (auto& h : hubs)
      if (h->client_count() != 2) return false;
    return true;
  }));
  emu.power_on(0);
  std::atomic<bool> stop{false};
  std::thread server([&] { emu.serve(stop); });
  std::string error;
  try {
    backend.bring_up(std::chrono::milliseconds(10'000));
  } catch (const std::exception& e) {
    error = e.what();
  }
  stop = true;
  server.join();
  EXPECT_NE(error.find("node 4"), std::string::npos) << error;
  EXPECT_NE(error.find("0x6060"), std::string::npos) << error;
  EXPECT_NE(error.find("06090030"), std::string::npos) << error;
  for (auto* d : backend.drives()) EXPECT_NE(d->state(), hal::DriveState::Enabled);
}

}  // namespace
}  // namespace torquelab::can::emulator::arm
