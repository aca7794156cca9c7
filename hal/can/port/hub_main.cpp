// torquelab-can-hub --bus <name>: the userspace CAN hub (hub.h) as a process, for machines
// without kernel CAN. Runs until SIGINT or SIGTERM, then prints per-client counters and exits 0.
#include <signal.h>

#include <cstdio>
#include <cstring>
#include <exception>
#include <string>

#include "hal/can/port/hub.h"
#include "hal/can/port/hub_protocol.h"

namespace {

int usage(const char* argv0) {
  std::fprintf(stderr,
               "usage: %s --bus <name>\n"
               "  Serve CAN bus <name> on the abstract AF_UNIX SEQPACKET address @torquelab-<name>;\n"
               "  clients are torquelab::can::HubPort. SIGINT/SIGTERM stop it.\n",
               argv0);
  return 2;
}

}  // namespace

int main(int argc, char** argv) {
  std::string bus;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    if (arg == "--bus" && i + 1 < argc) {
      bus = argv[++i];
    } else if (arg == "-h" || arg == "--help") {
      usage(argv[0]);
      return 0;
    } else {
      std::fprintf(stderr, "torquelab-can-hub: unknown argument '%s'\n", arg.c_str());
      return usage(argv[0]);
    }
  }
  if (bus.empty()) return usage(argv[0]);

  // Block the stop signals before the hub thread exists, so only sigwait below receives them.
  sigset_t stop_signals;
  sigemptyset(&stop_signals);
  sigaddset(&stop_signals, SIGINT);
  sigaddset(&stop_signals, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &stop_signals, nullptr);

  try {
    torquelab::can::Hub hub(bus);
    hub.start();
    std::printf("torquelab-can-hub: serving bus %s at %s\n", bus.c_str(),
                torquelab::can::hub_protocol::printable_address(bus).c_str());
    std::fflush(stdout);
    int signal_number = 0;
    sigwait(&stop_signals, &signal_number);
    hub.stop();
    std::printf("torquelab-can-hub: %s, stopping\n", strsignal(signal_number));
    for (const auto& s : hub.stats())
      std::printf("  client %llu: sent %llu, delivered %llu, dropped %llu, echoes dropped %llu, malformed %llu\n",
                  static_cast<unsigned long long>(s.id), static_cast<unsigned long long>(s.frames_received),
                  static_cast<unsigned long long>(s.frames_delivered),
                  static_cast<unsigned long long>(s.frames_dropped), static_cast<unsigned long long>(s.echoes_dropped),
                  static_cast<unsigned long long>(s.malformed));
  } catch (const std::exception& e) {
    std::fprintf(stderr, "torquelab-can-hub: %s\n", e.what());
    return 1;
  }
  return 0;
}
