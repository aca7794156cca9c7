// torquelab-arm-emulator --robot ROBOT.yaml --can CAN.yaml [--mode realtime|lockstep]: the whole arm of a can.yaml on
// the userspace CAN hub — one CiA 402 drive per joint and the wrist ATI F/T board, backed by
// one Simbody plant (sim/plant.h) started at the robot's home pose — so the HAL's CAN backend
// runs the real arm's code path on a machine without SocketCAN. Hosts one hub per bus of the
// can.yaml itself (refuses a bus another hub already serves), prints
//   torquelab-arm-emulator: ready: buses can0,can1,…
// to stderr once every hub listens, and serves everything from ONE thread: it is each hub's
// in-process client (Hub::local_port) and relays for it (ArmEmulator::serve_hubs), waking once
// or twice per cycle (the master's SYNC paces the plant); runs until SIGINT or SIGTERM, then
// prints its counters and exits 0.
// --mode lockstep (for torquelab-hal --backend can --mode lockstep): bus time, one plant step
// per SYNC round, answers after the step (arm_emulator.h); it blocks on the buses and needs
// no real-time priority.
// --socketcan: the buses are kernel CAN interfaces named as in the can.yaml (SocketCanPort)
// instead of hubs it hosts: in a lab, a second adapter cabled to the master's (a bench test of
// the master over real wires with no arm), or vcan interfaces beside the HAL on one kernel. Still
// one thread, polling the sockets (ArmEmulator::serve). Its sockets do not receive their own
// frames (CAN_RAW_RECV_OWN_MSGS off, the kernel default), as the hub's local clients do not.
#include <sched.h>
#include <sys/mman.h>
#include <signal.h>

#include <atomic>
#include <cerrno>
#include <cstdio>
#include <exception>
#include <memory>
#include <string>
#include <vector>

#include "sim/can/arm/arm_emulator.h"
#include "hal/can/master/can_config.h"
#include "hal/can/port/can_port.h"
#include "hal/can/port/hub.h"
#include "hal/can/port/socketcan_port.h"
#include "robots/description/robot.h"

namespace {

std::atomic<bool> g_stop{false};
static_assert(std::atomic<bool>::is_always_lock_free);

void on_signal(int) { g_stop.store(true); }

int usage(const char* argv0) {
  std::fprintf(stderr,
               "usage: %s --robot ROBOT.yaml --can CAN.yaml [--mode realtime|lockstep]\n"
               "          [--plant realistic|ideal] [--hub-namespace NS | --socketcan]\n"
               "  Emulates the arm of CAN.yaml (every joint's CiA 402 drive and the ATI F/T sensor)\n"
               "  on hubs it hosts for every bus, backed by one Simbody plant of ROBOT.yaml started\n"
               "  at its home pose. --mode lockstep: the answers to SYNC k after exactly one plant\n"
               "  step, every timer on bus time (for a HAL in --mode lockstep). --hub-namespace NS: the\n"
               "  hub buses are NS.<name> (torquelab-hal --can-hub --hub-namespace NS; torquelab up\n"
               "  --emulate gives every stack its own). --socketcan: the buses are the kernel's CAN\n"
               "  interfaces named in CAN.yaml (a second adapter cabled to the master's, or vcan\n"
               "  interfaces: `ip link add dev can0 type vcan && ip link set can0 up`) instead of\n"
               "  hubs; needs a kernel with SocketCAN. --plant ideal: no friction, ripple or sensor\n"
               "  noise (default: ROBOT.yaml's sim.plant, realistic if absent; the bus rounds and\n"
               "  delays either way). SIGINT/SIGTERM stop it.\n",
               argv0);
  return 2;
}

void print_counters(torquelab::can::emulator::arm::ArmEmulator& emu, bool ok) {
  unsigned long long rx = 0, tx = 0, dropped = 0, errors = 0;
  for (size_t b = 0; b < emu.buses().size(); ++b) {
    const auto& s = emu.stats(static_cast<int>(b));
    rx += s.received;
    tx += s.sent;
    dropped += s.tx_dropped;
    errors += s.tx_errors;
  }
  std::fprintf(stderr,
               "torquelab-arm-emulator: %s; %llu plant steps; received %llu, sent %llu, tx dropped %llu, "
               "tx errors %llu\n",
               ok ? "stopped" : emu.last_error().c_str(), static_cast<unsigned long long>(emu.joints().steps()), rx, tx,
               dropped, errors);
}

}  // namespace

