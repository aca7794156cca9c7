// Small strict command-line parsing shared by the torquelab subcommands.
#pragma once

#include <map>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "torquelab/commands.h"

namespace torquelab::cli {

/// A subcommand's parsed command line: options `--name value`, flags `--name`, positionals.
/// Filled by parse_options (cli_spec.h) from the subcommand's one definition.
class Options {
 public:
  /// `command`'s arguments parsed against its definition (cli_spec.cpp). Throws UsageError naming
  /// the bad argument, cli11::HelpShown after printing `--help`.
  Options(const std::string& command, const Args& args);
  Options() = default;
  void set(const std::string& name, const std::string& value) { values_[name] = value; }
  void set_flag(const std::string& name) { flags_.insert(name); }
  void add_positional(const std::string& value) { positional_.push_back(value); }
  /// A repeatable option (OptionSpec::repeat): every value given, in order.
  void add_value(const std::string& name, const std::string& value) { lists_[name].push_back(value); }

  std::optional<std::string> get(const std::string& name) const;
  std::string require(const std::string& name) const;
  bool flag(const std::string& name) const { return flags_.count(name) > 0; }
  const std::vector<std::string>& positional() const { return positional_; }
  /// Every value of a repeatable option, in the order given (empty when absent).
  std::vector<std::string> all(const std::string& name) const {
    auto it = lists_.find(name);
    return it == lists_.end() ? std::vector<std::string>{} : it->second;
  }

 private:
  std::map<std::string, std::string> values_;
  std::set<std::string> flags_;
  std::vector<std::string> positional_;
  std::map<std::string, std::vector<std::string>> lists_;
};

/// "1.0,2,-3e-1" → {1, 2, -0.3}. Every entry must be a finite number; with `expected` > 0 the
/// count must match. Throws UsageError naming `option`.
std::vector<double> parse_numbers(const std::string& text, const std::string& option, int expected = 0);
double parse_number(const std::string& text, const std::string& option);

}  // namespace torquelab::cli
