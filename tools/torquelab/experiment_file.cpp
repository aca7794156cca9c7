#include "torquelab/experiment_file.h"

#include <charconv>

#include <yaml-cpp/yaml.h>

#include <cctype>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <sstream>

#include "robots/description/install_paths.h"

namespace torquelab::cli {
namespace {

[[noreturn]] void bad(const std::string& where, const std::string& what) { throw UsageError{where + ": " + what}; }

std::string scalar(const YAML::Node& n, const std::string& where) {
  if (!n || !n.IsScalar()) bad(where, "expected a single value");
  return n.Scalar();
}

double number(const YAML::Node& n, const std::string& where) {
  const std::string s = scalar(n, where);
  char* end = nullptr;
  const double v = std::strtod(s.c_str(), &end);
  if (s.empty() || *end || !std::isfinite(v)) bad(where, "'" + s + "' is not a finite number");
  return v;
}

std::string numbers(const YAML::Node& n, const std::string& where) {
  if (!n || !n.IsSequence() || n.size() == 0) bad(where, "expected a list of numbers, e.g. [0, 0.5, 1]");
  std::ostringstream out;
  out.precision(17);
  for (size_t i = 0; i < n.size(); ++i) out << (i ? "," : "") << number(n[i], where + "[" + std::to_string(i) + "]");
  return out.str();
}

}  // namespace

std::string format_number(double v) {
  // The shortest text that reads back as exactly v: 0.55, not 0.55000000000000004.
  char buf[32];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  return std::string(buf, r.ptr);
}

namespace {

/// A map key as text; a key that is not a plain scalar (null, a list, a map) is refused here,
/// naming `where`, rather than escaping as yaml-cpp's bad conversion.
std::string key_text(const YAML::Node& key, const std::string& where) {
  if (!key.IsScalar()) bad(where, "a key that is not a plain name (expected e.g. 'switch:' or 'duration:')");
  return key.Scalar();
}

void only_keys(const YAML::Node& m, const std::string& where, std::initializer_list<const char*> keys) {
  for (const auto& kv : m) {
    const std::string k = key_text(kv.first, where);
    bool known = false;
    std::string list;
    for (const char* key : keys) {
      known = known || k == key;
      list += std::string(list.empty() ? "" : ", ") + key;
    }
    if (!known) bad(where, "unknown key '" + k + "' (expected " + list + ")");
  }
}

Step parse_step(const YAML::Node& item, int number_1) {
  const std::string where = "step " + std::to_string(number_1);
  Step s;
  s.number = number_1;
  static const char* kSimple[] = {"enable", "disable", "status", "estop", "reset"};
  if (item.IsScalar()) {
    s.kind = item.Scalar();
    for (const char* k : kSimple)
      if (s.kind == k) return s;
    bad(where, "'" + s.kind +
                   "' is not a step (expected enable, disable, status, estop, reset, or a map such as "
                   "switch: NAME, goal: {...}, param: {...}, wait: S, say: TEXT, load: PATH, reload: NAME)");
  }
  if (!item.IsMap() || item.size() != 1) bad(where, "expected one command per step, e.g. '- switch: joint_pd'");
  const auto kv = *item.begin();
  s.kind = key_text(kv.first, where);
  const YAML::Node v = kv.second;
  const std::string at = where + " (" + s.kind + ")";
  if (s.kind == "say") {
    s.text = scalar(v, at);
  } else if (s.kind == "wait") {
    s.seconds = number(v, at);
    if (s.seconds < 0 || s.seconds > 3600) bad(at, "expected seconds in [0, 3600]");
  } else if (s.kind == "switch" || s.kind == "reload") {
    if (v.IsScalar()) {
      s.args = {v.Scalar()};
    } else if (v.IsMap()) {
      const char* name_key = s.kind == "switch" ? "to" : "name";
      only_keys(v, at, {name_key, "blend_ms"});
      s.args = {scalar(v[name_key], at + "." + name_key)};
      if (v["blend_ms"])
        s.args.insert(s.args.end(), {"--blend-ms", format_number(number(v["blend_ms"], at + ".blend_ms"))});
    } else {
      bad(at, "expected a controller name or a map");
    }
  } else if (s.kind == "load") {
    s.args = {scalar(v, at)};
  } else if (s.kind == "param") {
    if (!v.IsMap()) bad(at, "expected {controller: NAME, name: KEY, value: X}");
    only_keys(v, at, {"controller", "name", "value"});
    s.args = {scalar(v["controller"], at + ".controller"), scalar(v["name"], at + ".name"),
              format_number(number(v["value"], at + ".value"))};
  } else if (s.kind == "goal") {
    if (!v.IsMap()) bad(at, "expected {joint|pose|wrench|posture: [...], duration: S, ...}");
    only_keys(v, at, {"joint", "pose", "wrench", "posture", "duration", "quat", "rpy", "axes"});
    std::string goal_kind;
    for (const char* k : {"joint", "pose", "wrench", "posture"})
      if (v[k]) {
        if (!goal_kind.empty()) bad(at, std::string("both '") + goal_kind + "' and '" + k + "': one goal per step");
        goal_kind = k;
      }
    if (goal_kind.empty()) bad(at, "no goal: expected one of joint, pose, wrench, posture");
    s.args = {goal_kind, numbers(v[goal_kind], at + "." + goal_kind), "--duration",
              format_number(number(v["duration"], at + ".duration"))};
    if (v["quat"]) s.args.insert(s.args.end(), {"--quat", numbers(v["quat"], at + ".quat")});
    if (v["rpy"]) s.args.insert(s.args.end(), {"--rpy", numbers(v["rpy"], at + ".rpy")});
    if (v["axes"]) s.args.insert(s.args.end(), {"--axes", scalar(v["axes"], at + ".axes")});
  } else {
    bad(where, "'" + s.kind +
                   "' is not a step (expected say, wait, switch, param, goal, load, reload, enable, "
                   "disable, status, estop, reset)");
  }
  return s;
}

Experiment from_yaml(const YAML::Node& root, const std::string& file) {
  if (!root.IsMap()) throw UsageError{file + ": expected a map with name, robot, backend, steps"};
  only_keys(root, file, {"name", "robot", "backend", "hal", "steps"});
  Experiment x;
  x.name = scalar(root["name"], file + ": name");
  for (char c : x.name)
    if (!std::isalnum(static_cast<unsigned char>(c)) && c != '-' && c != '_')
      bad(file + ": name", "'" + x.name + "' may hold letters, digits, - and _ only (it names the recording)");
  x.robot = scalar(root["robot"], file + ": robot");
  x.backend = scalar(root["backend"], file + ": backend");
  if (x.backend != "sim" && x.backend != "can") bad(file + ": backend", "'" + x.backend + "' (expected sim or can)");
  if (const YAML::Node h = root["hal"]) {
    if (!h.IsMap()) bad(file + ": hal", "expected {mode: realtime|lockstep, watchdog_ms: N, plant: realistic|ideal}");
    only_keys(h, file + ": hal", {"mode", "watchdog_ms", "plant"});
    if (h["plant"]) {
      x.plant = scalar(h["plant"], file + ": hal.plant");
      if (x.plant != "realistic" && x.plant != "ideal")
        bad(file + ": hal.plant", "'" + x.plant + "' (expected realistic or ideal)");
    }
    if (h["mode"]) x.mode = scalar(h["mode"], file + ": hal.mode");
    if (x.mode != "realtime" && x.mode != "lockstep")
      bad(file + ": hal.mode", "'" + x.mode + "' (expected realtime or lockstep)");
    if (h["watchdog_ms"]) {
      x.watchdog_ms = number(h["watchdog_ms"], file + ": hal.watchdog_ms");
      if (x.watchdog_ms < 1 || x.watchdog_ms > 1000) bad(file + ": hal.watchdog_ms", "expected 1..1000 ms");
    }
  }
  const YAML::Node steps = root["steps"];
  if (!steps || !steps.IsSequence() || steps.size() == 0) bad(file + ": steps", "expected a non-empty list of steps");
  for (size_t i = 0; i < steps.size(); ++i) x.steps.push_back(parse_step(steps[i], static_cast<int>(i) + 1));
  return x;
}

}  // namespace

Experiment parse_experiment(const std::string& yaml_text, const std::string& file) {
  YAML::Node root;
  try {
    root = YAML::Load(yaml_text);
  } catch (const YAML::Exception& e) {
    throw UsageError{file + ": not a readable YAML file: " + e.what()};
  }
  return from_yaml(root, file);
}

ParamValues parse_param_values(const std::string& text, const std::string& option, bool as_list) {
  const auto eq = text.find('=');
  const auto dot = text.find('.');
  if (eq == std::string::npos || dot == std::string::npos || dot > eq || dot == 0 || dot + 1 == eq ||
      eq + 1 == text.size())
    throw UsageError{"--" + option + ": '" + text + "' (expected " +
                     (as_list ? "CONTROLLER.NAME=V1,V2,..., e.g. computed_torque.k_pos=100,200"
                              : "CONTROLLER.NAME=VALUE, e.g. computed_torque.k_pos=200") +
                     ")"};
  ParamValues p;
  p.controller = text.substr(0, dot);
  p.name = text.substr(dot + 1, eq - dot - 1);
  const std::string list = text.substr(eq + 1);
  std::stringstream ss(list);
  std::string item;
  while (std::getline(ss, item, ',')) {
    const auto b = item.find_first_not_of(" \t"), e = item.find_last_not_of(" \t");
    const std::string v = b == std::string::npos ? "" : item.substr(b, e - b + 1);
    char* end = nullptr;
    const double d = std::strtod(v.c_str(), &end);
    if (v.empty() || *end || !std::isfinite(d))
      throw UsageError{"--" + option + " " + p.key() + ": '" + v + "' is not a finite number (in '" + list + "')"};
    p.values.push_back(d);
  }
  if (list.back() == ',') throw UsageError{"--" + option + " " + p.key() + ": trailing comma in '" + list + "'"};
  return p;
}

void set_param_for_run(Experiment& x, const std::string& controller, const std::string& name, double value) {
  const std::string v = format_number(value);
  for (Step& s : x.steps)
    if (s.kind == "param" && s.args.size() == 3 && s.args[0] == controller && s.args[1] == name) s.args[2] = v;
  Step first;
  first.number = 0;
  first.kind = "param";
  first.args = {controller, name, v};
  // After the --param steps already put first: they run in the order given.
  auto at = x.steps.begin();
  while (at != x.steps.end() && at->number == 0) ++at;
  x.steps.insert(at, first);
}

Experiment load_experiment(const std::string& given) {
  // experiments/demo.yaml also from outside the tree: the installed share/torquelab, the source tree.
  const std::string file = install::data_file(given).string();
  std::ifstream in(file);
  if (!in) throw UsageError{given + ": cannot open the experiment file" + install::searched(given)};
  std::ostringstream text;
  text << in.rdbuf();
  return parse_experiment(text.str(), file);
}

}  // namespace torquelab::cli
