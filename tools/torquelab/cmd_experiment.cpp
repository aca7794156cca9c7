// `torquelab experiment FILE.yaml`: one file describes an experiment — robot, backend, HAL
// timing, the steps — and runs unchanged on the simulation or the arm: `backend: sim` or
// `backend: can` (or `--backend` on the command line) is the one word that differs.
//
// The runner checks the whole file first (every step, every value) and refuses it with the
// step number and what was expected before anything starts. Then: `torquelab up` (HAL +
// supervisor), lcm-logger recording every channel into runs/NAME-STAMP.lcmlog, the steps —
// each one is exactly the CLI command of the same name, so it waits for the stack's reply and
// a refusal stops the experiment (disable, then stop) — and finally `torquelab summarize`
// with plots. Replay the recording with lcm-logplayer. `backend: can` talks to the arm over
// the robot's can.yaml; add `--emulate` to run it on torquelab-arm-emulator instead.
//
// Steps (a list; each item is one command):
//   say: TEXT                          print a heading
//   enable | disable | status | estop | reset
//   switch: NAME        or  switch: {to: NAME, blend_ms: N}
//   param: {controller: NAME, name: KEY, value: X}
//   goal: {joint|pose|wrench|posture: [numbers], duration: S, quat: [w,x,y,z] | rpy: [r,p,y],
//          axes: z}
//   load: PATH          reload: NAME  (or {name: NAME, blend_ms: N})
//   wait: SECONDS
//
// Timing. Realtime: steps follow one another on the wall clock, `wait` sleeps. Lockstep (`hal:
// mode: lockstep` or --mode lockstep): the experiment runs on the HAL's clock (plant steps ×
// period), and the runner sets the HAL's gate (hal_request_t RUN_TO) so the plant only moves
// when the runner says: `wait: S` runs the plant S seconds of HAL time and waits for it there;
// a command step is sent while the plant waits, then the gate moves on one step at a time —
// after a settle pause each — until the command's reply is in (the supervisor applies requests
// at its next control cycle, which needs the next state). So every request takes effect at a
// fixed HAL time, and two runs of one file give the same joint states. Goal durations and the
// recording's timeline (joint_state_t.utime, what `torquelab summarize` uses) are HAL time too.
// That holds while the supervisor picks a request up within the settle pause (kSettle below:
// 30 ms, 150 ms in a sanitizer build; it takes well under a millisecond on an idle host;
// TORQUELAB_LOCKSTEP_SETTLE_MS sets it for a slower machine, e.g. a VM under plain emulation,
// where a switch's off-path preparation can outlast 30 ms: scripts/test-socketcan). In
// lockstep the HAL's command watchdog is 1 s unless --watchdog-ms is given (the plant waits for
// each answer: a late one is harmless).
//
// --in-process (lockstep on the sim): no processes. The HAL, the supervisor and this runner are
// built here on one memq:// LCM instance and one thread (in_process_stack.h), the recording is
// written here, and the gate moves the moment nothing else can happen instead of after a settle
// pause: the same joint states as on the processes, several times faster, on any host.
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <cstdlib>
#include <chrono>
#include <csignal>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <sstream>
#include <thread>

#include <nlohmann/json.hpp>

#include "controllers/build_flavour.h"
#include "lcmtypes/channels.h"
#include "robots/description/install_paths.h"

#include "torquelab/args.h"
#include "torquelab/client.h"
#include "torquelab/commands.h"
#include "torquelab/experiment_file.h"
#include "torquelab/in_process.h"
#include "torquelab/in_process_stack.h"

