// torquelab: the one command-line tool a person types.
#include <cstdio>
#include <cstring>
#include <exception>
#include <string>

#include "torquelab/commands.h"

namespace {

struct Command {
  const char* name;
  int (*run)(const torquelab::cli::Args&);
  const char* help;
};

const Command kCommands[] = {
    {"model", torquelab::cli::cmd_model,
     "model --robot robots/iiwa14/robot.yaml --q q1,...,qn [--qd ...] [--tip FRAME] [--json]"},
    {"up", torquelab::cli::cmd_up,
     "up --backend sim|can [--robot robots/iiwa14/robot.yaml] [--mode realtime|lockstep] [--plugins DIR] [--no-rt]\n"
     "     [--can CAN.yaml] [--emulate]   (can: the robot's can.yaml; --emulate: on torquelab-arm-emulator) [COMMON]"},
    {"status", torquelab::cli::cmd_status, "status [--watch] [--json] [COMMON]"},
    {"list", torquelab::cli::cmd_list, "list [--json] [COMMON]"},
    {"load", torquelab::cli::cmd_load, "load PATH [COMMON]"},
    {"switch", torquelab::cli::cmd_switch, "switch NAME [--blend-ms N] [COMMON]"},
    {"reload", torquelab::cli::cmd_reload, "reload NAME [--blend-ms N] [COMMON]"},
    {"param", torquelab::cli::cmd_param, "param NAME KEY VALUE [COMMON]"},
    {"goal", torquelab::cli::cmd_goal,
     "goal joint|pose|wrench|posture VALUES --duration S [--quat w,x,y,z | --rpy r,p,y] [--axes z] [COMMON]"},
    {"enable", torquelab::cli::cmd_enable,
     "enable [COMMON]   (supervisor takes the HAL lease, enables, commands hold)"},
    {"disable", torquelab::cli::cmd_disable, "disable [COMMON]"},
    {"estop", torquelab::cli::cmd_estop, "estop [COMMON]   (straight to the HAL, then the supervisor)"},
    {"reset", torquelab::cli::cmd_reset, "reset [COMMON]"},
    {"summarize", torquelab::cli::cmd_summarize,
     "summarize LOG.lcmlog --robot ROBOT.yaml [--prefix ARM] [--plots DIR]   (phases, torque steps, contact force, "
     "plots)"},
    {"experiment", torquelab::cli::cmd_experiment,
     "experiment FILE.yaml [--backend sim|can] [--emulate] [--mode realtime|lockstep] [--watchdog-ms MS] [--check]\n"
     "     [--runs DIR] [--plots DIR] [--no-rt] [--lcm-url URL]   (stack up, record, run the steps, summarize;\n"
     "     lockstep: on the HAL's clock, one run per file)"},
    {"export", torquelab::cli::cmd_export,
     "export RUN.lcmlog --format csv|hdf5 [--out DIR]   (one table per channel, SI units, the run's metadata:\n"
     "     csv: DIR/RUN/<CHANNEL>.csv + metadata.json; hdf5: DIR/RUN.h5; DIR defaults to the recording's folder)"},
    {"doctor", torquelab::cli::cmd_doctor,
     "doctor [--can CAN.yaml] [--seconds S] [--lcm-url URL]   (is this PC ready for the arm: real-time\n"
     "     permissions, kernel, CPU governor, LCM route, CAN buses, 1 kHz wake-up lateness; exit 1 on a fail)"},
    {"check-plugin", torquelab::cli::cmd_check_plugin,
     "check-plugin LIB.so [--robot ROBOT.yaml] [--quiet]   (would the supervisor load it, and unload it on a reload:\n"
     "     ELF, no STB_GNU_UNIQUE symbol, ABI version, parameters, configure, one cycle at rest)"},
    {"new-controller", torquelab::cli::cmd_new_controller,
     "new-controller NAME [DIR]   (a controller project outside this tree: CMakeLists.txt against the\n"
     "     installed package, the plugin with its life cycle, a test; DIR defaults to ./NAME)"},
    {"spy", torquelab::cli::cmd_spy, "spy [--lcm-url URL]   (lcm-spy with the torquelab types on the class path)"},
};

void usage(FILE* out) {
  std::fprintf(out, "usage: torquelab <command> [options]\ncommands:\n");
  for (const auto& c : kCommands) std::fprintf(out, "  %s\n", c.help);
  std::fprintf(out, "COMMON: --prefix ARM --lcm-url URL --timeout S (reply wait, default 5)\n");
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2 || !std::strcmp(argv[1], "--help") || !std::strcmp(argv[1], "-h")) {
    usage(argc < 2 ? stderr : stdout);
    return argc < 2 ? 2 : 0;
  }
  const std::string name = argv[1];
  for (const auto& c : kCommands) {
    if (name != c.name) continue;
    try {
      return c.run(torquelab::cli::Args(argv + 2, argv + argc));
    } catch (const torquelab::cli::UsageError& e) {
      std::fprintf(stderr, "torquelab %s: %s\nusage: torquelab %s\n", c.name, e.message.c_str(), c.help);
      return 2;
    } catch (const std::exception& e) {
      std::fprintf(stderr, "torquelab %s: %s\n", c.name, e.what());
      return 2;
    }
  }
  std::fprintf(stderr, "torquelab: unknown command '%s'\n", name.c_str());
  usage(stderr);
  return 2;
}
