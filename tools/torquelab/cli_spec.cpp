#include "torquelab/cli_spec.h"

#include <stdexcept>

#include "cli/cli11.h"
#include "torquelab/args.h"

namespace torquelab::cli {
namespace {

const std::vector<OptionSpec> kStack = {
    {"prefix", "ARM", "channel prefix of the arm (default ARM)"},
    {"lcm-url", "URL", "LCM URL (default: $LCM_DEFAULT_URL, else udpm://239.255.76.67:7667?ttl=0)"},
    {"timeout", "S", "seconds to wait for the stack's answer (default 5; 25 in a sanitizer build)"},
};

const OptionSpec kBackend{"backend", "sim|can", "sim: the Simbody arm; can: CANopen drives over SocketCAN"};
const OptionSpec kMode{"mode", "realtime|lockstep",
                       "realtime (clock-paced, default) or lockstep (the plant steps once per command: sim, or "
                       "the CAN emulator)"};
const OptionSpec kEmulate{"emulate", "", "can: start torquelab-arm-emulator on userspace hub buses (no arm needed)"};
const OptionSpec kPlant{"plant", "realistic|ideal",
                        "the simulated arm (sim, or can with --emulate): realistic simulates the sensor, drive and "
                        "friction effects of the robot file's sim section, ideal none (default: the robot file's "
                        "sim.plant; experiment: the file's hal.plant)"};
const OptionSpec kNoRt{"no-rt", "", "do not ask for SCHED_FIFO / mlockall"};
const OptionSpec kPlugins{"plugins", "DIR", "the supervisor's plugin folder (default: the shipped plugins)"};
const OptionSpec kWatchdog{"watchdog-ms", "MS", "the HAL's watchdog: no command for this long while enabled -> hold"};
const OptionSpec kLcmUrl{"lcm-url", "URL", "LCM URL (default: $LCM_DEFAULT_URL, else udpm://239.255.76.67:7667?ttl=0)"};
const OptionSpec kPrefix{"prefix", "ARM", "channel prefix of the arm (default ARM)"};
const OptionSpec kRobot{"robot", "ROBOT.yaml", "the robot (default robots/iiwa14/robot.yaml)"};
const OptionSpec kBlend{"blend-ms", "MS", "cross-fade time (default: the supervisor's, 200 ms)"};
const OptionSpec kNoWait{"no-wait", "",
                         "return once the supervisor took the request, not when the blend has ended (a switch "
                         "typed next is refused while this one blends)"};

std::vector<CommandSpec> make_specs() {
  return {
      {"model",
       "the model at one configuration: tip pose, J, M, c, g, the task-space set (text or JSON)",
       {},
       {{"robot", "ROBOT.yaml", "the robot (required)"},
        {"q", "q1,...,qn", "joint positions, rad (required)"},
        {"qd", "qd1,...,qdn", "joint velocities, rad/s (default 0)"},
        {"tip", "FRAME", "the task frame (default: robot.yaml tip_frame)"},
        {"json", "", "print JSON"}}},
      {"up",
       "bring the stack up: torquelab-hal and torquelab-supervisor (and, with --emulate, the emulated arm)",
       {},
       {{"backend", "sim|can", "sim: the Simbody arm; can: CANopen drives (required)"},
        kRobot,
        kMode,
        kPrefix,
        kLcmUrl,
        kPlugins,
        {"rate", "HZ", "cycle rate (default 1000)"},
        kWatchdog,
        {"seed", "N", "sim: the simulated sensor noise's seed (default: the robot file's sim.seed)"},
        kPlant,
        {"can", "CAN.yaml", "can: buses and drives (default: can.yaml beside ROBOT.yaml)"},
        kNoRt,
        kEmulate},
       false,
       "Ctrl-C stops everything and disables the drives."},
      {"status",
       "the supervisor's and the HAL's status",
       {},
       {{"watch", "", "print every status, until Ctrl-C"}, {"json", "", "print JSON"}},
       true},
      {"list", "the loaded controllers and their parameters", {}, {{"json", "", "print JSON"}}, true},
      {"load", "load a controller plugin library", {{"PATH", "", "the plugin's lib<name>.so"}}, {}, true},
      {"switch",
       "switch to a loaded controller, cross-faded; returns when it is in control",
       {{"NAME", "", "the controller"}},
       {kBlend, kNoWait},
       true},
      {"reload",
       "load a fresh copy of a controller's library and switch to it; returns when it is in control",
       {{"NAME", "", "the controller"}},
       {kBlend, kNoWait},
       true},
      {"param",
       "set a controller parameter (checked against its bounds)",
       {{"NAME", "", "the controller"}, {"KEY", "", "the parameter"}, {"VALUE", "", "its new value"}},
       {},
       true},
      {"goal",
       "send a goal to the controller in charge",
       {{"KIND", "", "joint | pose | wrench | posture"}, {"VALUES", "", "comma-separated: see below"}},
       {{"duration", "S", "seconds to reach it along a quintic (required; 0 = a step)"},
        {"quat", "w,x,y,z", "pose: the orientation as a unit quaternion"},
        {"rpy", "r,p,y", "pose: the orientation as roll, pitch, yaw (pitch +-90 deg refused)"},
        {"axes", "z[,x,...]", "wrench: the force-controlled axes (x y z rx ry rz)"}},
       true,
       "Kinds:\n"
       "  goal joint q1,...,qn --duration S            rad\n"
       "  goal pose x,y,z (--quat w,x,y,z | --rpy r,p,y) --duration S\n"
       "                                               m, base frame; a position-only task space (planar2's\n"
       "                                               x, y): goal pose x,y --duration S\n"
       "  goal wrench fx,fy,fz,tx,ty,tz --axes z --duration S\n"
       "                                               N, N*m the tool applies, base axes at the tip\n"
       "  goal posture q1,...,qn --duration S          rad, the null-space posture (nullspace)"},
      {"enable", "take the HAL's lease, enable the drives, command hold", {}, {}, true},
      {"disable", "disable the drives and release the lease", {}, {}, true},
      {"estop", "e-stop: straight to the HAL, then the supervisor", {}, {}, true},
      {"reset", "leave fault or e-stop (then enable again)", {}, {}, true},
      {"summarize",
       "a recording per phase: torque steps, goal errors, contact force, plots",
       {{"LOG", "", "the recording (RUN.lcmlog)"}},
       {{"robot", "ROBOT.yaml", "the robot it ran (required)"},
        kPrefix,
        {"plots", "DIR", "write plots into DIR"},
        {"json", "FILE", "also write the figures as JSON into FILE"}}},
      {"experiment",
       "run an experiment file: stack up, record, run the steps, summarize",
       {{"FILE", "", "the experiment (FILE.yaml)"}},
       {kBackend,
        kEmulate,
        kMode,
        {"watchdog-ms", "MS", "the HAL's watchdog (default: the file's; lockstep at least 1000)"},
        {"check", "", "check the file and list its steps, run nothing"},
        {"runs", "DIR", "where recordings go (default runs)"},
        {"plots", "DIR", "where plots go (default plots)"},
        {"no-plots", "", "summarize without plots (the figures and RUN.summary.json only)"},
        {"param", "CONTROLLER.NAME=VALUE",
         "set a controller parameter for the whole run: before the first step, and in place of the file's own "
         "param steps for it",
         true},
        {"seed", "N", "sim: the simulated sensor noise's seed (default: the robot file's sim.seed)"},
        {"in-process", "",
         "lockstep on the sim only: the HAL, the supervisor and the runner in this one process on one thread "
         "(memq://, the recording written here): the same run, several times faster; nothing on the network"},
        kPlant,
        kPlugins,
        kNoRt,
        kLcmUrl,
        kPrefix},
       false,
       "Besides the recording (RUN.lcmlog) it writes RUN.run.json (what ran) and RUN.summary.json (the summary's "
       "figures per phase, and the result: done, or the reason it stopped)."},
      {"sweep",
       "a parameter study: the lockstep experiment for every combination of parameter values, in parallel, one "
       "table of the summaries",
       {{"FILE", "", "the experiment (FILE.yaml)"}},
       {{"param", "CONTROLLER.NAME=V1,V2,...",
         "a parameter and its values (required; repeat it: every combination runs)", true},
        {"seeds", "N",
         "run each combination N times, with sim seeds 1..N (the sim's sensor noise; with no noise in the robot "
         "file the runs are identical: lockstep is deterministic)"},
        {"jobs", "N", "runs at once (default 1), each on its own LCM port"},
        {"out", "DIR", "where run-K/ folders, sweep.csv and sweep_goal_error.png go (default sweeps/NAME-STAMP)"},
        {"port-base", "PORT",
         "with --processes: run K talks LCM on port PORT+K-1 (default 7771; udpm, ttl=0: this host only)"},
        {"plan", "", "write DIR/plan.txt, one `torquelab experiment` command per run, and run nothing"},
        {"collect", "", "run nothing: make the table from the run-K/ folders a plan already ran"},
        {"plots", "", "also each run's own plots (DIR/run-K/plots; off by default: a sweep skips them)"},
        {"processes", "",
         "run each experiment on the stack's own processes (HAL, supervisor, lcm-logger, each run on its LCM port) "
         "instead of in one process (`torquelab experiment --in-process`, the default)"},
        kPlugins},
       false,
       "Every run is `torquelab experiment FILE --mode lockstep --in-process` with its --param values and --seed "
       "(--processes: on the stack's processes, with its own --lcm-url port): a pure function of the file, the "
       "parameters and the seed. Names are checked first: an "
       "unknown controller or parameter stops the sweep before any run starts; a value the controller refuses "
       "(out of its bounds) fails that run, listed in the table with the reason, and the others go on.\n"
       "  torquelab sweep experiments/demo.yaml --param computed_torque.k_pos=100,150,200,250 --jobs 2\n"
       "  torquelab sweep FILE --param ... --out DIR --plan; parallel --jobs 8 :::: DIR/plan.txt; "
       "torquelab sweep FILE --param ... --out DIR --collect"},
      {"export",
       "a recording as tables: one per channel, SI units, with the run's metadata",
       {{"RUN", "", "the recording (RUN.lcmlog)"}},
       {{"format", "csv|hdf5", "csv: DIR/RUN/<CHANNEL>.csv + metadata.json; hdf5: DIR/RUN.h5 (required)"},
        {"out", "DIR", "the folder (default: the recording's)"},
        {"robot", "ROBOT.yaml",
         "for the smoothness table (default: the run's metadata, else the shipped robot the recording names)"}}},
      {"doctor",
       "is this PC ready for the arm: real-time permissions, kernel, CPU governor, LCM route, CAN buses, "
       "1 kHz wake-up lateness (exit 1 on a fail)",
       {},
       {{"can", "CAN.yaml", "check the buses of this can.yaml"},
        {"seconds", "S", "measure the wake-up lateness this long (default 10, 0..3600)"},
        kLcmUrl}},
      {"check-plugin",
       "would the supervisor load this plugin, and unload it on a reload: ELF, no STB_GNU_UNIQUE symbol, ABI "
       "version, parameters, configure, one cycle at rest",
       {{"LIB", "", "the plugin (lib<name>.so)"}},
       {kRobot, {"quiet", "", "print only problems"}}},
      {"new-controller",
       "a controller project outside this tree: CMakeLists.txt against the installed package, the plugin, a test",
       {{"NAME", "", "the controller (lower case, digits, _)"}, {"DIR", "", "the new folder (default ./NAME)"}},
       {}},
      {"spy", "lcm-spy with the torquelab types on its class path (needs a display)", {}, {kLcmUrl}},
      {"view",
       "the arm in 3D in the browser, live or from a recording (torquelab-viewer: `torquelab view --help` "
       "lists its options)",
       {{"RUN.lcmlog", "", "a recording to replay (default: the live stack)"}},
       {}},
      {"completion",
       "print the bash completion script: torquelab completion bash > "
       "~/.local/share/bash-completion/completions/torquelab",
       {{"SHELL", "", "bash"}},
       {}},
  };
}

/// Declares `c` on `app`; parsed values go into `into` (nullptr: help and completion only).
void declare(CLI::App& app, const CommandSpec& c, Options* into) {
  for (const OptionSpec& p : c.positionals) {
    auto* o = app.add_option_function<std::string>(
        p.name, [into](const std::string& v) { into->add_positional(v); }, p.help);
    o->type_name("");
  }
  std::vector<OptionSpec> all = c.options;
  if (c.stack) all.insert(all.end(), kStack.begin(), kStack.end());
  for (const OptionSpec& o : all) {
    const std::string flag = "--" + o.name;
    if (o.value.empty()) {
      app.add_flag_callback(
          flag, [into, name = o.name] { into->set_flag(name); }, o.help);
    } else if (o.repeat) {
      app.add_option_function<std::vector<std::string>>(
             flag,
             [into, name = o.name](const std::vector<std::string>& v) {
               for (const std::string& x : v) into->add_value(name, x);
             },
             o.help)
          ->type_name(o.value)
          ->allow_extra_args(false);
    } else {
      app.add_option_function<std::string>(
             flag, [into, name = o.name](const std::string& v) { into->set(name, v); }, o.help)
          ->type_name(o.value);
    }
  }
  if (!c.more.empty()) app.footer(c.more);
}

}  // namespace

const std::vector<CommandSpec>& command_specs() {
  static const std::vector<CommandSpec> specs = make_specs();
  return specs;
}

const CommandSpec& command_spec(const std::string& name) {
  for (const CommandSpec& c : command_specs())
    if (c.name == name) return c;
  throw std::out_of_range("no torquelab command '" + name + "'");
}

std::string usage_line(const CommandSpec& c) {
  std::string s = "torquelab " + c.name;
  for (const OptionSpec& p : c.positionals) s += " " + p.name;
  for (const OptionSpec& o : c.options)
    s += " [--" + o.name + (o.value.empty() ? "" : " " + o.value) + "]" + (o.repeat ? "..." : "");
  if (c.stack) s += " [--prefix ARM] [--lcm-url URL] [--timeout S]";
  return s;
}

Options::Options(const std::string& command, const Args& args) {
  const CommandSpec& c = command_spec(command);
  CLI::App app(c.summary, "torquelab " + c.name);
  declare(app, c, this);
  try {
    cli11::parse(app, args);
  } catch (const std::invalid_argument& e) {
    throw UsageError{e.what()};
  }
}

std::unique_ptr<CLI::App> make_app() {
  auto app = std::make_unique<CLI::App>(
      "torquelab: the control stack of a torque-controlled arm (the HAL, the supervisor, experiments, tools)",
      "torquelab");
  app->require_subcommand(1);
  static Options sink;  // the whole-tool app only prints: its callbacks are never run for real
  for (const CommandSpec& c : command_specs()) declare(*app->add_subcommand(c.name, c.summary), c, &sink);
  app->footer("torquelab COMMAND --help: that command's arguments and options");
  return app;
}

}  // namespace torquelab::cli