namespace torquelab::cli {
namespace {
namespace fs = std::filesystem;

// Ctrl-C: the terminal sends SIGINT to the whole process group, so `torquelab up` stops the
// stack (drives off) and lcm-logger closes the recording by themselves; the runner stops
// between steps and still summarizes what was recorded.
volatile std::sig_atomic_t g_interrupted = 0;
void on_interrupt(int) { g_interrupted = 1; }

const std::map<std::string, int (*)(const Args&)>& commands() {
  static const std::map<std::string, int (*)(const Args&)> m = {
      {"enable", cmd_enable}, {"disable", cmd_disable}, {"status", cmd_status}, {"estop", cmd_estop},
      {"reset", cmd_reset},   {"switch", cmd_switch},   {"reload", cmd_reload}, {"load", cmd_load},
      {"param", cmd_param},   {"goal", cmd_goal}};
  return m;
}

pid_t spawn(const std::vector<std::string>& argv, const std::string& out_file) {
  std::vector<char*> c;
  for (const auto& a : argv) c.push_back(const_cast<char*>(a.c_str()));
  c.push_back(nullptr);
  const pid_t pid = ::fork();
  if (pid < 0) throw std::runtime_error("fork failed: " + std::string(std::strerror(errno)));
  if (pid == 0) {
    if (!out_file.empty()) {
      if (!std::freopen(out_file.c_str(), "w", stdout) || !std::freopen(out_file.c_str(), "a", stderr)) ::_exit(126);
    }
    ::execvp(c[0], c.data());
    std::fprintf(stderr, "torquelab experiment: cannot run %s: %s\n", c[0], std::strerror(errno));
    ::_exit(127);
  }
  return pid;
}

/// A child process; `exited()` reaps it once and keeps answering true afterwards.
struct Child {
  pid_t pid = -1;
  bool done = false;
  bool exited() {
    if (!done && pid > 0 && ::waitpid(pid, nullptr, WNOHANG) == pid) done = true;
    return done;
  }
  void stop() {
    if (pid <= 0 || exited()) return;
    ::kill(pid, SIGINT);
    for (int i = 0; i < 500; ++i) {
      if (exited()) return;
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    ::kill(pid, SIGKILL);
    ::waitpid(pid, nullptr, 0);
    done = true;
  }
};

/// `git describe` of the source tree this program was built from, or why it is not known.
std::string source_describe() {
  // An installed program: the tree it was configured from (the source tree, if still there, may
  // have moved on since).
  if (install::prefix())
    return std::string("torquelab ") + TORQUELAB_VERSION + ", configured from " + TORQUELAB_CONFIGURED_FROM;
  const std::string cmd =
      std::string("git -C '") + TORQUELAB_SOURCE_DIR + "' describe --always --dirty --tags 2>/dev/null";
  std::unique_ptr<FILE, int (*)(FILE*)> p(::popen(cmd.c_str(), "r"), ::pclose);
  std::string out;
  char buf[256];
  while (p && std::fgets(buf, sizeof buf, p.get())) out += buf;
  while (!out.empty() && (out.back() == '\n' || out.back() == ' ')) out.pop_back();
  // A build tree no longer there: what the build was configured from.
  if (out.empty())
    return std::string("torquelab ") + TORQUELAB_VERSION + ", configured from " + TORQUELAB_CONFIGURED_FROM;
  return out;
}

/// RUN.run.json beside the recording: what the recording itself does not carry (the experiment
/// file, the source version, the command line). `torquelab export` puts it in the metadata.
void write_run_info(const std::string& file, const Experiment& x, const std::string& experiment_file,
                    const Args& args) {
  nlohmann::ordered_json j;
  j["experiment"] = x.name;
  std::error_code ec;
  j["experiment_file"] = experiment_file;
  j["experiment_file_absolute"] = fs::absolute(experiment_file, ec).string();
  std::ifstream in(experiment_file);
  std::stringstream text;
  text << in.rdbuf();
  j["experiment_yaml"] = text.str();
  j["robot_file"] = x.robot;
  j["robot_file_absolute"] = fs::absolute(install::data_file(x.robot), ec).string();
  j["backend"] = x.backend;
  j["mode"] = x.mode;
  j["watchdog_ms"] = x.watchdog_ms;
  j["plant"] = x.plant.empty() ? "the robot file's" : x.plant;
  j["git_describe"] = source_describe();
  std::string cl = "torquelab experiment";
  for (const auto& a : args) cl += " " + a;
  j["command_line"] = cl;
  char host[256] = "";
  ::gethostname(host, sizeof host - 1);
  j["host"] = host;
  const std::time_t t = std::time(nullptr);
  char utc[32];
  std::strftime(utc, sizeof utc, "%Y-%m-%dT%H:%M:%SZ", std::gmtime(&t));
  j["start_utc"] = utc;
  std::ofstream out(file);
  out << j.dump(2) << "\n";
  if (!out) std::fprintf(stderr, "torquelab experiment: cannot write %s (the run's metadata)\n", file.c_str());
}

/// The run's result into RUN.summary.json (beside the figures `torquelab summarize --json` wrote
/// there, if it could): "result" done or stopped, the reason, the --param settings and the seed.
void write_result(const std::string& file, bool ok, const std::string& reason, const std::vector<std::string>& params,
                  const std::optional<std::string>& seed) {
  nlohmann::ordered_json j = nlohmann::ordered_json::object();
  {
    std::ifstream in(file);
    if (in) {
      try {
        j = nlohmann::ordered_json::parse(in);
      } catch (const nlohmann::json::exception&) {
        j = nlohmann::ordered_json::object();
      }
    }
  }
  nlohmann::ordered_json r;
  r["result"] = ok ? "done" : "stopped";
  r["reason"] = ok ? "" : reason.empty() ? std::string("stopped early") : reason;
  r["params"] = params;
  r["seed"] = seed ? nlohmann::ordered_json(std::stoll(*seed)) : nlohmann::ordered_json();
  for (auto it = j.begin(); it != j.end(); ++it) r[it.key()] = it.value();
  std::ofstream out(file);
  out << r.dump(2) << "\n";
  if (!out) std::fprintf(stderr, "torquelab experiment: cannot write %s (the run's result)\n", file.c_str());
}

/// The logger's LCM URL: the stack's, with a 4 MiB socket receive buffer on udpm. The logger is one
/// more process on the host's cores, and a lockstep plant does not wait for it: with the kernel's
/// default buffer (208 KiB, some 70 cycles of messages) a logger starved for a moment by a busy host
/// lost whole stretches of the recording (up to 0.9 s seen on a shared 2-core host). The kernel caps
/// the size at net.core.rmem_max.
std::string logger_url(const std::optional<std::string>& given) {
  const char* env = std::getenv("LCM_DEFAULT_URL");
  const std::string url = given ? *given : env && *env ? env : "udpm://239.255.76.67:7667?ttl=0";
  if (url.rfind("udpm://", 0) != 0 || url.find("recv_buf_size=") != std::string::npos) return url;
  return url + (url.find('?') == std::string::npos ? "?" : "&") + "recv_buf_size=4194304";
}

std::string stamp() {
  const std::time_t t = std::time(nullptr);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y%m%d-%H%M%S", std::localtime(&t));
  return buf;
}

/// The HAL's command watchdog in lockstep unless --watchdog-ms says otherwise (cmd_experiment).
constexpr double kLockstepWatchdogMs = 1000;

/// The lockstep runner's hold on the HAL's clock: the gate (RUN_TO) and the HAL's position.
class RunClock {
 public:
  virtual ~RunClock() = default;
  virtual int64_t position() const = 0;
  int64_t steps_for(double seconds) const { return std::llround(seconds * 1000.0); }  // the HAL's 1 kHz
  /// Holds the plant where it is now.
  virtual bool hold_here() = 0;
  /// Moves the gate to `steps` and waits until the plant is there (or time is frozen: disabled).
  virtual bool run_to(int64_t steps) = 0;
  /// Runs `command` (a CLI step), moving the gate on one step at a time whenever the stack has
  /// nothing else to do, until the command returns. Returns its exit code.
  virtual int run_command(const std::function<int()>& command, bool needs_cycles) = 0;
};

/// The clock of the stack's own processes: RUN_TO over LCM, a settle pause before each gate move.
class LockstepClock : public RunClock {
 public:
  /// The settle pause before each gate move while a command waits for its reply (150 ms in a
  /// sanitizer build, whose supervisor takes longer to pick a request up: build_flavour.h).
  static constexpr std::chrono::milliseconds kSettle{static_cast<int>(30 * kBuildSlowdown)};
  /// kSettle, or TORQUELAB_LOCKSTEP_SETTLE_MS (1..60000) when set.
  static std::chrono::milliseconds settle() {
    const char* v = std::getenv("TORQUELAB_LOCKSTEP_SETTLE_MS");
    if (!v || !*v) return kSettle;
    const double ms = parse_number(v, "TORQUELAB_LOCKSTEP_SETTLE_MS");
    if (!(ms >= 1 && ms <= 60000))
      throw UsageError{"TORQUELAB_LOCKSTEP_SETTLE_MS=" + std::string(v) + ": expected 1 to 60000 (ms)"};
    return std::chrono::milliseconds(static_cast<int>(ms));
  }

