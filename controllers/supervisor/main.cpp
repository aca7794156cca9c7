// torquelab-supervisor --robot robots/iiwa14/robot.yaml [--plugins DIR]... [--prefix ARM]
//                      [--lcm-url URL] [--blend-ms N] [--deadline-us N] [--max-overruns N]
//                      [--stale-ms N] [--request-timeout-ms N] [--rt-priority N | --no-rt]
// Loads every plugin library (*.so) in the plugin directories (default: the shipped plugins,
// PREFIX/lib/torquelab/plugins when installed, else the build's plugins/),
// then runs the control cycle on <P>_JOINT_STATE until SIGINT/SIGTERM.
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <memory>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "cli/cli11.h"
#include "controllers/supervisor/lcm_node.h"
#include "lcmtypes/owner.h"
#include "robots/description/install_paths.h"

namespace {
std::atomic<bool> g_stop{false};
void on_signal(int) { g_stop.store(true); }

int usage(const char* msg) {
  std::fprintf(
      stderr,
      "torquelab-supervisor: %s\nusage: torquelab-supervisor --robot robots/iiwa14/robot.yaml "
      "[--plugins DIR]... [--prefix ARM] [--lcm-url URL] [--blend-ms N] [--deadline-us N] "
      "[--max-overruns N] [--stale-ms N] [--request-timeout-ms N] [--rt-priority N | --no-rt] [--bus-check-ms MS]   "
      "(--help: every "
      "option)\n",
      msg);
  return 2;
}

/// The command line, defined once: the parse, --help and the bash completion. Values as text
/// into `v` (--plugins may repeat: into `plugins`).
std::unique_ptr<CLI::App> make_app(std::map<std::string, std::string>& v, std::vector<std::string>& plugins) {
  auto app = std::make_unique<CLI::App>(
      "torquelab-supervisor: loads controller plugins, runs one control cycle per joint state, hot-swaps them "
      "without a torque step, falls back to hold",
      "torquelab-supervisor");
  auto value = [&](const char* name, const char* type, const char* help) {
    app->add_option_function<std::string>(
           std::string("--") + name, [&v, name](const std::string& x) { v[name] = x; }, help)
        ->type_name(type);
  };
  value("robot", "ROBOT.yaml", "the robot (required)");
  app->add_option("--plugins", plugins,
                  "a plugin folder: every *.so in it is loaded (repeatable; default: the shipped plugins)")
      ->type_name("DIR");
  value("prefix", "ARM", "channel prefix (default ARM)");
  value("lcm-url", "URL", "LCM URL (default: $LCM_DEFAULT_URL or udpm://239.255.76.67:7667?ttl=0)");
  value("blend-ms", "N", "default cross-fade time of a switch, ms");
  value("deadline-us", "N", "a cycle's CPU time above this is an overrun, us");
  value("max-overruns", "N", "this many overruns in a row -> hold");
  value("stale-ms", "N", "no joint state for this long -> stale: stop commanding, hold");
  value("velocity-estimate", "SOURCE",
        "the controllers' joint velocity: auto (the model-based observer when the HAL's is a difference of "
        "encoder counts, i.e. its backend is can; else the HAL's), hal, or observer (default: robot.yaml "
        "velocity_estimate.source, else auto; docs/velocity.md)");
  value("velocity-observer-hz", "HZ",
        "the observer's bandwidth, 0 < HZ < half the cycle rate (default: robot.yaml "
        "velocity_estimate.observer_hz, else 20)");
  value("request-timeout-ms", "N",
        "how long a request waits for the control cycle that applies it before it is refused, ms (default "
        "1000; a slow machine, e.g. a VM under plain emulation, may need more)");
  value("rt-priority", "N",
        "SCHED_FIFO priority of the control thread and its LCM receive thread, 1-79 (the HAL runs at 80); "
        "default: ordinary scheduling. Refused without the privilege: a warning, then ordinary scheduling");
  app->add_flag("--no-rt")->description("ordinary scheduling (the default)");
  value("bus-check-ms", "MS",
        "listen this long before starting for another supervisor on the prefix and refuse to start if one is "
        "heard (default 300; 0 = do not listen)");
  app->add_flag("--bash-completion")->description("print the bash completion script and exit")->group("");
  return app;
}

double number(const std::string& opt, const std::string& text) {
  char* end = nullptr;
  const double v = std::strtod(text.c_str(), &end);
  if (text.empty() || *end || !(v >= 0))
    throw std::invalid_argument("--" + opt + ": '" + text + "' is not a number >= 0");
  return v;
}
}  // namespace

