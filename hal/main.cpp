// torquelab-hal: the process that owns the robot (docs/architecture.md §2).
//   torquelab-hal --backend sim --robot robots/iiwa14/robot.yaml [--mode realtime|lockstep]
//                 [--rate HZ] [--prefix ARM] [--lcm-url URL] [--watchdog-ms MS]
//                 [--status-rate HZ] [--command-wait SHARE] [--no-rt]
//   torquelab-hal --backend can --robot robots/iiwa14/robot.yaml [--can CAN.yaml] [--can-hub] …
// Exit: 0 after SIGINT/SIGTERM (drives disabled), 2 bad usage / bad robot config /
// backend not available / another HAL heard on the prefix's channels, 1 runtime failure (e.g. LCM could not start).
#include <csignal>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <iostream>
#include <map>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>

#include "cli/cli11.h"
#include "hal/can/master/can_backend.h"
#include "hal/can/port/socketcan_port.h"
#include "hal/loop.h"
#include "lcmtypes/owner.h"
#include "robots/description/robot.h"

#ifdef TORQUELAB_HAL_HAVE_SIM
#include "sim/sim_backend.h"
#endif

namespace {

std::atomic<bool> g_stop{false};
extern "C" void on_signal(int) { g_stop.store(true); }

struct Usage : std::runtime_error {
  using std::runtime_error::runtime_error;
};

const char* kUsage =
    "usage: torquelab-hal --robot ROBOT.yaml [--backend sim|can] [--mode realtime|lockstep] [--rate HZ]\n"
    "                     [--prefix ARM] [--lcm-url URL] [--watchdog-ms MS] [--status-rate HZ] [--command-wait SHARE]\n"
    "                     [--plant realistic|ideal] [--seed N] [--no-rt]\n"
    "                     [--can CAN.yaml] [--can-hub [--hub-namespace NS]] [--bus-check-ms MS]   (--help: every\n"
    "                     option)\n";

/// The command line, defined once: the parse, --help and the bash completion.
std::unique_ptr<CLI::App> make_app(std::map<std::string, std::string>& v, bool& no_rt, bool& can_hub) {
  auto app = std::make_unique<CLI::App>(
      "torquelab-hal: the process that owns the robot: drives and F/T sensor behind "
      "LCM, every safety limit, the watchdog",
      "torquelab-hal");
  auto value = [&](const char* name, const char* type, const char* help) {
    app->add_option_function<std::string>(
           std::string("--") + name, [&v, name](const std::string& x) { v[name] = x; }, help)
        ->type_name(type);
  };
  value("robot", "ROBOT.yaml", "the robot (required)");
  value("backend", "sim|can", "sim (Simbody plant, default) or can (CANopen CiA 402 drives + ATI F/T)");
  value("mode", "realtime|lockstep",
        "realtime (clock-paced, default) or lockstep (one step per command; can: one SYNC per command, every "
        "answer awaited, bus time: for the emulator)");
  value("rate", "HZ", "cycle rate, Hz (default 1000, 1..10000)");
  value("prefix", "ARM",
        "channel prefix (default ARM): <P>_JOINT_STATE, <P>_FT, <P>_HAL_STATUS, <P>_JOINT_COMMAND, <P>_HAL_REQUEST");
  value("lcm-url", "URL", "LCM URL (default: $LCM_DEFAULT_URL or udpm://239.255.76.67:7667?ttl=0)");
  value("watchdog-ms", "MS", "no valid command for this long while enabled -> hold (default 20)");
  value("status-rate", "HZ", "<P>_HAL_STATUS rate, Hz (default 20, 10..50)");
  value("command-wait", "SHARE",
        "realtime, enabled: wait this share of the period for the command answering the state just published "
        "before writing, so it acts one cycle after its state as in lockstep (default 0.5, 0..0.9; 0: write at "
        "once, answers act two cycles after their state)");
  value("can", "CAN.yaml", "can: the bus and drive configuration (default: can.yaml next to ROBOT.yaml)");
  value("hub-namespace", "NS",
        "can, with --can-hub: the hub buses are NS.<name> (torquelab-arm-emulator --hub-namespace NS), so "
        "two emulated arms on one machine keep apart; torquelab up --emulate sets one per stack");
  value("bus-check-ms", "MS",
        "listen this long before starting for another HAL on the prefix's channels and refuse to start if one is "
        "heard (default 300; 0 = do not listen)");
  value("plant", "realistic|ideal",
        "sim: realistic simulates every effect the robot file's sim section configures (encoder counts, F/T "
        "noise, friction, the drive's rounding and delay, ...); ideal switches them all off, for closed-form "
        "checks (default: the robot file's sim.plant, realistic if absent)");
  value("seed", "N",
        "sim: the simulated sensor's noise seed (default: the robot file's sim.seed); the noise is on only where "
        "the robot file sets sim.ft_noise > 0");
  app->add_flag("--no-rt", no_rt, "do not try SCHED_FIFO / mlockall / timer slack");
  app->add_flag("--can-hub", can_hub,
                "can: every bus is a userspace hub bus of that name (torquelab-can-hub, torquelab-arm-emulator) "
                "instead of a SocketCAN interface");
  app->add_flag("--bash-completion")->description("print the bash completion script and exit")->group("");
  return app;
}

double number(const std::string& opt, const std::string& text, double lo, double hi) {
  char* end = nullptr;
  const double v = std::strtod(text.c_str(), &end);
  if (text.empty() || *end != '\0' || !std::isfinite(v)) throw Usage("--" + opt + ": '" + text + "' is not a number");
  if (v < lo || v > hi)
    throw Usage("--" + opt + ": " + text + " is out of range [" + std::to_string(lo) + ", " + std::to_string(hi) + "]");
  return v;
}

struct Cli {
  std::string backend = "sim", robot, mode = "realtime", prefix = "ARM", lcm_url, can_file, hub_namespace;
  bool can_hub = false;
  double rate = 1000, watchdog_ms = 20, status_rate = 20, bus_check_ms = 300, command_wait = 0.5;
  bool rt = true;
  long long seed = -1;  // < 0: the robot file's sim.seed
  std::string plant;    // "" : the robot file's sim.plant
};

Cli parse(int argc, char** argv) {
  Cli c;
  std::map<std::string, std::string> v;
  bool no_rt = false;
  std::unique_ptr<CLI::App> app = make_app(v, no_rt, c.can_hub);
  try {
    torquelab::cli11::parse(*app, std::vector<std::string>(argv + 1, argv + argc));
  } catch (const torquelab::cli11::HelpShown&) {
    std::exit(0);
  } catch (const std::invalid_argument& e) {
    throw Usage(e.what());
  }
  if (app->count("--bash-completion")) {
    std::cout << torquelab::cli11::bash_completion(*app, "torquelab-hal");
    std::exit(0);
  }
  c.rt = !no_rt;
  if (v.count("backend")) c.backend = v["backend"];
  if (c.backend != "sim" && c.backend != "can")
    throw Usage("--backend: '" + c.backend + "' is not a backend (expected sim or can)");
  if (!v.count("robot")) throw Usage("missing required option --robot ROBOT.yaml");
  c.robot = v["robot"];
  if (v.count("mode")) c.mode = v["mode"];
  if (c.mode != "realtime" && c.mode != "lockstep")
    throw Usage("--mode: '" + c.mode + "' is not a mode (expected realtime or lockstep)");
  if (v.count("rate")) c.rate = number("rate", v["rate"], 1, 10000);
  if (v.count("watchdog-ms")) c.watchdog_ms = number("watchdog-ms", v["watchdog-ms"], 1, 10000);
  if (v.count("status-rate")) c.status_rate = number("status-rate", v["status-rate"], 10, 50);
  if (v.count("command-wait")) c.command_wait = number("command-wait", v["command-wait"], 0, 0.9);
  if (v.count("bus-check-ms")) c.bus_check_ms = number("bus-check-ms", v["bus-check-ms"], 0, 10000);
  if (v.count("seed")) {
    const double s = number("seed", v["seed"], 0, 4294967295.0);
    if (s != std::floor(s)) throw Usage("--seed: '" + v["seed"] + "' is not a whole number");
    c.seed = static_cast<long long>(s);
  }
  if (v.count("plant")) {
    c.plant = v["plant"];
    if (c.plant != "realistic" && c.plant != "ideal")
      throw Usage("--plant: '" + c.plant + "' is not a plant (expected realistic or ideal)");
  }
  if (v.count("prefix")) c.prefix = v["prefix"];
  if (c.prefix.empty() || c.prefix.find_first_not_of(
                              "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789_") != std::string::npos)
    throw Usage("--prefix: '" + c.prefix + "' must be letters, digits or '_'");
  if (v.count("lcm-url")) c.lcm_url = v["lcm-url"];
  if (v.count("can")) c.can_file = v["can"];
  if (v.count("hub-namespace")) {
    c.hub_namespace = v["hub-namespace"];
    if (!c.can_hub) throw Usage("--hub-namespace: only with --can-hub (the emulated arm's hub buses)");
    if (c.hub_namespace.empty() || c.hub_namespace.size() > 40 ||
        c.hub_namespace.find_first_not_of("ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789_-") !=
            std::string::npos)
      throw Usage("--hub-namespace: '" + c.hub_namespace + "' must be 1-40 letters, digits, '_' or '-'");
  }
  if (c.backend != "can" && (v.count("can") || c.can_hub)) throw Usage("--can / --can-hub: only with --backend can");
  if (c.backend == "can" && !c.plant.empty())
    throw Usage("--plant: only with --backend sim (on the CAN backend the arm is what it is; an emulated one takes "
                "torquelab-arm-emulator --plant)");
  return c;
}

}  // namespace