int main(int argc, char** argv) {
  using namespace torquelab;
  std::string robot_file, can_file, mode = "realtime", hub_namespace, plant;
  bool socketcan = false;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    if (arg == "-h" || arg == "--help") {
      usage(argv[0]);
      return 0;
    }
    if (arg == "--socketcan") {
      socketcan = true;
      continue;
    }
    if (i + 1 >= argc) {
      std::fprintf(stderr, "torquelab-arm-emulator: unknown argument or missing value '%s'\n", arg.c_str());
      return usage(argv[0]);
    }
    const std::string value = argv[++i];
    if (arg == "--robot")
      robot_file = value;
    else if (arg == "--can")
      can_file = value;
    else if (arg == "--mode")
      mode = value;
    else if (arg == "--hub-namespace")
      hub_namespace = value;
    else if (arg == "--plant")
      plant = value;
    else {
      std::fprintf(stderr, "torquelab-arm-emulator: unknown argument '%s'\n", arg.c_str());
      return usage(argv[0]);
    }
  }
  if (robot_file.empty() || can_file.empty()) return usage(argv[0]);
  if (mode != "realtime" && mode != "lockstep") {
    std::fprintf(stderr, "torquelab-arm-emulator: --mode '%s' (expected realtime or lockstep)\n", mode.c_str());
    return usage(argv[0]);
  }
  if (!plant.empty() && plant != "realistic" && plant != "ideal") {
    std::fprintf(stderr, "torquelab-arm-emulator: --plant '%s' (expected realistic or ideal)\n", plant.c_str());
    return usage(argv[0]);
  }
  if (socketcan && !hub_namespace.empty()) {
    std::fprintf(stderr, "torquelab-arm-emulator: --hub-namespace names hub buses; --socketcan uses none\n");
    return usage(argv[0]);
  }
  const bool lockstep = mode == "lockstep";

  // The emulator stands in for hardware, which answers a SYNC within microseconds: run it at
  // SCHED_FIFO 85, above the HAL's 80, when permitted (a late TPDO is counted by the master,
  // not a fault, but it is a cycle of stale feedback).
  if (!lockstep) {  // lockstep: nothing is late, the master waits for the answers
    sched_param sp{};
    sp.sched_priority = 85;
    if (sched_setscheduler(0, SCHED_FIFO, &sp) != 0)
      std::fprintf(stderr, "torquelab-arm-emulator: warning: SCHED_FIFO refused: TPDOs may be late under load\n");
    // Its pages stay in memory, as the HAL's do: a page the kernel took back (this kernel runs
    // DAMON's reclaim) costs a fault on a cycle that must not wait.
    if (mlockall(MCL_CURRENT | MCL_FUTURE) != 0)
      std::fprintf(stderr, "torquelab-arm-emulator: warning: mlockall refused: page faults may delay answers\n");
  }
  struct sigaction sa {};
  sa.sa_handler = on_signal;
  sigemptyset(&sa.sa_mask);
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);

  try {
    RobotDescription robot = load_robot(robot_file);
    if (!plant.empty()) robot.config.sim.ideal = plant == "ideal";
    const can::master::CanBackendConfig can = can::master::load_can_config(can_file);
    if (can.buses.empty()) throw std::invalid_argument(can_file + ": no buses");
    if (socketcan) {
      // The kernel's interfaces: the sockets are opened (and every failure named) before any
      // node exists; serve() polls them from this thread.
      std::string names;
      auto open_socketcan = [&](const std::string& bus) -> std::unique_ptr<can::CanPort> {
        auto port = std::make_unique<can::SocketCanPort>(bus);
        names += (names.empty() ? "" : ",") + bus;
        return port;
      };
      std::unique_ptr<can::emulator::arm::ArmEmulator> emu;
      try {
        emu = std::make_unique<can::emulator::arm::ArmEmulator>(robot, can, sim::PlantOptions{}, lockstep,
                                                                open_socketcan);
      } catch (const can::CanPortError& e) {
        std::fprintf(stderr, "torquelab-arm-emulator: --socketcan: %s%s\n", e.what(),
                     e.error_number() == EAFNOSUPPORT || e.error_number() == EPROTONOSUPPORT
                         ? " (or run the emulator without --socketcan: it then hosts hub buses)"
                         : "");
        return 1;
      }
      std::fprintf(stderr, "torquelab-arm-emulator: ready: SocketCAN interfaces %s; %zu drives", names.c_str(),
                   can.joints.size());
      if (can.ft) std::fprintf(stderr, ", F/T sensor on %s base 0x%02X", can.ft->bus.c_str(), can.ft->base_id);
      std::fprintf(stderr, ", plant dt %g s (%s), %s\n", emu->plant().dt(),
                   emu->plant().ideal() ? "ideal" : "realistic", mode.c_str());
      std::fflush(stderr);
      const bool ok = emu->run(g_stop);
      print_counters(*emu, ok);
      return ok ? 0 : 1;
    }
    std::vector<std::unique_ptr<can::Hub>> hubs;
    std::string names;
    // Every bus of the can.yaml is served here as a hub bus, whatever its kind says: the HAL opens
    // them as hubs with --can-hub (torquelab up --emulate passes it).
    auto hub_name = [&](const std::string& bus) { return hub_namespace.empty() ? bus : hub_namespace + "." + bus; };
    for (const auto& b : can.buses) {
      try {
        hubs.push_back(std::make_unique<can::Hub>(hub_name(b.name)));
      } catch (const can::CanPortError& e) {
        std::fprintf(stderr,
                     "torquelab-arm-emulator: bus %s is already served by another hub "
                     "(torquelab-can-hub or another emulator); stop it first (%s)\n",
                     hub_name(b.name).c_str(), e.what());
        return 1;
      }
      if (!names.empty()) names += ',';
      names += hub_name(b.name);
    }
    // The emulator is each hub's local client and services the hubs from its own thread.
    std::vector<can::Hub*> hub_ptrs;
    for (auto& h : hubs) hub_ptrs.push_back(h.get());
    auto open_local = [&](const std::string& bus) -> std::unique_ptr<can::CanPort> {
      for (auto& h : hubs)
        if (h->bus() == hub_name(bus)) return h->local_port();
      throw std::invalid_argument("no hub for bus " + bus);
    };
    can::emulator::arm::ArmEmulator emu(robot, can, {}, lockstep, open_local);
    std::fprintf(stderr, "torquelab-arm-emulator: ready: buses %s; %zu drives", names.c_str(), can.joints.size());
    if (can.ft) std::fprintf(stderr, ", F/T sensor on %s base 0x%02X", can.ft->bus.c_str(), can.ft->base_id);
    std::fprintf(stderr, ", plant dt %g s (%s), %s\n", emu.plant().dt(), emu.plant().ideal() ? "ideal" : "realistic",
                 mode.c_str());
    std::fflush(stderr);
    emu.power_on(can::monotonic_now().count());
    const bool ok = emu.serve_hubs(hub_ptrs, g_stop);
    print_counters(emu, ok);
    std::fprintf(stderr, "torquelab-arm-emulator: longest wait for a frame %.1f ms, longest turn %.2f ms\n",
                 emu.longest_wait_ns() * 1e-6, emu.longest_turn_ns() * 1e-6);
    for (const auto& h : hubs)
      for (const auto& c : h->stats())
        if (c.frames_dropped || c.echoes_dropped || c.malformed)
          std::fprintf(
              stderr,
              "torquelab-arm-emulator: bus %s client %llu: %llu frames dropped (its queue was full), %llu malformed\n",
              h->bus().c_str(), static_cast<unsigned long long>(c.id),
              static_cast<unsigned long long>(c.frames_dropped + c.echoes_dropped),
              static_cast<unsigned long long>(c.malformed));
    return ok ? 0 : 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "torquelab-arm-emulator: %s\n", e.what());
    return 1;
  }
}