  explicit LockstepClock(const Args& common) {
    const Options o = stack_options(common);
    prefix_ = o.get("prefix").value_or("ARM");
    lcm_ = std::make_unique<lcm::LCM>(o.get("lcm-url").value_or(""));
    if (!lcm_->good()) throw std::runtime_error("lockstep: cannot initialise LCM");
    lcm_->subscribe(channels::hal_status(prefix_), &LockstepClock::on_hal, this);
  }
  int64_t position() const override { return position_; }

  /// Holds the plant where it is now (the HAL's steps in its next status).
  bool hold_here() override {
    if (!fresh_status(2.0)) return false;
    return run_to(hal_.cycles);
  }
  bool run_to(int64_t steps) override {
    const hal_request_t r = run_to_request(steps, ++id_);
    lcm_->publish(channels::hal_request(prefix_), &r);
    position_ = steps;
    const auto t0 = std::chrono::steady_clock::now();
    bool echoed = false;
    while (std::chrono::steady_clock::now() - t0 < std::chrono::seconds(120) && !g_interrupted) {
      lcm_->handleTimeout(20);
      if (!have_) continue;
      echoed = echoed || hal_.request_id == r.request_id;
      if (!echoed) continue;
      if (hal_.cycles >= steps && (hal_.paused || hal_.state != hal_status_t::STATE_ENABLED)) return true;
      if (hal_.state == hal_status_t::STATE_DISABLED) return true;  // time frozen: nothing to wait for
    }
    std::fprintf(stderr, "torquelab experiment: lockstep: the HAL did not reach step %lld (at %lld)\n",
                 static_cast<long long>(steps), static_cast<long long>(have_ ? hal_.cycles : -1));
    return false;
  }
  int run_command(const std::function<int()>& command, bool needs_cycles) override {
    if (!needs_cycles) return command();
    std::atomic<bool> done{false};
    int rc = 1;
    std::thread t([&] {
      rc = command();
      done = true;
    });
    bool ok = true;
    for (;;) {
      // The settle pause, cut short once the reply is in: the gate only ever moves after a whole
      // pause without one, so the step a request takes effect at is the same as with the full pause.
      const auto settle_end = std::chrono::steady_clock::now() + settle_;
      while (!done && std::chrono::steady_clock::now() < settle_end)
        std::this_thread::sleep_for(std::chrono::microseconds(500));
      if (done || !ok || g_interrupted) break;
      if (have_ && hal_.state == hal_status_t::STATE_DISABLED) {  // time frozen: the HAL re-publishes
        lcm_->handleTimeout(0);
        continue;
      }
      ok = run_to(position_ + 1);
    }
    t.join();
    while (lcm_->handleTimeout(0) > 0) {
    }
    return ok ? rc : 1;
  }