int main(int argc, char** argv) {
  using namespace torquelab;
  Cli cli;
  RobotDescription robot;
  try {
    cli = parse(argc, argv);
    robot = load_robot(cli.robot);
    if (cli.seed >= 0) robot.config.sim.seed = static_cast<unsigned>(cli.seed);
    if (!cli.plant.empty()) robot.config.sim.ideal = cli.plant == "ideal";
    if (robot.config.has_ft_sensor() && !robot.config.ft_limits.enabled)
      std::cerr << "torquelab-hal: warning: " << cli.robot << " has an F/T sensor but no ft_limits: the HAL's "
                << "contact-force reflex is off\n";
  } catch (const Usage& e) {
    std::cerr << "torquelab-hal: " << e.what() << "\n" << kUsage;
    return 2;
  } catch (const RobotConfigError& e) {
    std::cerr << "torquelab-hal: --robot: " << e.what() << "\n";
    return 2;
  }

  // One HAL per arm on a prefix: before touching a drive (a CAN bring-up resets every node on
  // the bus), listen for another one.
  if (cli.bus_check_ms > 0) {
    try {
      const std::string heard = owner::listen_for_hal(cli.lcm_url, cli.prefix, cli.bus_check_ms * 1e-3);
      if (!heard.empty()) {
        std::cerr << "torquelab-hal: refusing to start: heard " << heard << ". One HAL owns an arm on a prefix: "
                  << "stop the other one, or start this one with another --prefix or another --lcm-url port\n";
        return 2;
      }
    } catch (const std::exception& e) {
      std::cerr << "torquelab-hal: " << e.what() << "\n";
      return 1;
    }
  }

  std::unique_ptr<hal::Backend> backend;
  double max_sample_age = 0;  // s, the HAL's stale-feedback limit (CAN only)
  can::master::CanBackend* can_backend = nullptr;
  if (cli.backend == "can") {
    namespace cm = can::master;
    const std::string file =
        !cli.can_file.empty() ? cli.can_file : (std::filesystem::path(cli.robot).parent_path() / "can.yaml").string();
    try {
      cm::CanBackendConfig cfg = cm::load_can_config(file);
      if (cfg.joints.size() != robot.config.joints.size())
        throw Usage("--can " + file + ": " + std::to_string(cfg.joints.size()) + " joints, robot '" +
                    robot.config.name + "' has " + std::to_string(robot.config.joints.size()));
      for (size_t i = 0; i < cfg.joints.size(); ++i)
        if (cfg.joints[i].name != robot.config.joints[i].name)
          throw Usage("--can " + file + ": joints[" + std::to_string(i) + "] is '" + cfg.joints[i].name +
                      "', robot.yaml has '" + robot.config.joints[i].name + "' there (same order expected)");
      if (std::abs(cfg.cycle_hz - cli.rate) > 1e-9)
        throw Usage("--rate " + std::to_string(cli.rate) + " Hz but " + file + " says cycle_hz " +
                    std::to_string(cfg.cycle_hz) + " (the SYNC rate): make them agree");
      if (cli.can_hub)
        for (auto& b : cfg.buses) b.kind = "hub", b.hub_namespace = cli.hub_namespace;
      // Lockstep (the emulated arm): one SYNC per accepted command, every answer awaited, bus time.
      // A real arm is paced by its SYNC, always real time: no lockstep on a SocketCAN bus, but for
      // a virtual one (vcan: torquelab-arm-emulator --socketcan on the same kernel), which has no
      // wire and no drive behind it.
      cfg.lockstep = cli.mode == "lockstep";
      for (const auto& b : cfg.buses) {
        if (!cfg.lockstep || b.kind == "hub") continue;
        std::string kind;
        try {
          kind = can::link_kind(b.name);
        } catch (const can::CanPortError& e) {
          kind = std::string("unknown: ") + e.what();
        }
        if (!can::is_virtual_can_kind(kind))
          throw Usage("--mode lockstep: bus '" + b.name + "' is a SocketCAN interface (link kind " +
                      (kind.empty() ? std::string("none") : kind) +
                      "); lockstep is for the emulated arm, on hub buses (--can-hub, torquelab-arm-emulator --mode "
                      "lockstep) or on virtual vcan interfaces (torquelab-arm-emulator --socketcan --mode lockstep): "
                      "a real arm runs in real time, paced by its SYNC");
      }
      // The HAL's own backstop on stale feedback: twice the drives' silence limit.
      max_sample_age = 2e-3 * static_cast<double>(cfg.tpdo_timeout_ms);
      auto can = std::make_unique<cm::CanBackend>(cfg);
      std::cerr << "torquelab-hal: CAN: " << cfg.buses.size() << " buses, " << cfg.joints.size() << " drives"
                << (cfg.ft ? " + F/T" : "") << " (" << file << (cli.can_hub ? ", hub buses" : "") << "): bringing up\n";
      can_backend = can.get();  // brought up right before the loop runs (below)
      backend = std::move(can);
    } catch (const Usage& e) {
      std::cerr << "torquelab-hal: " << e.what() << "\n";
      return 2;
    } catch (const cm::CanConfigError& e) {
      std::cerr << "torquelab-hal: " << e.what() << "\n";
      return 2;
    } catch (const std::exception& e) {
      std::cerr << "torquelab-hal: CAN backend: " << e.what() << "\n";
      return 1;
    }
  } else {
#ifdef TORQUELAB_HAL_HAVE_SIM
    try {
      sim::SimBackendOptions so;
      so.plant.dt = 1.0 / cli.rate;  // one plant step per HAL cycle
      backend = std::make_unique<sim::SimBackend>(robot, so);
    } catch (const std::exception& e) {
      std::cerr << "torquelab-hal: sim backend: " << e.what() << "\n";
      return 1;
    }
#else
    std::cerr << "torquelab-hal: sim backend not built in this version\n";
    return 2;
#endif
  }

  struct sigaction sa {};
  sa.sa_handler = on_signal;
  sigemptyset(&sa.sa_mask);
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);

  try {
    lcm::LCM lcm(cli.lcm_url);
    hal::LoopOptions opt;
    opt.prefix = cli.prefix;
    opt.mode = cli.mode == "lockstep" ? hal::TimingMode::Lockstep : hal::TimingMode::Realtime;
    opt.rate = cli.rate;
    opt.watchdog_timeout = cli.watchdog_ms * 1e-3;
    opt.status_rate = cli.status_rate;
    opt.command_wait = cli.command_wait;
    opt.realtime_setup = cli.rt && opt.mode == hal::TimingMode::Realtime;
    opt.max_sample_age = max_sample_age;
    hal::HalLoop loop(*backend, robot, lcm, opt);
    for (const auto& w : loop.realtime_warnings()) std::cerr << "torquelab-hal: warning: " << w << "\n";
    // The drives watch the master's heartbeat (30 ms by default): bring them up only once
    // everything else is ready, so the loop's first cycle follows the bring-up's last at once.
    if (can_backend) {
      try {
        can_backend->bring_up();
      } catch (const std::exception& e) {
        std::cerr << "torquelab-hal: CAN backend: " << e.what() << "\n";
        return 1;
      }
    }
    std::cerr << "torquelab-hal: robot '" << robot.config.name << "' (" << robot.config.num_joints()
              << " joints), backend " << backend->name()
              << (backend->name() == "sim" ? (robot.config.sim.ideal ? " (ideal plant)" : " (realistic plant)") : "")
              << ", joint velocity " << backend->velocity_source() << ", " << cli.mode << " " << cli.rate << " Hz, prefix "
              << cli.prefix << ", drives disabled; waiting for " << cli.prefix << "_HAL_REQUEST\n";
    loop.run(g_stop);
    const auto& t = loop.timing();
    std::cerr << "torquelab-hal: stopped after " << loop.steps() << " cycles; drives disabled";
    if (opt.mode == hal::TimingMode::Realtime)
      std::cerr << "; period p50 " << t.period_us.percentile(0.5) << " us, p99 " << t.period_us.percentile(0.99)
                << " us, max " << t.period_us.max() << " us, overruns " << t.overruns;
    std::cerr << "\n";
    if (opt.mode == hal::TimingMode::Realtime)
      std::fprintf(stderr,
                   "torquelab-hal: slowest parts of a cycle: read %.2f ms, publish %.2f ms, LCM drain %.2f ms, "
                   "command wait %.2f ms, write %.2f ms, status %.2f ms\n",
                   t.slowest_ns[0] * 1e-6, t.slowest_ns[1] * 1e-6, t.slowest_ns[2] * 1e-6, t.slowest_ns[5] * 1e-6,
                   t.slowest_ns[3] * 1e-6, t.slowest_ns[4] * 1e-6);
    if (opt.mode == hal::TimingMode::Realtime && t.answers_in_cycle + t.answers_late > 0)
      std::fprintf(stderr,
                   "torquelab-hal: commands answering their state before the write: %lld of %lld enabled cycles "
                   "(%.2f %%; the others acted a cycle later)\n",
                   static_cast<long long>(t.answers_in_cycle),
                   static_cast<long long>(t.answers_in_cycle + t.answers_late),
                   100.0 * static_cast<double>(t.answers_in_cycle) /
                       static_cast<double>(t.answers_in_cycle + t.answers_late));
    if (backend->name() == "can") {
      const hal::LinkStats l = backend->link_stats();
      const double all = static_cast<double>(l.on_time + l.late + l.missing);
      std::fprintf(stderr,
                   "torquelab-hal: CAN feedback: %lld drive-cycles on time, %lld late (%.3f %%), %lld missing "
                   "(%.3f %%), longest stale streak %d cycles, oldest sample %.0f us; SYNC period p50 %.0f us, "
                   "p99 %.0f us, max %.0f us\n",
                   static_cast<long long>(l.on_time), static_cast<long long>(l.late),
                   all > 0 ? 100.0 * l.late / all : 0.0, static_cast<long long>(l.missing),
                   all > 0 ? 100.0 * l.missing / all : 0.0, l.longest_streak, l.max_age_us, l.sync_p50_us,
                   l.sync_p99_us, l.sync_max_us);
    }
  } catch (const std::exception& e) {
    std::cerr << "torquelab-hal: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
