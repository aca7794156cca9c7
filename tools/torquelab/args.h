// Small strict command-line parsing shared by the torquelab subcommands.
#pragma once

#include <map>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "torquelab/commands.h"

namespace torquelab::cli {

/// Options of the form `--name value` and flags `--name`. Unknown options are usage errors.
class Options {
 public:
  Options(const Args& args, const std::set<std::string>& with_value, const std::set<std::string>& flags);
  std::optional<std::string> get(const std::string& name) const;
  std::string require(const std::string& name) const;
  bool flag(const std::string& name) const { return flags_.count(name) > 0; }
  const std::vector<std::string>& positional() const { return positional_; }

 private:
  std::map<std::string, std::string> values_;
  std::set<std::string> flags_;
  std::vector<std::string> positional_;
};

/// "1.0,2,-3e-1" → {1, 2, -0.3}. Every entry must be a finite number; with `expected` > 0 the
/// count must match. Throws UsageError naming `option`.
std::vector<double> parse_numbers(const std::string& text, const std::string& option, int expected = 0);
double parse_number(const std::string& text, const std::string& option);

}  // namespace torquelab::cli