int main(int argc, char** argv) {
  namespace fs = std::filesystem;
  using namespace torquelab;
  std::string robot_file;
  std::vector<fs::path> plugin_dirs;
  supervisor::Options opt;
  std::optional<VelocityEstimate::Source> source;  // --velocity-estimate, else robot.yaml's
  std::optional<double> observer_hz;
  supervisor::NodeOptions node_opt;
  double bus_check_ms = 300;
  node_opt.rt_priority = 0;  // measured: SCHED_FIFO raised the latency on this 2-vCPU VM (bench/README)
  try {
    std::map<std::string, std::string> v;
    std::vector<std::string> plugins;
    std::unique_ptr<CLI::App> app = make_app(v, plugins);
    try {
      torquelab::cli11::parse(*app, std::vector<std::string>(argv + 1, argv + argc));
    } catch (const torquelab::cli11::HelpShown&) {
      return 0;
    }
    if (app->count("--bash-completion")) {
      std::fputs(torquelab::cli11::bash_completion(*app, "torquelab-supervisor").c_str(), stdout);
      return 0;
    }
    if (const char* env = std::getenv("TORQUELAB_VELOCITY_OBSERVER_DELAY"); env && *env)  // diagnostics
      opt.velocity_observer_delay = static_cast<int>(number("($TORQUELAB_VELOCITY_OBSERVER_DELAY)", env));
    if (const char* env = std::getenv("TORQUELAB_VELOCITY_OBSERVER_VISCOUS"); env && *env)
      opt.velocity_observer_viscous = number("($TORQUELAB_VELOCITY_OBSERVER_VISCOUS)", env);
    if (const char* env = std::getenv("TORQUELAB_VELOCITY_OBSERVER_CONTACT"); env && *env)
      opt.velocity_observer_contact = number("($TORQUELAB_VELOCITY_OBSERVER_CONTACT)", env) != 0;
    for (const auto& [name, text] : v) {
      if (name == "robot")
        robot_file = text;
      else if (name == "prefix")
        node_opt.prefix = text;
      else if (name == "lcm-url")
        node_opt.lcm_url = text;
      else if (name == "blend-ms")
        opt.default_blend_time = number(name, text) * 1e-3;
      else if (name == "deadline-us")
        opt.deadline = number(name, text) * 1e-6;
      else if (name == "max-overruns")
        opt.max_overruns = static_cast<int>(number(name, text));
      else if (name == "velocity-observer-hz")
        observer_hz = number(name, text);
      else if (name == "velocity-estimate") {
        if (text == "auto")
          source = VelocityEstimate::Source::kAuto;
        else if (text == "hal")
          source = VelocityEstimate::Source::kHal;
        else if (text == "observer")
          source = VelocityEstimate::Source::kObserver;
        else
          throw std::invalid_argument("--velocity-estimate " + text + ": expected auto, hal or observer");
      } else if (name == "request-timeout-ms") {
        const double ms = number(name, text);
        if (!(ms >= 1 && ms <= 600000))
          throw std::invalid_argument("--request-timeout-ms: '" + text + "': expected 1 to 600000 (ms)");
        opt.request_timeout = ms * 1e-3;
      } else if (name == "stale-ms")
        node_opt.stale_timeout = number(name, text) * 1e-3;
      else if (name == "bus-check-ms")
        bus_check_ms = number(name, text);
      else if (name == "rt-priority") {
        const double p = number(name, text);
        if (p < 1 || p > 79 || p != static_cast<int>(p))
          throw std::invalid_argument("--rt-priority: '" + text + "' is not an integer in 1..79 (the HAL runs at 80)");
        node_opt.rt_priority = static_cast<int>(p);
      }
    }
    if (app->count("--no-rt")) node_opt.rt_priority = 0;
    for (const std::string& p : plugins) plugin_dirs.push_back(p);
  } catch (const std::exception& e) {
    return usage(e.what());
  }
  if (robot_file.empty()) return usage("missing --robot");
  if (plugin_dirs.empty()) plugin_dirs.push_back(torquelab::install::plugin_dir());

  try {
    if (bus_check_ms > 0) {  // one supervisor per prefix
      const std::string heard = owner::listen_for_supervisor(node_opt.lcm_url, node_opt.prefix, bus_check_ms * 1e-3);
      if (!heard.empty()) {
        std::fprintf(stderr,
                     "torquelab-supervisor: refusing to start: heard %s. One supervisor commands an arm on "
                     "a prefix: stop the other one, or start this one with another --prefix or another --lcm-url "
                     "port\n",
                     heard.c_str());
        return 2;
      }
    }
    const RobotDescription robot = load_robot(robot_file);
    if (robot.config.has_ft_sensor() && !robot.config.ft_limits.enabled)
      std::fprintf(stderr,
                   "torquelab-supervisor: warning: %s has an F/T sensor but no ft_limits: the contact-force "
                   "reflex is off\n",
                   robot_file.c_str());
    opt = supervisor::with_robot_velocity_estimate(opt, robot);
    if (source) opt.velocity_source = *source;
    if (observer_hz) opt.velocity_observer_hz = *observer_hz;
    supervisor::Supervisor core(robot, opt);
    for (const fs::path& dir : plugin_dirs) {
      std::error_code ec;
      if (!fs::is_directory(dir, ec)) {
        std::fprintf(stderr, "torquelab-supervisor: plugin directory '%s' does not exist\n", dir.c_str());
        continue;
      }
      for (const fs::path& f : plugin_libraries(dir)) {
        const supervisor::Reply r = core.load(f);
        std::fprintf(stderr, "torquelab-supervisor: %s\n", r.message.c_str());
      }
    }
    std::signal(SIGINT, on_signal);
    std::signal(SIGTERM, on_signal);
    std::fprintf(stderr, "torquelab-supervisor: robot %s, %d joints, prefix %s, active hold\n",
                 robot.config.name.c_str(), robot.config.num_joints(), node_opt.prefix.c_str());
    supervisor::Node node(core, node_opt);
    node.run(g_stop);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "torquelab-supervisor: %s\n", e.what());
    return 1;
  }
  return 0;
}