 private:
  bool fresh_status(double timeout_s) {
    have_ = false;
    const auto t0 = std::chrono::steady_clock::now();
    while (!have_ && std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() < timeout_s)
      lcm_->handleTimeout(20);
    return have_;
  }
  void on_hal(const lcm::ReceiveBuffer*, const std::string&, const hal_status_t* m) {
    hal_ = *m;
    have_ = true;
  }
  std::chrono::milliseconds settle_ = settle();
  std::string prefix_;
  std::unique_ptr<lcm::LCM> lcm_;
  hal_status_t hal_{};
  bool have_ = false;
  int64_t position_ = 0;
  int64_t id_ = 0;
};

/// The clock of the in-process stack (in_process_stack.h): the same gate, moved the moment the
/// stack has nothing left to do (where the processes' runner waits out a settle pause).
class InProcessClock : public RunClock {
 public:
  explicit InProcessClock(InProcessStack& stack) : stack_(stack) {}
  int64_t position() const override { return stack_.gate(); }
  bool hold_here() override { return run_to(stack_.plant_steps()); }
  bool run_to(int64_t steps) override {
    if (stack_.run_to(steps, [] { return g_interrupted != 0; })) return true;
    std::fprintf(stderr, "torquelab experiment: lockstep: the HAL did not reach step %lld (at %lld)\n",
                 static_cast<long long>(steps), static_cast<long long>(stack_.plant_steps()));
    return false;
  }
  int run_command(const std::function<int()>& command, bool needs_cycles) override {
    stack_.set_gate_movable(needs_cycles);
    const int rc = command();
    stack_.set_gate_movable(false);
    stack_.settle();
    return rc;
  }

