// Subcommands of the `torquelab` CLI. Each returns the process exit code:
// 0 ok, 1 refused/failed at run time, 2 bad usage or bad input.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

namespace torquelab::cli {

using Args = std::vector<std::string>;

int cmd_model(const Args& args);
int cmd_up(const Args& args);
int cmd_status(const Args& args);
int cmd_list(const Args& args);
int cmd_load(const Args& args);
int cmd_switch(const Args& args);
int cmd_reload(const Args& args);
int cmd_param(const Args& args);
int cmd_goal(const Args& args);
int cmd_enable(const Args& args);
int cmd_disable(const Args& args);
int cmd_estop(const Args& args);
int cmd_reset(const Args& args);
int cmd_summarize(const Args& args);
int cmd_spy(const Args& args);
int cmd_experiment(const Args& args);
int cmd_sweep(const Args& args);
int cmd_export(const Args& args);
int cmd_doctor(const Args& args);
int cmd_check_plugin(const Args& args);
int cmd_new_controller(const Args& args);

/// A torquelab program beside this one (build/bin or PREFIX/bin), else on PATH; throws
/// std::runtime_error naming it when there is none.
std::filesystem::path find_program(const std::string& name);

/// Bad command-line input: message names the option and what was expected (exit code 2).
struct UsageError {
  std::string message;
};

}  // namespace torquelab::cli
