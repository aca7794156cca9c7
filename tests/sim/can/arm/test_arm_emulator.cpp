// The arm emulator (sim/can/arm) under the real CAN master, both in lockstep: CanBackend on
// hubs the test hosts (bus names unique per test), tests/sim/can/arm/data/can.yaml, the iiwa14.
// The emulator serves the buses on a thread (as the program does, blocking on the ports); a
// cycle is the master's write (RPDOs, SYNC on every bus, F/T request) and read, which waits for
// every answer, so the plant state behind each sample is known: the state after exactly one
// plant step per cycle. Nothing here depends on the host's timing. To touch the plant, the test
// stops the emulator's thread (Rig::with_emulator_stopped).
#include <gtest/gtest.h>
#include <poll.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <functional>
#include <map>
#include <memory>
#include <numbers>
#include <thread>

#include "can/port/port_test_support.h"
#include "sim/can/arm/arm_emulator.h"
#include "hal/can/master/ati_ft_sensor.h"
#include "hal/can/master/can_backend.h"
#include "hal/can/port/hub.h"
#include "model/model.h"
#include "robots/description/robot.h"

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
    EXPECT_EQ(b.kind, "hub");
    renamed[b.name] = test::bus_name(tag + "-" + b.name);
    b.name = renamed[b.name];
  }
  for (auto& j : c.joints) j.bus = renamed.at(j.bus);
  if (c.ft) c.ft->bus = renamed.at(c.ft->bus);
  return c;
}

struct Rig {
  RobotDescription robot = iiwa();
  CanBackendConfig cfg;
  std::vector<std::unique_ptr<Hub>> hubs;
  std::unique_ptr<ArmEmulator> emu;
  std::unique_ptr<CanBackend> backend;
  std::vector<hal::Drive*> drives;
  std::atomic<bool> stop{false};
  std::thread server;
  bool served_ok = true;

