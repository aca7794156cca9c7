// The CAN master's cycle cost inside the HAL (issue: the CAN path in real time): what
// CanBackend::write() + read() cost the HAL's thread per cycle, for the iiwa14 of
// robots/iiwa14/can.yaml — 7 CiA 402 drives and the ATI F/T sensor on 4 buses — against the
// arm emulator (one thread serving its own hubs, as torquelab-arm-emulator does).
//
//   build/bench/hal/bench_can_master [cycles]     (default 20000)
//
// The master runs in lockstep, so read() returns once every answer to its SYNC is in; the
// cost is the calling thread's CPU time (CLOCK_THREAD_CPUTIME_ID) over write() + read(): the
// frames built, sent, received and decoded, the watchdogs — not the time spent blocked
// waiting for the emulator. Wall time per cycle is printed beside (it includes the emulator's
// step and the wait). Percentiles are nearest rank over all cycles.
#include <time.h>

#include <algorithm>
#include <atomic>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "hal/can/master/can_backend.h"
#include "hal/can/port/hub.h"
#include "robots/description/robot.h"
#include "sim/can/arm/arm_emulator.h"

namespace {

int64_t thread_ns() {
  timespec t{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return int64_t{t.tv_sec} * 1'000'000'000 + t.tv_nsec;
}
int64_t wall_ns() {
  timespec t{};
  clock_gettime(CLOCK_MONOTONIC, &t);
  return int64_t{t.tv_sec} * 1'000'000'000 + t.tv_nsec;
}
double pct(std::vector<double> v, double p) {
  std::sort(v.begin(), v.end());
  const size_t k = std::min(v.size() - 1, static_cast<size_t>(std::max(0.0, p * v.size() - 1e-9)));
  return v[k];
}

}  // namespace

int main(int argc, char** argv) {
  using namespace torquelab;
  namespace cm = can::master;
  const int cycles = argc > 1 ? std::atoi(argv[1]) : 20000;
  const std::string src = TORQUELAB_SOURCE_DIR;
  const RobotDescription robot = load_robot(src + "/robots/iiwa14/robot.yaml");
  cm::CanBackendConfig cfg = cm::load_can_config(src + "/robots/iiwa14/can.yaml");
  const std::string tag = "bench" + std::to_string(::getpid()) + "-";
  for (auto& b : cfg.buses) b.kind = "hub";
  for (auto& b : cfg.buses) b.name = tag + b.name;
  for (auto& j : cfg.joints) j.bus = tag + j.bus;
  if (cfg.ft) cfg.ft->bus = tag + cfg.ft->bus;
  cfg.lockstep = true;

  std::vector<std::unique_ptr<can::Hub>> hubs;
  std::vector<can::Hub*> hub_ptrs;
  for (const auto& b : cfg.buses) {
    hubs.push_back(std::make_unique<can::Hub>(b.name));
    hub_ptrs.push_back(hubs.back().get());
  }
  auto open_local = [&](const std::string& bus) -> std::unique_ptr<can::CanPort> {
    for (auto& h : hubs)
      if (h->bus() == bus) return h->local_port();
    return nullptr;
  };
  can::emulator::arm::ArmEmulator emu(robot, cfg, {}, /*lockstep=*/true, open_local);
  std::atomic<bool> stop{false};
  emu.power_on(0);
  cm::CanBackend backend(cfg);
  std::thread server([&] { emu.serve_hubs(hub_ptrs, stop); });
  backend.bring_up(std::chrono::milliseconds(20'000));
  // Drives disabled (brakes on, the arm still): the frames are the same as under torque, so
  // is the master's work.
  for (auto* d : backend.drives()) d->disable();
  for (int k = 0; k < 200; ++k) {
    backend.write();
    backend.read();
  }
  std::vector<double> cpu_us, wall_us;
  cpu_us.reserve(cycles);
  wall_us.reserve(cycles);
  for (int k = 0; k < cycles; ++k) {
    for (auto* d : backend.drives()) d->write_torque(0.0);
    const int64_t c0 = thread_ns(), w0 = wall_ns();
    backend.write();
    backend.read();
    cpu_us.push_back((thread_ns() - c0) * 1e-3);
    wall_us.push_back((wall_ns() - w0) * 1e-3);
  }
  stop = true;
  server.join();
  std::printf("CAN master cycle (write + read), %zu drives + F/T on %zu buses, %d cycles:\n", backend.drives().size(),
              cfg.buses.size(), cycles);
  std::printf("  HAL thread CPU  p50 %.1f us  p99 %.1f us  max %.1f us\n", pct(cpu_us, 0.5), pct(cpu_us, 0.99),
              pct(cpu_us, 1.0));
  std::printf("  wall (incl. the emulator's plant step and the wait)  p50 %.1f us  p99 %.1f us\n", pct(wall_us, 0.5),
              pct(wall_us, 0.99));
  return 0;
}
