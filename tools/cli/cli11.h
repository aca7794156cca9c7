// Command lines of torquelab's programs (torquelab, torquelab-hal, torquelab-supervisor) with
// CLI11: one definition per program gives the parse, `--help` and the bash completion. Values are
// taken as text; each program checks and converts them itself, so its messages name the value
// and the range it expected.
#pragma once

#include <CLI/CLI.hpp>
#include <string>
#include <vector>

namespace torquelab::cli11 {

/// `--help` was asked for: its text has been printed; exit 0.
struct HelpShown {};

/// Parses `args` (the arguments after the program or subcommand name) with `app`. On `--help`
/// prints the help to stdout and throws HelpShown. On an error throws std::invalid_argument with
/// a message that names the bad argument: "unknown option --x", "option --x needs a value",
/// "unexpected argument 'y'".
void parse(CLI::App& app, std::vector<std::string> args);

/// The bash completion script for `program` from `app`'s definitions: its subcommands, and each
/// one's options (and, for an option taking a file, file names).
std::string bash_completion(const CLI::App& app, const std::string& program);

}  // namespace torquelab::cli11
