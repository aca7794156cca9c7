// torquelab-drive-emulator --bus NAME --nodes 1,2,3 [--ati BASE] [options]: CiA 402 drive
// nodes on 1-DOF joints and, optionally, an ATI Net CAN OEM board, on a bus of the userspace
// CAN hub (torquelab-can-hub --bus NAME) or, with --socketcan IFACE, on a kernel CAN
// interface. Runs until SIGINT or SIGTERM, prints its counters and exits 0.
#include <signal.h>

#include <atomic>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <memory>
#include <string>
#include <vector>

#include "sim/can/ati_node.h"
#include "sim/can/bus_emulator.h"
#include "sim/can/drive_node.h"
#include "hal/can/port/hub_port.h"
#include "hal/can/port/socketcan_port.h"

namespace {

std::atomic<bool> g_stop{false};
static_assert(std::atomic<bool>::is_always_lock_free);

void on_signal(int) { g_stop.store(true); }

int usage(const char* argv0) {
  std::fprintf(stderr,
               "usage: %s (--bus NAME | --socketcan IFACE) --nodes N[,N...] [--ati BASE]\n"
               "          [--inertia KGM2] [--damping NMS] [--rated-torque MNM] [--gear N]\n"
               "  Emulates CiA 402 drives (CST) with node-ids N on 1-DOF joints (default inertia\n"
               "  0.01 kg m^2, damping 0), and with --ati an ATI Net CAN OEM board at base id BASE\n"
               "  (e.g. 0x68 -> IDs 0x680-0x68F). SIGINT/SIGTERM stop it.\n",
               argv0);
  return 2;
}

bool parse_number(const std::string& s, long& out) {
  char* end = nullptr;
  out = std::strtol(s.c_str(), &end, 0);
  return !s.empty() && end && *end == '\0';
}

bool parse_double(const std::string& s, double& out) {
  char* end = nullptr;
  out = std::strtod(s.c_str(), &end);
  return !s.empty() && end && *end == '\0';
}

}  // namespace

int main(int argc, char** argv) {
  using namespace torquelab::can;
  std::string bus, iface;
  std::vector<int> nodes;
  long ati_base = -1;
  double inertia = 0.01, damping = 0.0, rated = 640.0, gear = 1.0;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    const bool has_value = i + 1 < argc;
    auto bad = [&](const char* what) {
      std::fprintf(stderr, "torquelab-drive-emulator: %s: '%s'\n", what, has_value ? argv[i + 1] : "");
      return usage(argv[0]);
    };
    if (arg == "-h" || arg == "--help") {
      usage(argv[0]);
      return 0;
    }
    if (!has_value) {
      std::fprintf(stderr, "torquelab-drive-emulator: unknown argument or missing value '%s'\n", arg.c_str());
      return usage(argv[0]);
    }
    const std::string value = argv[++i];
    --i;
    if (arg == "--bus")
      bus = value;
    else if (arg == "--socketcan")
      iface = value;
    else if (arg == "--nodes") {
      size_t start = 0;
      while (start <= value.size()) {
        const size_t comma = value.find(',', start);
        const std::string item = value.substr(start, comma == std::string::npos ? std::string::npos : comma - start);
        long n = 0;
        if (!parse_number(item, n) || n < 1 || n > 127) return bad("node-ids must be 1..127");
        nodes.push_back(static_cast<int>(n));
        if (comma == std::string::npos) break;
        start = comma + 1;
      }
    } else if (arg == "--ati") {
      if (!parse_number(value, ati_base) || ati_base < 0 || ati_base > 0x7F) return bad("ATI base id must be 0..0x7F");
    } else if (arg == "--inertia") {
      if (!parse_double(value, inertia) || !(inertia > 0)) return bad("inertia must be > 0");
    } else if (arg == "--damping") {
      if (!parse_double(value, damping) || !(damping >= 0)) return bad("damping must be >= 0");
    } else if (arg == "--rated-torque") {
      if (!parse_double(value, rated) || !(rated >= 1) || rated > 4e9) return bad("rated torque must be >= 1 mNm");
    } else if (arg == "--gear") {
      if (!parse_double(value, gear) || !(gear >= 1) || gear != static_cast<double>(static_cast<long>(gear)))
        return bad("gear ratio must be a whole number >= 1");
    } else {
      std::fprintf(stderr, "torquelab-drive-emulator: unknown argument '%s'\n", arg.c_str());
      return usage(argv[0]);
    }
    ++i;
  }
  if (bus.empty() == iface.empty() || (nodes.empty() && ati_base < 0)) return usage(argv[0]);

  struct sigaction sa {};
  sa.sa_handler = on_signal;
  sigemptyset(&sa.sa_mask);
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);

  try {
    std::unique_ptr<CanPort> port;
    if (!bus.empty())
      port = std::make_unique<HubPort>(bus);
    else
      port = std::make_unique<SocketCanPort>(iface);
    emulator::BusEmulator emu(*port);
    std::vector<std::unique_ptr<emulator::Integrator1Dof>> joints;
    std::vector<std::unique_ptr<emulator::DriveNode>> drives;
    for (int n : nodes) {
      emulator::DriveConfig c;
      c.node = n;
      c.rated_torque_mNm = static_cast<uint32_t>(rated);
      c.gear_motor_revs = static_cast<uint32_t>(gear);
      joints.push_back(std::make_unique<emulator::Integrator1Dof>(inertia, damping));
      drives.push_back(std::make_unique<emulator::DriveNode>(c, *joints.back(), emu.sink()));
      emu.attach(*drives.back());
    }
    std::unique_ptr<emulator::AtiNode> ati;
    if (ati_base >= 0) {
      emulator::AtiConfig c;
      c.base = static_cast<uint8_t>(ati_base);
      ati = std::make_unique<emulator::AtiNode>(c, emu.sink());
      emu.attach(*ati);
    }
    std::printf("torquelab-drive-emulator: %s %s, %zu drive node(s)", bus.empty() ? "interface" : "bus",
                bus.empty() ? iface.c_str() : bus.c_str(), nodes.size());
    if (ati) std::printf(", ATI board at base 0x%02lX", ati_base);
    std::printf("\n");
    std::fflush(stdout);
    const bool ok = emu.run(g_stop);
    const auto& s = emu.stats();
    std::printf("torquelab-drive-emulator: %s; received %llu, sent %llu, tx dropped %llu, tx errors %llu\n",
                ok ? "stopped" : emu.last_error().c_str(), static_cast<unsigned long long>(s.received),
                static_cast<unsigned long long>(s.sent), static_cast<unsigned long long>(s.tx_dropped),
                static_cast<unsigned long long>(s.tx_errors));
    return ok ? 0 : 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "torquelab-drive-emulator: %s\n", e.what());
    return 1;
  }
}
