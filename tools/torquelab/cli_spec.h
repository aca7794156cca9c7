// The one definition of every `torquelab` subcommand's command line: its arguments, options and
// flags with their help. From it come the parse (Options), `torquelab SUB --help`, the usage line
// printed with an error, `torquelab --help` and the bash completion (`torquelab completion bash`).
#pragma once

#include <CLI/CLI.hpp>
#include <string>
#include <vector>

namespace torquelab::cli {

struct OptionSpec {
  std::string name;   // without the leading "--"
  std::string value;  // the value's name in the help ("FILE", "sim|can"); "" = a flag
  std::string help;
  bool repeat = false;  // may be given more than once (Options::all)
};

struct CommandSpec {
  CommandSpec(std::string name_, std::string summary_, std::vector<OptionSpec> positionals_,
              std::vector<OptionSpec> options_, bool stack_ = false, std::string more_ = "")
      : name(std::move(name_)),
        summary(std::move(summary_)),
        positionals(std::move(positionals_)),
        options(std::move(options_)),
        stack(stack_),
        more(std::move(more_)) {}
  std::string name;
  std::string summary;                  // one line
  std::vector<OptionSpec> positionals;  // name (upper case) and help; value unused
  std::vector<OptionSpec> options;
  bool stack = false;  // takes the stack commands' common options (--prefix, --lcm-url, --timeout)
  std::string more;    // printed after the options in --help
};

/// Every subcommand, in the order `torquelab --help` lists them.
const std::vector<CommandSpec>& command_specs();
/// The definition of `name`; throws std::out_of_range for an unknown one.
const CommandSpec& command_spec(const std::string& name);
/// "torquelab switch NAME [--blend-ms MS] [--prefix ARM] …": the usage line printed with an error.
std::string usage_line(const CommandSpec& c);
/// The whole tool as one CLI11 app (help and completion; each subcommand is parsed on its own).
std::unique_ptr<CLI::App> make_app();

}  // namespace torquelab::cli