  explicit Rig(const std::string& tag) : cfg(test_config(tag)) {
    cfg.lockstep = true;
    for (const auto& b : cfg.buses) {
      hubs.push_back(std::make_unique<Hub>(b.name));
      hubs.back()->start();
    }
    emu = std::make_unique<ArmEmulator>(robot, cfg, sim::PlantOptions{}, /*lockstep=*/true);
    backend = std::make_unique<CanBackend>(cfg);
    drives = backend->drives();
    EXPECT_TRUE(test::wait_until([&] {
      for (auto& h : hubs)
        if (h->client_count() != 2) return false;
      return true;
    }));
    emu->power_on(0);
    serve();
    backend->bring_up(std::chrono::milliseconds(10'000));
    for (int i = 0; i < kJoints; ++i) EXPECT_EQ(emu->joints().advances(i), emu->joints().steps()) << i;
  }
  ~Rig() {
    backend.reset();
    halt();
  }
  void serve() {
    stop = false;
    server = std::thread([this] { served_ok = emu->serve(stop) && served_ok; });
  }
  void halt() {
    if (!server.joinable()) return;
    stop = true;
    server.join();
    EXPECT_TRUE(served_ok) << emu->last_error();
  }
  /// Runs `f` with the emulator's thread stopped (the plant is not thread-safe).
  void with_emulator_stopped(const std::function<void()>& f) {
    halt();
    f();
    serve();
  }
  /// One cycle: write (torques staged before), then read, which waits for every drive's TPDO
  /// and the F/T sample. Afterwards drives[i]->read() is the plant state after steps().
  void cycle() {
    const uint64_t before = backend->master().syncs();
    backend->write();
    backend->read();
    ASSERT_EQ(backend->master().syncs(), before + 1);
  }
  void cycle_until(const std::function<bool()>& done, int max_cycles, const char* what) {
    for (int k = 0; k < max_cycles; ++k) {
      if (done()) return;
      cycle();
    }
    ASSERT_TRUE(done()) << what;
  }
  bool all_braked() const {
    for (int i = 0; i < kJoints; ++i)
      if (!emu->joints().braked(i)) return false;
    return true;
  }
  /// Disables every drive, waits for the brakes, puts the arm at q (at rest).
  void brake_and_reset(const std::vector<double>& q) {
    for (auto* d : drives) d->disable();
    cycle_until([&] { return all_braked(); }, 20, "brakes engage");
    const std::vector<double> qd(kJoints, 0.0);
    with_emulator_stopped([&] { emu->joints().reset(q.data(), qd.data()); });
    cycle();
  }
  void enable_all() {
    for (auto* d : drives) d->enable();
  }
  double rad_per_count(int i) const {
    return 2 * std::numbers::pi / (cfg.joints[i].encoder_counts_per_rev * cfg.joints[i].gear_ratio);
  }
  std::vector<double> home() const { return robot.config.home; }
};

TEST(ArmEmulator, DriveConfigMatchesTheMastersUnits) {
  CanBackendConfig::Joint j;
  j.name = "j";
  j.node = 9;
  j.encoder_counts_per_rev = 65536;
  j.gear_ratio = 120.5;
  j.rated_torque_mNm = 800;
  j.max_torque_permille = 3000;
  j.efficiency = 0.9;
  j.position_offset_inc = -1200;
  const DriveConfig c = drive_config(j);
  EXPECT_EQ(c.node, 9);
  EXPECT_EQ(c.encoder_increments, 65536u);
  EXPECT_EQ(c.gear_motor_revs, 241u);
  EXPECT_EQ(c.gear_shaft_revs, 2u);
  EXPECT_EQ(c.rated_torque_mNm, 800u);
  EXPECT_EQ(c.max_torque_permille, 3000);
  const auto u = joint_units(j);
  EXPECT_DOUBLE_EQ(u.efficiency, 0.9);
  EXPECT_DOUBLE_EQ(u.offset_rad, -1200 * 2 * std::numbers::pi / (65536 * 120.5));
  j.encoder_counts_per_rev = 1000.5;
  EXPECT_THROW(drive_config(j), std::invalid_argument);
}

// (a) τ = g(q) from the model through the CAN path holds the arm at home.
TEST(ArmEmulator, GravityCompensationHoldsTheArmAtHome) {
  Rig rig("hold");
  rig.brake_and_reset(rig.home());
  Model model(rig.robot);
  ModelData d = model.make_data();
  VectorN q(kJoints), qd(kJoints), q0(kJoints);
  for (int i = 0; i < kJoints; ++i) {
    q0[i] = rig.drives[i]->read().position;
    EXPECT_NEAR(q0[i], rig.home()[i], rig.rad_per_count(i)) << i;
  }
  rig.enable_all();
  double drift = 0;
  int enabled_at = -1;
  for (int k = 0; k < 1000 + 20; ++k) {
    for (int i = 0; i < kJoints; ++i) {
      q[i] = rig.drives[i]->read().position;
      qd[i] = rig.drives[i]->read().velocity;
    }
    drift = std::max(drift, (q - q0).cwiseAbs().maxCoeff());
    model.compute(q, qd, d);
    for (int i = 0; i < kJoints; ++i) rig.drives[i]->write_torque(d.g[i]);
    rig.cycle();
    if (enabled_at < 0 && rig.emu->joints().released_steps() > 0) enabled_at = k;
  }
  ASSERT_GE(enabled_at, 0) << "brakes never released";
  for (auto* dr : rig.drives) EXPECT_EQ(dr->state(), hal::DriveState::Enabled) << dr->name();
  EXPECT_GE(rig.emu->joints().released_steps(), 1000u);
  EXPECT_LT(drift, 1e-3);
  std::printf("hold: max drift %.3g rad over %llu released steps (g(q) of joint 2: %.2f N m)\n", drift,
              static_cast<unsigned long long>(rig.emu->joints().released_steps()), d.g[1]);
}

// (b) Zero torque, drives enabled: the arm falls; the positions read through CAN match a
// second plant stepped directly (brakes off, τ = 0) to within one encoder count, one plant
// step per cycle.
TEST(ArmEmulator, FallUnderGravityMatchesThePlantSteppedDirectly) {
  Rig rig("fall");
  rig.brake_and_reset(rig.home());
  sim::PlantOptions opts;
  opts.dt = 1.0 / rig.cfg.cycle_hz;
  sim::Plant ref(rig.robot, opts);  // at home, at rest, brakes released, τ = 0
  rig.enable_all();
  for (auto* dr : rig.drives) dr->write_torque(0.0);
  uint64_t ref_steps = 0;
  double worst_counts = 0, moved = 0;
  int cycles_released = 0, first_enabled = -1, first_released = -1;
  double qr[kJoints], qdr[kJoints];
  // 300 cycles: the arm falls ~0.1 rad and no joint reaches its stop yet (joint 6 does at
  // ~370: the stiff stop contact amplifies the 1e-9 rad difference the two plants' different
  // starts — brakes released at a step vs from the beginning — leave).
  for (int k = 0; k < 310; ++k) {
    rig.cycle();
    if (first_enabled < 0 && rig.drives[0]->state() == hal::DriveState::Enabled) first_enabled = k;
    const uint64_t r = rig.emu->joints().released_steps();
    if (r == 0) continue;
    if (first_released < 0) first_released = k;
    ++cycles_released;
    ASSERT_EQ(r, static_cast<uint64_t>(cycles_released)) << "one plant step per cycle";
    while (ref_steps < r) {
      ref.step();
      ++ref_steps;
    }
    ref.joint_state(qr, qdr);
    for (int i = 0; i < kJoints; ++i) {
      const double e = std::abs(rig.drives[i]->read().position - qr[i]) / rig.rad_per_count(i);
      worst_counts = std::max(worst_counts, e);
      moved = std::max(moved, std::abs(qr[i] - rig.home()[i]));
      ASSERT_LE(e, 1.0) << "joint " << i << " cycle " << k << " r " << r << " can " << rig.drives[i]->read().position
                        << " ref " << qr[i] << " emu plant " << rig.emu->joints().joint(i).position();
    }
  }
  // The drive enters Operation enabled at the SYNC of cycle first_enabled (its answer says so);
  // the brake releases one SYNC later (enabled at two consecutive steps), in cycle
  // first_enabled + 1 — the first SYNC whose RPDO carries the master's torque.
  EXPECT_EQ(first_released, first_enabled + 1);
  EXPECT_GE(cycles_released, 300);
  EXPECT_GT(moved, 0.01) << "the arm should fall";
  std::printf("fall: %d cycles, arm moved up to %.3f rad, worst |q_can - q_plant| = %.3f counts\n", cycles_released,
              moved, worst_counts);
}

// (c) The F/T reading through CAN equals the plant's sensor reading within one count.
TEST(ArmEmulator, FtReadingMatchesThePlantSensor) {
  Rig rig("ft");
  ASSERT_NE(rig.backend->ft_sensor(), nullptr);
  // One count of the calibration the master read from the board at bring-up (the emulated
  // board's: 1/32 N and 1/1000 N·m per gauge count), not the configured identity.
  ASSERT_TRUE(rig.backend->master().ft()->calibrated());
  const canopen::AtiCalibration cal = rig.backend->master().ft()->calibration();
  EXPECT_EQ(cal.counts_per_force, 1'000'000u);
  EXPECT_FLOAT_EQ(cal.matrix[2][2] / cal.counts_per_force, 1.0f / 32);
  EXPECT_FLOAT_EQ(cal.matrix[5][5] / cal.counts_per_torque, 1.0f / 1000);
  const double force_count = cal.matrix[0][0] / cal.counts_per_force;
  const double torque_count = cal.matrix[3][3] / cal.counts_per_torque;
  std::vector<double> q = rig.home();
  std::array<double, 3> previous{};
  for (int pose = 0; pose < 2; ++pose) {
    rig.brake_and_reset(q);
    for (int k = 0; k < 3; ++k) rig.cycle();
    const hal::WrenchSample w = rig.backend->ft_sensor()->read();
    const sim::WrenchReading p = rig.emu->plant().ft();
    EXPECT_EQ(w.status, hal::FtStatus::Ok);
    double fe = 0, te = 0;
    for (int a = 0; a < 3; ++a) {
      fe = std::max(fe, std::abs(w.force[a] - p.force[a]));
      te = std::max(te, std::abs(w.torque[a] - p.torque[a]));
      EXPECT_LE(std::abs(w.force[a] - p.force[a]), force_count) << "pose " << pose << " F" << a;
      EXPECT_LE(std::abs(w.torque[a] - p.torque[a]), torque_count) << "pose " << pose << " T" << a;
    }
    const double f = std::hypot(p.force[0], p.force[1], p.force[2]);
    EXPECT_GT(f, 1.0) << "the tool weighs on the sensor";
    if (pose == 1) {
      EXPECT_GT(std::hypot(p.force[0] - previous[0], p.force[1] - previous[1], p.force[2] - previous[2]), 0.5)
          << "another pose, another reading";
    }
    previous = p.force;
    std::printf("ft pose %d: |F| = %.3f N, F = (%.3f %.3f %.3f), worst error %.4f N, %.5f N m\n", pose, f, w.force[0],
                w.force[1], w.force[2], fe, te);
    q[5] += 0.8;
    q[6] += 0.5;
  }
}

// (d) A disabled drive's joint stays braked while the rest of the arm moves.
TEST(ArmEmulator, DisabledDrivesJointStaysBraked) {
  Rig rig("brake");
  rig.brake_and_reset(rig.home());
  Model model(rig.robot);
  ModelData d = model.make_data();
  VectorN q(kJoints), qd(kJoints);
  for (int i = 0; i < kJoints; ++i)
    if (i != 3) rig.drives[i]->enable();
  const double q3 = rig.drives[3]->read().position;
  double q1_moved = 0;
  for (int k = 0; k < 300; ++k) {
    for (int i = 0; i < kJoints; ++i) {
      q[i] = rig.drives[i]->read().position;
      qd[i] = rig.drives[i]->read().velocity;
    }
    model.compute(q, qd, d);
    for (int i = 0; i < kJoints; ++i) rig.drives[i]->write_torque(d.g[i] + (i == 1 ? 5.0 : 0.0));
    rig.cycle();
    ASSERT_EQ(rig.drives[3]->read().position, q3) << "cycle " << k;
    ASSERT_TRUE(rig.emu->joints().braked(3));
    q1_moved = std::max(q1_moved, std::abs(rig.drives[1]->read().position - rig.home()[1]));
  }
  EXPECT_EQ(rig.drives[3]->state(), hal::DriveState::Disabled);
  EXPECT_EQ(rig.drives[1]->state(), hal::DriveState::Enabled);
  EXPECT_FALSE(rig.emu->joints().braked(1));
  EXPECT_GT(q1_moved, 1e-3) << "joint 2 is driven and should move";
  std::printf("brake: joint 4 held at %.9f rad, joint 2 moved %.4f rad\n", q3, q1_moved);
}

}  // namespace
}  // namespace torquelab::can::emulator::arm
