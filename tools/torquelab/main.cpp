// torquelab: the one command-line tool a person types. Every subcommand's command line is defined
// once, in cli_spec.cpp: the parse, --help, the usage line of an error and the bash completion.
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <exception>
#include <map>
#include <string>
#include <vector>

#include "cli/cli11.h"
#include "torquelab/args.h"
#include "torquelab/cli_spec.h"
#include "torquelab/commands.h"

namespace {
using namespace torquelab::cli;

int cmd_completion(const Args& args) {
  const Options opt("completion", args);
  if (opt.positional().size() != 1 || opt.positional()[0] != "bash")
    throw UsageError{"completion: expected the shell, bash (the only one written)"};
  std::fputs(torquelab::cli11::bash_completion(*make_app(), "torquelab").c_str(), stdout);
  return 0;
}

/// `torquelab view …` is torquelab-viewer: its own command line (tools/viewer) takes the arguments.
int cmd_view(const Args& args) {
  const std::string viewer = find_program("torquelab-viewer").string();
  std::vector<std::string> argv = {viewer};
  argv.insert(argv.end(), args.begin(), args.end());
  std::vector<char*> c;
  for (auto& a : argv) c.push_back(a.data());
  c.push_back(nullptr);
  ::execv(viewer.c_str(), c.data());
  std::fprintf(stderr, "torquelab view: cannot run %s: %s\n", viewer.c_str(), std::strerror(errno));
  return 1;
}

const std::map<std::string, int (*)(const Args&)>& runners() {
  static const std::map<std::string, int (*)(const Args&)> m = {
      {"model", cmd_model},
      {"up", cmd_up},
      {"status", cmd_status},
      {"list", cmd_list},
      {"load", cmd_load},
      {"switch", cmd_switch},
      {"reload", cmd_reload},
      {"param", cmd_param},
      {"goal", cmd_goal},
      {"enable", cmd_enable},
      {"disable", cmd_disable},
      {"estop", cmd_estop},
      {"reset", cmd_reset},
      {"summarize", cmd_summarize},
      {"experiment", cmd_experiment},
      {"sweep", cmd_sweep},
      {"export", cmd_export},
      {"doctor", cmd_doctor},
      {"check-plugin", cmd_check_plugin},
      {"new-controller", cmd_new_controller},
      {"spy", cmd_spy},
      {"view", cmd_view},
      {"completion", cmd_completion},
  };
  return m;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2 || !std::strcmp(argv[1], "--help") || !std::strcmp(argv[1], "-h")) {
    std::fputs(make_app()->help().c_str(), argc < 2 ? stderr : stdout);
    return argc < 2 ? 2 : 0;
  }
  const std::string name = argv[1];
  const auto run = runners().find(name);
  if (run == runners().end()) {
    std::fprintf(stderr, "torquelab: unknown command '%s'\n%s", name.c_str(), make_app()->help().c_str());
    return 2;
  }
  try {
    return run->second(Args(argv + 2, argv + argc));
  } catch (const torquelab::cli11::HelpShown&) {
    return 0;
  } catch (const UsageError& e) {
    std::fprintf(stderr, "torquelab %s: %s\nusage: %s\n(torquelab %s --help: every option)\n", name.c_str(),
                 e.message.c_str(), usage_line(command_spec(name)).c_str(), name.c_str());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "torquelab %s: %s\n", name.c_str(), e.what());
    return 2;
  }
}
