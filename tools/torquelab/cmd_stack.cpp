// Stack commands of the CLI: status, list, load, switch, reload, param, goal, enable,
// disable, estop, reset. Each request waits for its reply in <P>_SUPERVISOR_STATUS (or
// <P>_HAL_STATUS) and exits 1 with the message when refused or unanswered.
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <map>
#include <mutex>
#include <nlohmann/json.hpp>
#include <random>
#include <set>
#include <sstream>
#include <thread>

#include "controllers/build_flavour.h"
#include "lcmtypes/channels.h"
#include "torquelab/names.h"
#include "torquelab/client.h"
#include "torquelab/in_process.h"
#include "torquelab/commands.h"

namespace torquelab::cli {
namespace {
using Clock = std::chrono::steady_clock;

int64_t wall_us() {
  return std::chrono::duration_cast<std::chrono::microseconds>(std::chrono::system_clock::now().time_since_epoch())
      .count();
}

void require_positional(const Options& opt, size_t n, const char* what) {
  if (opt.positional().size() != n) throw UsageError{std::string("expected ") + what};
}

double blend_seconds(const Options& opt) {
  const auto ms = opt.get("blend-ms");
  if (!ms) return -1;  // supervisor default
  const double v = parse_number(*ms, "blend-ms");
  if (v < 0) throw UsageError{"--blend-ms: expected a number >= 0"};
  return v * 1e-3;
}

nlohmann::json to_json(const supervisor_status_t& s, const std::optional<hal_status_t>& hal) {
  nlohmann::json j;
  j["robot"] = s.robot;
  j["active"] = s.active;
  j["blending_to"] = s.blending_to;
  j["blend_progress"] = s.blend_progress;
  j["commanding"] = s.commanding;
  j["lease"] = s.lease;
  j["state_stale"] = s.state_stale;
  j["fallback_reason"] = s.fallback_reason;
  j["cycles"] = s.cycles;
  j["overruns"] = s.overruns;
  j["fallbacks"] = s.fallbacks;
  j["rate_limited_cycles"] = s.rate_limited_cycles;
  j["commands_published"] = s.commands_published;
  j["malformed_messages"] = s.malformed_messages;
  j["last_error"] = s.last_error;
  j["host"] = s.host;
  j["pid"] = s.pid;
  j["other_owner"] = s.other_owner;
  j["compute_us"] = {{"p50", s.compute_p50_us}, {"p99", s.compute_p99_us}, {"max", s.compute_max_us}};
  j["latency_us"] = {{"p50", s.latency_p50_us}, {"p99", s.latency_p99_us}, {"max", s.latency_max_us}};
  j["max_torque_step"] = s.max_torque_step;
  j["last_request"] = {{"id", s.request_id}, {"ok", s.request_ok}, {"message", s.request_message}};
  nlohmann::json plugins = nlohmann::json::array();
  for (const auto& p : s.plugins) {
    nlohmann::json params = nlohmann::json::array();
    for (const auto& q : p.params)
      params.push_back({{"name", q.name},
                        {"value", q.value},
                        {"default", q.default_value},
                        {"min", q.min_value},
                        {"max", q.max_value},
                        {"unit", q.unit},
                        {"description", q.description}});
    plugins.push_back({{"name", p.name},
                       {"version", p.version},
                       {"generation", p.load_generation},
                       {"path", p.path},
                       {"needs", p.needs},
                       {"unavailable", p.unavailable},
                       {"params", params}});
  }
  j["plugins"] = plugins;
  if (hal)
    j["hal"] = {
        {"state", hal_state_name(hal->state)},
        {"state_reason", hal->state_reason},
        {"backend", hal->backend},
        {"lease", hal->lease},
        {"lease_holder", hal->lease_holder},
        {"cycles", hal->cycles},
        {"commands_accepted", hal->commands_accepted},
        {"watchdog_trips", hal->watchdog_trips},
        {"overruns", hal->overruns},
        {"limit_trips", hal->limit_trips},
        {"contact_trips", hal->contact_trips},
        {"stale_feedback_trips", hal->stale_feedback_trips},
        {"malformed_messages", hal->malformed_messages},
        {"period_us", {{"p50", hal->period_p50_us}, {"p99", hal->period_p99_us}, {"max", hal->period_max_us}}},
        {"host", hal->host},
        {"pid", hal->pid},
        {"other_owner", hal->other_owner},
        {"cmd_latency_us",
         {{"p50", hal->cmd_latency_p50_us}, {"p99", hal->cmd_latency_p99_us}, {"max", hal->cmd_latency_max_us}}}};
  return j;
}

void print_status(const supervisor_status_t& s, const std::optional<hal_status_t>& hal) {
  std::printf("supervisor  robot %s  active %s", s.robot.c_str(), s.active.c_str());
  if (!s.blending_to.empty()) std::printf(" -> %s (%.0f %%)", s.blending_to.c_str(), 100 * s.blend_progress);
  std::printf("  %s", s.commanding ? "commanding" : "not commanding");
  if (s.lease) std::printf(" (lease %lld)", static_cast<long long>(s.lease));
  std::printf("%s\n", s.state_stale ? "  STATE STALE" : "");
  if (!s.fallback_reason.empty()) std::printf("  fallback: %s\n", s.fallback_reason.c_str());
  std::printf("  cycles %lld  overruns %lld  fallbacks %lld  rate-limited %lld  commands %lld\n",
              static_cast<long long>(s.cycles), static_cast<long long>(s.overruns), static_cast<long long>(s.fallbacks),
              static_cast<long long>(s.rate_limited_cycles), static_cast<long long>(s.commands_published));
  if (s.malformed_messages)
    std::printf("  malformed input %lld, newest: %s\n", static_cast<long long>(s.malformed_messages),
                s.last_error.c_str());
  std::printf(
      "  compute p50/p99/max %.1f/%.1f/%.1f us  state->command p50/p99/max %.1f/%.1f/%.1f us\n"
      "  largest torque step in the last status period %.3f N·m (a run's whole figure: torquelab summarize)\n",
      s.compute_p50_us, s.compute_p99_us, s.compute_max_us, s.latency_p50_us, s.latency_p99_us, s.latency_max_us,
      s.max_torque_step);
  if (s.request_id)
    std::printf("  last request %lld %s: %s\n", static_cast<long long>(s.request_id), s.request_ok ? "ok" : "refused",
                s.request_message.c_str());
  if (hal)
    std::printf("hal         %s %s%s%s  lease holder '%s'  accepted %lld  watchdog trips %lld\n", hal->backend.c_str(),
                hal_state_name(hal->state), hal->state_reason.empty() ? "" : " (",
                hal->state_reason.empty() ? "" : (hal->state_reason + ")").c_str(), hal->lease_holder.c_str(),
                static_cast<long long>(hal->commands_accepted), static_cast<long long>(hal->watchdog_trips));
  std::printf("controllers:");
  for (const auto& p : s.plugins) std::printf(" %s%s", p.name.c_str(), p.name == s.active ? "*" : "");
  std::printf("\n");
}

std::mutex g_reply_mutex;
std::string g_last_reply;
void note_reply(const std::string& text) {
  std::lock_guard<std::mutex> lock(g_reply_mutex);
  g_last_reply = text;
}

supervisor_request_t make_request(int8_t kind) {
  supervisor_request_t r{};
  r.kind = kind;
  r.blend_time = -1;
  return r;
}

}  // namespace

// ---------------------------------------------------------------------------------------

hal_request_t run_to_request(int64_t steps, int64_t n) {
  hal_request_t r{};
  r.utime = wall_us();
  r.request_id = n ^ (static_cast<int64_t>(::getpid()) << 32);
  r.kind = hal_request_t::RUN_TO;
  r.requester = "experiment:" + std::to_string(::getpid());
  r.steps = steps;
  return r;
}

std::string last_reply() {
  std::lock_guard<std::mutex> lock(g_reply_mutex);
  return g_last_reply;
}

Client::Client(const Options& opt)
    : prefix_(opt.get("prefix").value_or("ARM")),
      // A sanitizer build's supervisor starts and answers several times slower (loading four
      // instrumented plugins beside other instrumented stacks took over 5 s in CI's TSan stage).
      timeout_(opt.get("timeout") ? parse_number(*opt.get("timeout"), "timeout") : 5.0 * kBuildSlowdown),
      own_(in_process() ? nullptr : std::make_unique<lcm::LCM>(opt.get("lcm-url").value_or(""))),
      lcm_(own_ ? own_.get() : &in_process()->bus()) {
  if (!lcm_->good())
    throw std::runtime_error("cannot initialise LCM at '" + opt.get("lcm-url").value_or("default") + "'");
  subs_.push_back(lcm_->subscribe(channels::supervisor_status(prefix_), &Client::on_status, this));
  subs_.push_back(lcm_->subscribe(channels::hal_status(prefix_), &Client::on_hal, this));
}

Client::~Client() {
  if (!own_)  // the shared instance outlives this client: its handlers must go with it
    for (lcm::Subscription* s : subs_) lcm_->unsubscribe(s);
}

void Client::on_status(const lcm::ReceiveBuffer*, const std::string&, const supervisor_status_t* m) {
  status_ = *m;
  ++status_count_;
}
void Client::on_hal(const lcm::ReceiveBuffer*, const std::string&, const hal_status_t* m) { hal_ = *m; }

int64_t Client::new_id() {
  static std::mt19937_64 rng(std::random_device{}() ^ static_cast<uint64_t>(::getpid()));
  return static_cast<int64_t>(rng() >> 2) | 1;
}

std::optional<supervisor_status_t> Client::next_status(double timeout_s) {
  const int64_t seen = status_count_;
  const auto t0 = Clock::now();
  while (status_count_ == seen && std::chrono::duration<double>(Clock::now() - t0).count() < timeout_s)
    wait_bus(*lcm_, 20);
  if (status_count_ == seen) return std::nullopt;
  return status_;
}

int Client::wait_reply(int64_t id, const char* what) {
  const auto t0 = Clock::now();
  while (std::chrono::duration<double>(Clock::now() - t0).count() < timeout_) {
    wait_bus(*lcm_, 20);
    if (status_ && status_->request_id == id) {
      std::printf("%s\n", status_->request_message.c_str());
      note_reply(status_->request_message);
      if (!status_->request_ok) std::fprintf(stderr, "torquelab: %s refused\n", what);
      return status_->request_ok ? 0 : 1;
    }
  }
  std::fprintf(
      stderr,
      "torquelab: no reply from torquelab-supervisor on %s within %.1f s (is it running, same --prefix/--lcm-url?)\n",
      channels::supervisor_status(prefix_).c_str(), timeout_);
  note_reply("no reply from torquelab-supervisor within " + std::to_string(timeout_).substr(0, 4) + " s");
  return 1;
}

void Client::send(supervisor_request_t r) {
  r.utime = wall_us();
  if (!r.request_id) r.request_id = new_id();
  lcm_->publish(channels::supervisor_request(prefix_), &r);
}

int Client::request(supervisor_request_t r) {
  r.request_id = new_id();
  send(r);
  return wait_reply(r.request_id, "request");
}

int Client::wait_blend(const std::string& controller, double blend_s) {
  const double limit = std::max(blend_s, 0.0) + timeout_;
  const auto t0 = Clock::now();
  while (std::chrono::duration<double>(Clock::now() - t0).count() < limit) {
    const auto s = next_status(0.5);
    if (!s) continue;
    if (s->blending_to.empty() && s->active == controller) return 0;
    if (s->blending_to.empty() && s->active != controller) {
      std::fprintf(stderr, "torquelab: the switch to %s ended in %s%s%s\n", controller.c_str(), s->active.c_str(),
                   s->fallback_reason.empty() ? "" : ": ", s->fallback_reason.c_str());
      return 1;
    }
  }
  std::fprintf(stderr, "torquelab: the blend into %s did not end within %.1f s (torquelab status shows where it is)\n",
               controller.c_str(), limit);
  return 1;
}

int Client::request(setpoint_t sp) {
  sp.utime = wall_us();
  sp.request_id = new_id();
  sp.num_values = static_cast<int32_t>(sp.values.size());
  lcm_->publish(channels::setpoint(prefix_), &sp);
  return wait_reply(sp.request_id, "goal");
}

int Client::hal_request(int8_t kind) {
  hal_request_t r{};
  r.utime = wall_us();
  r.request_id = new_id();
  r.kind = kind;
  r.requester = "cli:" + std::to_string(::getpid());
  lcm_->publish(channels::hal_request(prefix_), &r);
  const auto t0 = Clock::now();
  while (std::chrono::duration<double>(Clock::now() - t0).count() < timeout_) {
    wait_bus(*lcm_, 20);
    if (hal_ && hal_->request_id == r.request_id) {
      std::printf("HAL: %s\n", hal_->request_message.c_str());
      note_reply("HAL: " + hal_->request_message);
      return hal_->request_ok ? 0 : 1;
    }
  }
  std::fprintf(stderr, "torquelab: no reply from torquelab-hal on %s within %.1f s\n",
               channels::hal_status(prefix_).c_str(), timeout_);
  return 1;
}

// ---------------------------------------------------------------------------------------

int cmd_status(const Args& args) {
  const Options opt("status", args);
  require_positional(opt, 0, "no arguments");
  Client c(opt);
  do {
    auto s = c.next_status(opt.flag("watch") ? 1e9 : 2.0);
    if (!s) {
      std::fprintf(stderr, "torquelab: no status from torquelab-supervisor on %s within 2 s\n",
                   channels::supervisor_status(c.prefix()).c_str());
      return 1;
    }
    if (!c.hal_status()) c.next_status(0.2);  // give the HAL's status a moment too
    if (opt.flag("json"))
      std::printf("%s\n", to_json(*s, c.hal_status()).dump(opt.flag("watch") ? -1 : 2).c_str());
    else
      print_status(*s, c.hal_status());
    std::fflush(stdout);
  } while (opt.flag("watch"));
  return 0;
}

int cmd_list(const Args& args) {
  const Options opt("list", args);
  Client c(opt);
  auto s = c.next_status(2.0);
  if (!s) {
    std::fprintf(stderr, "torquelab: no status from torquelab-supervisor within 2 s\n");
    return 1;
  }
  if (opt.flag("json")) {
    std::printf("%s\n", to_json(*s, std::nullopt)["plugins"].dump(2).c_str());
    return 0;
  }
  for (const auto& p : s->plugins) {
    std::printf("%s%s %s (generation %d) %s%s%s\n", p.name.c_str(), p.name == s->active ? " [active]" : "",
                p.version.c_str(), p.load_generation, p.path.c_str(), p.needs.empty() ? "" : "  needs ",
                p.needs.c_str());
    if (!p.unavailable.empty()) std::printf("    UNAVAILABLE on this robot: %s\n", p.unavailable.c_str());
    for (const auto& q : p.params)
      std::printf("    %-20s %-10g [%g, %g] %s  default %g  %s\n", q.name.c_str(), q.value, q.min_value, q.max_value,
                  q.unit.c_str(), q.default_value, q.description.c_str());
  }
  return 0;
}

int cmd_load(const Args& args) {
  const Options opt("load", args);
  require_positional(opt, 1, "one library path: torquelab load PATH");
  auto r = make_request(supervisor_request_t::LOAD);
  r.path = std::filesystem::absolute(opt.positional()[0]).string();
  return Client(opt).request(r);
}

/// switch and reload: the request, then (unless --no-wait) the wait for the blend to end, so the
/// next command typed finds the controller in charge.
int switch_request(const Options& opt, int8_t kind) {
  auto r = make_request(kind);
  r.controller = opt.positional()[0];
  r.blend_time = blend_seconds(opt);
  Client c(opt);
  const int rc = c.request(r);
  if (rc != 0 || opt.flag("no-wait")) return rc;
  // Only a blend in progress is waited for: a reload of a controller not in charge loads its new
  // code and switches nothing; a switch with no blend has taken over already.
  const auto& s = c.last_status();
  if (!s || s->blending_to != r.controller) return 0;
  return c.wait_blend(r.controller, r.blend_time < 0 ? 0.2 : r.blend_time);
}

int cmd_switch(const Args& args) {
  const Options opt("switch", args);
  require_positional(opt, 1, "a controller name: torquelab switch NAME");
  return switch_request(opt, supervisor_request_t::SWITCH);
}

int cmd_reload(const Args& args) {
  const Options opt("reload", args);
  require_positional(opt, 1, "a controller name: torquelab reload NAME");
  return switch_request(opt, supervisor_request_t::RELOAD);
}

int cmd_param(const Args& args) {
  const Options opt("param", args);
  require_positional(opt, 3, "torquelab param NAME KEY VALUE");
  auto r = make_request(supervisor_request_t::SET_PARAM);
  r.controller = opt.positional()[0];
  r.param_name = opt.positional()[1];
  r.param_value = parse_number(opt.positional()[2], "VALUE");
  return Client(opt).request(r);
}

// goal KIND ...: one entry per set-point kind. Each parses its own positional arguments and
// options into a setpoint_t; `goal pose|wrench|posture` are added here as further entries.
struct GoalKind {
  const char* usage;
  std::set<std::string> options;
  void (*parse)(const Options& opt, setpoint_t& sp);
};

void parse_joint_goal(const Options& opt, setpoint_t& sp) {
  require_positional(opt, 2, "torquelab goal joint q1,...,qn --duration S");
  sp.kind = setpoint_t::JOINT;
  sp.values = parse_numbers(opt.positional()[1], "q");
}

// goal pose x,y,z (--quat w,x,y,z | --rpy r,p,y): tip position (m) and orientation, base frame.
// On a robot whose task is position axes only (robot.yaml task_axes, e.g. x, y of planar2):
// goal pose x,y — the values of the declared axes, no orientation (the supervisor checks the count).
void parse_pose_goal(const Options& opt, setpoint_t& sp) {
  require_positional(opt, 2, "torquelab goal pose x,y,z (--quat w,x,y,z | --rpy roll,pitch,yaw) --duration S");
  const auto quat = opt.get("quat"), rpy = opt.get("rpy");
  if (!quat && !rpy) {  // a position-only task space
    sp.kind = setpoint_t::POSE;
    sp.values = parse_numbers(opt.positional()[1], "position");
    return;
  }
  sp.values = parse_numbers(opt.positional()[1], "position", 3);
  if (quat && rpy) throw UsageError{"give the orientation as exactly one of --quat w,x,y,z or --rpy r,p,y"};
  const auto o = quat ? parse_numbers(*quat, "quat", 4) : parse_numbers(*rpy, "rpy", 3);
  sp.kind = quat ? setpoint_t::POSE : setpoint_t::POSE_RPY;
  sp.values.insert(sp.values.end(), o.begin(), o.end());
}

// goal wrench fx,fy,fz,tx,ty,tz --axes z[,x,...]: the wrench the tool applies to the
// environment (N, N·m, base axes at the tip) on the selected force axes.
void parse_wrench_goal(const Options& opt, setpoint_t& sp) {
  require_positional(opt, 2, "torquelab goal wrench fx,fy,fz,tx,ty,tz --axes z[,rx,...] --duration S");
  sp.kind = setpoint_t::WRENCH;
  sp.values = parse_numbers(opt.positional()[1], "wrench", 6);
  static const char* names[] = {"x", "y", "z", "rx", "ry", "rz"};
  std::stringstream ss(opt.require("axes"));
  std::string axis;
  while (std::getline(ss, axis, ',')) {
    int bit = -1;
    for (int i = 0; i < 6; ++i)
      if (axis == names[i]) bit = i;
    if (bit < 0) throw UsageError{"--axes: '" + axis + "' is not a task axis (x, y, z, rx, ry, rz)"};
    sp.force_mask = static_cast<int8_t>(sp.force_mask | (1 << bit));
  }
}

void parse_posture_goal(const Options& opt, setpoint_t& sp) {
  require_positional(opt, 2, "torquelab goal posture q1,...,qn --duration S");
  sp.kind = setpoint_t::POSTURE;
  sp.values = parse_numbers(opt.positional()[1], "q");
}

const std::map<std::string, GoalKind>& goal_kinds() {
  static const std::map<std::string, GoalKind> kinds = {
      {"joint", {"goal joint q1,...,qn --duration S   (rad; quintic profile over S seconds)", {}, parse_joint_goal}},
      {"pose",
       {"goal pose x,y,z (--quat w,x,y,z | --rpy r,p,y) --duration S   (m, base frame; RPY at pitch ±90° refused;\n"
        "   a position-only task space, e.g. planar2's x, y: goal pose x,y --duration S)",
        {"quat", "rpy"},
        parse_pose_goal}},
      {"wrench",
       {"goal wrench fx,fy,fz,tx,ty,tz --axes z --duration S   (N, N·m the tool applies; base axes at the tip)",
        {"axes"},
        parse_wrench_goal}},
      {"posture", {"goal posture q1,...,qn --duration S   (rad; null-space posture)", {}, parse_posture_goal}},
  };
  return kinds;
}

int cmd_goal(const Args& args) {
  const Options opt("goal", args);
  if (opt.positional().empty() || !goal_kinds().count(opt.positional()[0])) {
    std::string known;
    for (const auto& [k, v] : goal_kinds()) known += (known.empty() ? "" : ", ") + k;
    throw UsageError{"goal kind expected first (" + known + ")"};
  }
  const std::string& name = opt.positional()[0];
  const GoalKind& kind = goal_kinds().at(name);
  for (const char* o : {"quat", "rpy", "axes"})
    if (opt.get(o) && !kind.options.count(o))
      throw UsageError{std::string("--") + o + ": not an option of goal " + name + " (" + kind.usage + ")"};
  setpoint_t sp{};
  sp.duration = parse_number(opt.require("duration"), "duration");
  if (sp.duration < 0) throw UsageError{"--duration: expected seconds >= 0"};
  kind.parse(opt, sp);
  return Client(opt).request(sp);
}

int simple_request(const char* command, const Args& args, int8_t kind) {
  const Options opt(command, args);
  require_positional(opt, 0, "no arguments");
  return Client(opt).request(make_request(kind));
}

int cmd_enable(const Args& args) { return simple_request("enable", args, supervisor_request_t::ENABLE); }
int cmd_disable(const Args& args) { return simple_request("disable", args, supervisor_request_t::DISABLE); }
int cmd_reset(const Args& args) { return simple_request("reset", args, supervisor_request_t::RESET); }

int cmd_estop(const Args& args) {
  // Straight to the HAL (works even when the supervisor is gone), then tell the supervisor.
  const Options opt("estop", args);
  require_positional(opt, 0, "no arguments");
  Client c(opt);
  const int rc = c.hal_request(hal_request_t::ESTOP);
  c.send(make_request(supervisor_request_t::ESTOP));
  return rc;
}

}  // namespace torquelab::cli
