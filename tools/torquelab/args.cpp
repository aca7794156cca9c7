#include "torquelab/args.h"

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <sstream>

namespace torquelab::cli {

std::optional<std::string> Options::get(const std::string& name) const {
  auto it = values_.find(name);
  if (it == values_.end()) return std::nullopt;
  return it->second;
}

std::string Options::require(const std::string& name) const {
  auto v = get(name);
  if (!v) throw UsageError{"missing required option --" + name};
  return *v;
}

double parse_number(const std::string& text, const std::string& option) {
  const char* begin = text.c_str();
  char* end = nullptr;
  errno = 0;
  const double v = std::strtod(begin, &end);
  if (text.empty() || end != begin + text.size() || errno == ERANGE || !std::isfinite(v))
    throw UsageError{"--" + option + ": '" + text + "' is not a finite number"};
  return v;
}

std::vector<double> parse_numbers(const std::string& text, const std::string& option, int expected) {
  std::vector<double> out;
  std::stringstream ss(text);
  std::string item;
  while (std::getline(ss, item, ',')) {
    const auto b = item.find_first_not_of(" \t"), e = item.find_last_not_of(" \t");
    out.push_back(parse_number(b == std::string::npos ? "" : item.substr(b, e - b + 1), option));
  }
  if (!text.empty() && text.back() == ',') throw UsageError{"--" + option + ": trailing comma in '" + text + "'"};
  if (expected > 0 && static_cast<int>(out.size()) != expected)
    throw UsageError{"--" + option + ": got " + std::to_string(out.size()) + " values, expected " +
                     std::to_string(expected) + " (one per joint)"};
  return out;
}

}  // namespace torquelab::cli