 private:
  InProcessStack& stack_;
};

}  // namespace

int cmd_experiment(const Args& args) {
  const Options opt("experiment", args);
  if (opt.positional().size() != 1) throw UsageError{"expected one experiment FILE.yaml"};
  // The file as found (experiments/demo.yaml from any folder: the installed share/torquelab).
  const std::string experiment_file = install::data_file(opt.positional()[0]).string();
  Experiment x = load_experiment(experiment_file);
  if (auto b = opt.get("backend")) {
    if (*b != "sim" && *b != "can") throw UsageError{"--backend: '" + *b + "' (expected sim or can)"};
    x.backend = *b;
  }
  if (auto m = opt.get("mode")) {
    if (*m != "realtime" && *m != "lockstep") throw UsageError{"--mode: '" + *m + "' (expected realtime or lockstep)"};
    x.mode = *m;
  }
  if (auto w = opt.get("watchdog-ms")) {
    x.watchdog_ms = parse_number(*w, "--watchdog-ms");
  } else if (x.mode == "lockstep" && x.watchdog_ms < kLockstepWatchdogMs) {
    // Lockstep: the plant waits for each answer, so a late one costs nothing but wall time; the
    // watchdog (wall time) only has to catch a supervisor that is gone. A tight one (the demo's
    // 60 ms, meant for real time) would send the HAL to hold whenever the host is busy, and the
    // run would depend on the host after all. --watchdog-ms still sets it.
    x.watchdog_ms = kLockstepWatchdogMs;
  }
  // --param C.N=V: for the whole run (a sweep's point), before the first step and in place of the
  // file's own param steps for it. The supervisor checks the name and the bounds, as for `torquelab
  // param`: a refusal stops the run like any refused step.
  for (const std::string& text : opt.all("param")) {
    const ParamValues p = parse_param_values(text, "param", false);
    if (p.values.size() != 1)
      throw UsageError{"--param " + p.key() + ": one value per run (a list of values is `torquelab sweep`'s)"};
    set_param_for_run(x, p.controller, p.name, p.values[0]);
  }
  if (auto p = opt.get("plant")) {
    if (*p != "realistic" && *p != "ideal") throw UsageError{"--plant: '" + *p + "' (expected realistic or ideal)"};
    x.plant = *p;
  }
  std::optional<std::string> seed;
  if (auto v = opt.get("seed")) {
    const double d = parse_number(*v, "seed");
    if (d < 0 || d > 4294967295.0 || d != std::floor(d))
      throw UsageError{"--seed: '" + *v + "' (expected a whole number 0..4294967295)"};
    if (x.backend != "sim") throw UsageError{"--seed: only with backend sim (the seed is the simulated sensor's)"};
    seed = *v;
  }
  std::printf("experiment %s: robot %s, backend %s, HAL %s%s, %zu steps\n", x.name.c_str(), x.robot.c_str(),
              x.backend.c_str(), x.mode.c_str(),
              x.watchdog_ms > 0 ? (", watchdog " + format_number(x.watchdog_ms) + " ms").c_str() : "", x.steps.size());
  // Before anything is created or started (a run folder, a plot folder, the stack).
  if (opt.flag("emulate") && x.backend != "can")
    throw UsageError{"--emulate: only with backend can (the file says " + x.backend + "): add --backend can"};
  const bool in_process_run = opt.flag("in-process");
  if (in_process_run && (x.mode != "lockstep" || x.backend != "sim"))
    throw UsageError{"--in-process: lockstep on the sim only (this run: " + x.mode + " on " + x.backend +
                     "); add --mode lockstep --backend sim, or leave --in-process out"};
  if (in_process_run && opt.get("lcm-url"))
    throw UsageError{"--lcm-url: not with --in-process (its stack talks memq:// inside this process; nothing goes on "
                     "the network, and lcm-spy sees the run in its recording)"};
  if (!x.plant.empty() && x.backend == "can" && !opt.flag("emulate"))
    throw UsageError{"plant " + x.plant + ": only on the simulation (backend sim, or can with --emulate); the real arm "
                     "is what it is"};
  if (opt.flag("check")) {
    for (const Step& s : x.steps) {
      const std::string line = s.kind == "say"    ? "say: " + s.text
                               : s.kind == "wait" ? "wait " + format_number(s.seconds) + " s"
                                                  : "torquelab " + s.shown();
      std::printf("  %2d  %s\n", s.number, line.c_str());
    }
    std::printf("file is valid (nothing was started: --check)\n");
    return 0;
  }

  Args common;
  for (const char* o : {"lcm-url", "prefix"})
    if (auto v = opt.get(o)) common.insert(common.end(), {std::string("--") + o, *v});
  const std::string runs = opt.get("runs").value_or("runs");
  const std::string plots = opt.get("plots").value_or("plots");
  std::error_code ec;
  fs::create_directories(runs, ec);
  if (ec) throw UsageError{"--runs: cannot create '" + runs + "': " + ec.message()};
  // The run's name, claimed by creating its plot folder (mkdir is atomic): two experiments started
  // in the same second beside each other (two emulated stacks on two ports) get -2, -3, … rather
  // than writing each other's plots.
  std::string base;
  for (int k = 1; base.empty(); ++k) {
    const std::string name = x.name + "-" + stamp() + (k > 1 ? "-" + std::to_string(k) : "");
    fs::create_directories(plots, ec);
    if (ec) throw UsageError{"--plots: cannot create '" + plots + "': " + ec.message()};
    if (fs::create_directory(plots + "/" + name, ec) && !fs::exists(runs + "/" + name + ".run.json"))
      base = runs + "/" + name;
    if (ec) throw UsageError{"--plots: cannot create '" + plots + "/" + name + "': " + ec.message()};
  }
  const std::string log = base + ".lcmlog";
  write_run_info(base + ".run.json", x, experiment_file, args);

  // The stack: this very program's `up`, so the HAL and supervisor are found the same way.
  std::error_code self_ec;
  const std::string self = fs::read_symlink("/proc/self/exe", self_ec).string();
  if (self_ec) throw std::runtime_error("cannot find the torquelab executable (/proc/self/exe)");
  std::vector<std::string> up = {self, "up", "--backend", x.backend, "--robot", x.robot, "--mode", x.mode};
  if (x.watchdog_ms > 0) up.insert(up.end(), {"--watchdog-ms", format_number(x.watchdog_ms)});
  if (seed) up.insert(up.end(), {"--seed", *seed});
  if (!x.plant.empty()) up.insert(up.end(), {"--plant", x.plant});
  if (opt.flag("no-rt")) up.push_back("--no-rt");
  if (opt.flag("emulate")) up.push_back("--emulate");
  if (auto v = opt.get("plugins")) up.insert(up.end(), {"--plugins", *v});
  up.insert(up.end(), common.begin(), common.end());
  Child up_child, logger_child;
  std::unique_ptr<InProcessStack> stack;
  struct Unset {
    ~Unset() { set_in_process(nullptr); }
  } unset;
  if (in_process_run) {
    std::printf("in one process (HAL, supervisor, runner; memq://), recording %s, its metadata %s.run.json\n",
                log.c_str(), base.c_str());
    std::fflush(stdout);
    InProcessOptions io;
    io.robot_file = install::data_file(x.robot).string();
    io.plant = x.plant;
    if (seed) io.seed = static_cast<unsigned>(std::stoul(*seed));
    io.watchdog_ms = x.watchdog_ms > 0 ? x.watchdog_ms : 20;
    io.plugins_dir = opt.get("plugins").value_or("");
    io.prefix = opt.get("prefix").value_or("ARM");
    io.log_file = log;
    try {
      stack = std::make_unique<InProcessStack>(io);
    } catch (const std::exception& e) {
      throw std::runtime_error(std::string("--in-process: ") + e.what());
    }
    set_in_process(stack.get());
  } else {
    std::printf("stack log %s.stack.log, recording %s, its metadata %s.run.json\n", base.c_str(), log.c_str(),
                base.c_str());
    std::fflush(stdout);
    up_child.pid = spawn(up, base + ".stack.log");
    logger_child.pid = spawn({"lcm-logger", "-q", log, "--lcm-url=" + logger_url(opt.get("lcm-url"))}, "");
  }

  // Wait for the stack to answer (a supervisor status and a HAL status).
  // The probe's LCM closes once the stack answers: LCM runs a receive thread per instance that wakes
  // for every message on the port, and an idle one beside a lockstep run costs the run its CPU.
  bool up_ok = false;
  {
    Args probe_args = common;
    const Options probe_opt = stack_options(probe_args);
    Client probe(probe_opt);
    for (int i = 0; i < 100 && !up_ok && !up_child.exited(); ++i)
      up_ok = probe.next_status(0.1).has_value() && probe.hal_status().has_value();
  }
  struct sigaction sa {};
  sa.sa_handler = on_interrupt;
  ::sigaction(SIGINT, &sa, nullptr);
  ::sigaction(SIGTERM, &sa, nullptr);
  int rc = 0;
  std::string reason;  // why the run stopped early (RUN.summary.json)
  if (!up_ok) {
    std::fprintf(stderr, "torquelab experiment: the stack did not come up; see %s.stack.log\n", base.c_str());
    rc = 1;
    reason = "the stack did not come up (" + base + ".stack.log)";
  }
  std::unique_ptr<RunClock> clock;
  if (rc == 0 && x.mode == "lockstep") {
    if (stack)
      clock = std::make_unique<InProcessClock>(*stack);
    else
      clock = std::make_unique<LockstepClock>(common);
    if (!clock->hold_here()) {
      std::fprintf(stderr, "torquelab experiment: lockstep: the HAL did not take the gate (RUN_TO)\n");
      rc = 1;
      reason = "lockstep: the HAL did not take the gate (RUN_TO)";
    } else {
      std::printf("lockstep: the experiment runs on the HAL's clock (from step %lld)\n",
                  static_cast<long long>(clock->position()));
    }
  }
  const int64_t steps_start = clock ? clock->position() : 0;
  const auto wall_start = std::chrono::steady_clock::now();
  for (size_t i = 0; rc == 0 && i < x.steps.size(); ++i) {
    const Step& s = x.steps[i];
    if (s.kind == "say") {
      std::printf("\n-- %s\n", s.text.c_str());
    } else if (s.kind == "wait") {
      std::printf("   [%d] wait %s s\n", s.number, format_number(s.seconds).c_str());
      std::fflush(stdout);
      if (clock) {  // HAL time: the plant runs s.seconds and waits there
        if (!clock->run_to(clock->position() + clock->steps_for(s.seconds))) {
          rc = 1;
          reason = "step " + std::to_string(s.number) + " (wait): the HAL did not reach the step it was sent to";
        }
      } else {
        const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(s.seconds);
        while (!g_interrupted && std::chrono::steady_clock::now() < until)
          std::this_thread::sleep_for(std::chrono::milliseconds(10));
      }
    } else {
      std::printf("   [%d] torquelab %s\n", s.number, s.shown().c_str());
      std::fflush(stdout);
      Args a = s.args;
      a.insert(a.end(), common.begin(), common.end());
      // A step's timing is the file's (its `wait:` steps), as it always was: a switch does not
      // also wait for its blend here.
      if (s.kind == "switch" || s.kind == "reload") a.push_back("--no-wait");
      auto command = [&] { return commands().at(s.kind)(a); };
      // `status` only reads; every other command takes effect in a supervisor or HAL cycle.
      const int code = clock ? clock->run_command(command, s.kind != "status") : command();
      if (code != 0) {
        std::fprintf(stderr, "torquelab experiment: step %d (%s) was refused: stopping the experiment\n", s.number,
                     s.shown().c_str());
        rc = 1;
        reason = (s.number ? "step " + std::to_string(s.number) : std::string("--param")) + " (" + s.shown() +
                 ") refused: " + last_reply();
      }
    }
    std::fflush(stdout);
    if (g_interrupted) {
      std::fprintf(stderr, "torquelab experiment: interrupted after step %d\n", s.number);
      rc = 1;
      reason = "interrupted after step " + std::to_string(s.number);
    }
    if (rc == 0 && up_child.exited()) {
      std::fprintf(stderr, "torquelab experiment: the stack stopped during step %d; see %s.stack.log\n", s.number,
                   base.c_str());
      rc = 1;
      reason = "the stack stopped during step " + std::to_string(s.number) + " (" + base + ".stack.log)";
    }
  }
  if (clock) {  // the rate of the steps themselves (start-up, stop and the summary not counted)
    const double arm = static_cast<double>(clock->position() - steps_start) * 1e-3;
    const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_start).count();
    std::printf("lockstep: %.2f s of arm time in %.2f s of wall time (%.1fx real time)%s\n", arm, wall,
                wall > 0 ? arm / wall : 0.0, stack ? ", in one process" : "");
  }
  if (rc != 0 && up_ok && !up_child.exited()) {  // leave the arm safe: drives off before the stack stops
    Args a = common;
    cmd_disable(a);
  }
  if (stack) {
    set_in_process(nullptr);
    stack.reset();  // the lease back, drives off, the recording closed
  } else {
    std::this_thread::sleep_for(std::chrono::milliseconds(300));
    logger_child.stop();
    up_child.stop();
  }
  if (fs::exists(log, ec)) {
    std::printf("\nrecording %s — per phase:\n", log.c_str());
    std::fflush(stdout);
    Args sum = {log, "--robot", x.robot, "--json", base + ".summary.json"};
    if (!opt.flag("no-plots")) sum.insert(sum.end(), {"--plots", plots + "/" + fs::path(base).filename().string()});
    if (auto v = opt.get("prefix")) sum.insert(sum.end(), {"--prefix", *v});
    try {
      cmd_summarize(sum);
    } catch (const UsageError& e) {
      std::fprintf(stderr, "torquelab experiment: summary: %s\n", e.message.c_str());
      if (reason.empty()) reason = "summary: " + e.message;
    }
    std::printf("replay it onto a private bus:  lcm-logplayer --lcm-url='udpm://239.255.76.67:7700?ttl=0' %s\n",
                log.c_str());
  }
  write_result(base + ".summary.json", rc == 0, reason, opt.all("param"), seed);
  std::printf("%s\n", rc == 0 ? "experiment done" : "experiment stopped early (see above)");
  return rc;
}

}  // namespace torquelab::cli
