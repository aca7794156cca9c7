// The command lines of the three programs a person types (CLI11, defined once per program):
// `--help` works everywhere and exits 0, a bad flag is named with the expected form, the bash
// completion is generated from the same definitions and completes in a real bash.
#include <gtest/gtest.h>

#include <fstream>
#include <string>
#include <vector>

#include "support/processes.h"

namespace {
using torquelab::testing::run_command;

const std::string kBin = std::string(TORQUELAB_BINARY_DIR) + "/bin/";

// Every subcommand the docs name (docs/ and README list them); `torquelab --help` must list each.
const std::vector<std::string> kSubcommands = {
    "model",      "up",     "status", "list",         "load",           "switch", "reload",
    "param",      "goal",   "enable", "disable",      "estop",          "reset",  "summarize",
    "experiment", "export", "doctor", "check-plugin", "new-controller", "spy",    "completion"};

TEST(CliHelp, EverySubcommandAnswersHelpWithExit0AndItsOptions) {
  std::string top;
  ASSERT_EQ(run_command(kBin + "torquelab --help 2>&1", &top), 0) << top;
  for (const std::string& sub : kSubcommands) {
    EXPECT_NE(top.find("  " + sub + " "), std::string::npos) << sub << " missing from torquelab --help:\n" << top;
    std::string out;
    EXPECT_EQ(run_command(kBin + "torquelab " + sub + " --help 2>&1", &out), 0) << sub << ":\n" << out;
    EXPECT_NE(out.find("torquelab " + sub), std::string::npos) << out;
  }
  // The options first-hour.md and the experiment runner use are in the help of their command.
  std::string up, goal;
  run_command(kBin + "torquelab up --help 2>&1", &up);
  for (const char* flag : {"--backend", "--watchdog-ms", "--emulate", "--mode", "--can", "--no-rt"})
    EXPECT_NE(up.find(flag), std::string::npos) << flag << " not in:\n" << up;
  run_command(kBin + "torquelab goal --help 2>&1", &goal);
  for (const char* flag : {"--duration", "--quat", "--rpy", "--axes", "--prefix", "--lcm-url", "--timeout"})
    EXPECT_NE(goal.find(flag), std::string::npos) << flag << " not in:\n" << goal;
  for (const char* program : {"torquelab-hal", "torquelab-supervisor"}) {
    std::string out;
    EXPECT_EQ(run_command(kBin + program + " --help 2>&1", &out), 0) << out;
    EXPECT_NE(out.find("--robot"), std::string::npos) << out;
  }
}

TEST(CliHelp, ABadFlagOrMissingValueIsNamedWithTheExpectedForm) {
  std::string out;
  EXPECT_EQ(run_command(kBin + "torquelab switch joint_pd --blend 5 2>&1", &out), 2);
  EXPECT_NE(out.find("unknown option --blend"), std::string::npos) << out;
  EXPECT_NE(out.find("usage: torquelab switch NAME [--blend-ms MS]"), std::string::npos) << out;
  EXPECT_EQ(run_command(kBin + "torquelab goal joint 0,0 --duration 2>&1", &out), 2);
  EXPECT_NE(out.find("option --duration needs a value"), std::string::npos) << out;
  EXPECT_EQ(run_command(kBin + "torquelab goal joint 0.1,-0.2 --duration 1 --quat 1,0,0,0 2>&1", &out), 2);
  EXPECT_NE(out.find("--quat: not an option of goal joint"), std::string::npos) << out;
  EXPECT_EQ(run_command(kBin + "torquelab frobnicate 2>&1", &out), 2);
  EXPECT_NE(out.find("unknown command 'frobnicate'"), std::string::npos) << out;
  EXPECT_EQ(run_command(kBin + "torquelab-supervisor --robot x.yaml --frob 1 2>&1", &out), 2);
  EXPECT_NE(out.find("unknown option --frob"), std::string::npos) << out;
}

TEST(CliHelp, NegativeNumbersAreValuesNotOptions) {
  // `goal joint -0.5,...` and `--rpy -3.1,0,0`: a leading minus before a digit is a number. With no
  // stack on this port the request goes unanswered (exit 1), which means the line was parsed.
  std::string out;
  const std::string url = " --lcm-url 'udpm://239.255.76.67:7742?ttl=0' --timeout 0.2";
  EXPECT_EQ(run_command(kBin + "torquelab goal joint -0.5,0.25 --duration 1" + url + " 2>&1", &out), 1) << out;
  EXPECT_EQ(run_command(kBin + "torquelab goal pose 0.5,0,0.4 --rpy -3.1,0,0 --duration 1" + url + " 2>&1", &out), 1)
      << out;
}

TEST(CliHelp, BashCompletesSubcommandsAndTheirFlagsFromTheDefinitions) {
  const std::string dir = std::string(TORQUELAB_BINARY_DIR) + "/completions/";
  for (const char* program : {"torquelab", "torquelab-hal", "torquelab-supervisor"}) {
    std::string out;
    EXPECT_EQ(run_command("bash -n " + dir + program + " 2>&1", &out), 0) << program << ": " << out;
  }
  // Completion as bash runs it: COMP_WORDS and COMP_CWORD set, the function called.
  auto complete = [&](const std::string& file, const std::string& function, const std::string& words) {
    std::string out;
    run_command("bash -c 'source " + dir + file + "; COMP_WORDS=(" + words +
                    "); COMP_CWORD=$((${#COMP_WORDS[@]}-1)); " + function + "; printf \"%s\\n\" \"${COMPREPLY[@]}\"'",
                &out);
    return out;
  };
  EXPECT_NE(complete("torquelab", "_torquelab", "torquelab sw").find("switch"), std::string::npos);
  const std::string sw = complete("torquelab", "_torquelab", "torquelab switch --bl");
  EXPECT_NE(sw.find("--blend-ms"), std::string::npos) << sw;
  const std::string up = complete("torquelab", "_torquelab", "torquelab up --wat");
  EXPECT_NE(up.find("--watchdog-ms"), std::string::npos) << up;
  const std::string hal = complete("torquelab-hal", "_torquelab_hal", "torquelab-hal --can-");
  EXPECT_NE(hal.find("--can-hub"), std::string::npos) << hal;
  const std::string sup = complete("torquelab-supervisor", "_torquelab_supervisor", "torquelab-supervisor --rt");
  EXPECT_NE(sup.find("--rt-priority"), std::string::npos) << sup;
}

}  // namespace
