// An experiment file (`torquelab experiment FILE.yaml`; the format is in cmd_experiment.cpp's
// header comment): read and checked as a whole before anything starts. Every step becomes the
// CLI command it stands for, or the file is refused with a UsageError that names the file, the
// step number and what was expected. No process is started and nothing is sent here.
#pragma once

#include <string>
#include <vector>

#include "torquelab/commands.h"

namespace torquelab::cli {

/// One step, checked and turned into the CLI command it stands for.
struct Step {
  int number = 0;      // 1-based, as the user counts them
  std::string kind;    // say, wait, or a CLI command name
  Args args;           // the CLI command's arguments (without COMMON options)
  std::string text;    // say
  double seconds = 0;  // wait
  std::string shown() const {
    std::string s = kind;
    for (const auto& a : args) s += " " + a;
    return s;
  }
};

struct Experiment {
  std::string name, robot, backend, mode = "realtime";
  double watchdog_ms = 0;  // 0 = the HAL's default
  std::string plant;       // hal.plant: "realistic" | "ideal" | "" (the robot file's sim.plant)
  std::vector<Step> steps;
};

/// Reads and checks `file`. Throws UsageError naming the file, the step and the expectation.
Experiment load_experiment(const std::string& file);
/// The same for `yaml_text`, the contents of a file named `file` (the messages name it).
Experiment parse_experiment(const std::string& yaml_text, const std::string& file);

/// `--param CONTROLLER.NAME=V1,V2,...` (`list`: `torquelab sweep`'s) or CONTROLLER.NAME=VALUE
/// (`torquelab experiment`'s; a list is still parsed, the caller refuses it). Throws UsageError naming `option` and the text when it is not of that form or a value is
/// not a finite number.
struct ParamValues {
  std::string controller, name;
  std::vector<double> values;
  std::string key() const { return controller + "." + name; }
};
ParamValues parse_param_values(const std::string& text, const std::string& option, bool list);

/// Sets `controller.name = value` for the whole run: a param step before the first step (number 0),
/// and the value of every param step of the file for the same parameter replaced by it.
void set_param_for_run(Experiment& x, const std::string& controller, const std::string& name, double value);

/// `v` with 17 significant digits: the CLI parses it back to the same double.
std::string format_number(double v);

}  // namespace torquelab::cli
