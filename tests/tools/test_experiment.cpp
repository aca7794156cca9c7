// `torquelab experiment`: a file is checked whole before anything starts, and a valid one runs
// the real stack, records it, and moves the arm where its steps say.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <algorithm>
#include <cctype>
#include <cstdlib>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <lcm/lcm-cpp.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "lcmtypes/channels.h"
#include "support/sanitized.h"
#include "torquelab/joint_command_t.hpp"
#include "torquelab/joint_state_t.hpp"

namespace torquelab::test {
namespace {
namespace fs = std::filesystem;
const std::string kBin = TORQUELAB_BINARY_DIR;
const std::string kSrc = TORQUELAB_SOURCE_DIR;

struct CliRun {
  int rc;
  std::string out;
};
CliRun torquelab(const std::string& args, const std::string& cwd = "") {
  const std::string cmd = (cwd.empty() ? "" : "cd '" + cwd + "' && ") + kBin + "/bin/torquelab " + args + " 2>&1";
  FILE* p = ::popen(cmd.c_str(), "r");
  std::string text;
  char buf[512];
  while (std::fgets(buf, sizeof buf, p)) text += buf;
  const int rc = ::pclose(p);
  return {WIFEXITED(rc) ? WEXITSTATUS(rc) : -1, text};
}

fs::path scratch(const std::string& tag) {
  const fs::path d = fs::temp_directory_path() / ("torquelab_experiment_" + std::to_string(::getpid()) + "_" + tag);
  fs::create_directories(d);
  return d;
}

fs::path write(const fs::path& dir, const std::string& name, const std::string& text) {
  const fs::path f = dir / name;
  std::ofstream(f) << text;
  return f;
}

const std::string kHead = "name: t\nrobot: " + kSrc + "/robots/iiwa14/robot.yaml\nbackend: sim\n";

TEST(Experiment, BadFilesAreRefusedWholeNamingTheStepAndWhatWasExpected) {
  const fs::path d = scratch("bad");
  struct Case {
    std::string body, expect;
  };
  const std::vector<Case> cases = {
      {"steps:\n  - enable\n  - jump: 3\n", "step 2: 'jump' is not a step"},
      {"steps:\n  - wait: soon\n", "step 1 (wait): 'soon' is not a finite number"},
      {"steps:\n  - goal: {joint: [0, 1], pose: [1, 2, 3], duration: 1}\n", "one goal per step"},
      {"steps:\n  - goal: {joint: [0, 1]}\n", "step 1 (goal).duration: expected a single value"},
      {"steps:\n  - goal: {joint: [0, .nan], duration: 1}\n", "is not a finite number"},
      {"steps:\n  - param: {controller: joint_pd, name: stiffness_scale, valu: 2}\n", "unknown key 'valu'"},
      {"steps:\n  - switch: {to: joint_pd, blend: 3}\n", "unknown key 'blend' (expected to, blend_ms)"},
      {"steps: []\n", "expected a non-empty list of steps"},
      {"hal: {mode: fast}\nsteps:\n  - enable\n", "'fast' (expected realtime or lockstep)"},
  };
  for (size_t i = 0; i < cases.size(); ++i) {
    const fs::path f = write(d, "bad" + std::to_string(i) + ".yaml", kHead + cases[i].body);
    const CliRun r = torquelab("experiment " + f.string() + " --check");
    EXPECT_EQ(r.rc, 2) << cases[i].body << r.out;
    EXPECT_NE(r.out.find(cases[i].expect), std::string::npos) << "expected '" << cases[i].expect << "' in:\n" << r.out;
  }
  const fs::path wrong_backend =
      write(d, "backend.yaml", "name: t\nrobot: r.yaml\nbackend: hardware\nsteps: [enable]\n");
  const CliRun r = torquelab("experiment " + wrong_backend.string() + " --check");
  EXPECT_EQ(r.rc, 2);
  EXPECT_NE(r.out.find("'hardware' (expected sim or can)"), std::string::npos) << r.out;
  // --emulate on a sim file: refused before anything is created (before, the run's plot folder
  // was made, then the command failed).
  const fs::path sim = write(d, "sim.yaml", kHead + "steps:\n  - enable\n");
  const CliRun e = torquelab("experiment " + sim.string() + " --emulate --runs " + (d / "runs").string() +
                             " --plots " + (d / "plots").string());
  EXPECT_EQ(e.rc, 2) << e.out;
  EXPECT_NE(e.out.find("--emulate: only with backend can (the file says sim): add --backend can"), std::string::npos)
      << e.out;
  EXPECT_FALSE(fs::exists(d / "plots")) << "a plot folder was created";
  EXPECT_FALSE(fs::exists(d / "runs")) << "a run folder was created";
  // --in-process is lockstep on the sim only: a real-time file is refused the same way.
  const CliRun ip = torquelab("experiment " + sim.string() + " --in-process --runs " + (d / "runs").string() +
                              " --plots " + (d / "plots").string());
  EXPECT_EQ(ip.rc, 2) << ip.out;
  EXPECT_NE(ip.out.find("--in-process: lockstep on the sim only (this run: realtime on sim); add --mode lockstep"),
            std::string::npos)
      << ip.out;
  const fs::path lockstep = write(d, "lockstep.yaml", kHead + "hal: {mode: lockstep}\nsteps:\n  - enable\n");
  const CliRun url = torquelab("experiment " + lockstep.string() + " --in-process --lcm-url udpm://239.255.76.67:7999?ttl=0");
  EXPECT_EQ(url.rc, 2) << url.out;
  EXPECT_NE(url.out.find("--lcm-url: not with --in-process"), std::string::npos) << url.out;
  EXPECT_FALSE(fs::exists(d / "runs")) << "a run folder was created";
  fs::remove_all(d);
}

TEST(Experiment, ShippedExperimentsAreValid) {
  for (const auto& e : fs::directory_iterator(kSrc + "/experiments")) {
    if (e.path().extension() != ".yaml") continue;
    const CliRun r = torquelab("experiment " + e.path().string() + " --check");
    EXPECT_EQ(r.rc, 0) << e.path() << "\n" << r.out;
  }
}

// The real stack, realtime: the recording exists, holds the whole run, and its last joint state
// is the commanded goal (joint PD with gravity compensation settles within the wait).
// Two experiments started in the same second from one folder, each on its own LCM port (two
// emulated stacks side by side): before, both named their run NAME-STAMP and wrote each other's
// plots (and, with one --runs, the same recording). Each now claims its own name.
TEST(Experiment, TwoStartedInTheSameSecondGetTwoRunsAndTwoPlotFolders) {
  const fs::path d = scratch("twins");
  const fs::path f = write(d, "short.yaml", kHead + "steps:\n  - enable\n  - wait: 0.3\n  - disable\n");
  const std::string common = "experiment " + f.string() + " --mode lockstep --no-rt --runs " + (d / "runs").string() +
                             " --plots " + (d / "plots").string();
  const std::string a = kBin + "/bin/torquelab " + common + " --lcm-url 'udpm://239.255.76.67:7745?ttl=0'",
                    b = kBin + "/bin/torquelab " + common + " --lcm-url 'udpm://239.255.76.67:7746?ttl=0'";
  const int rc = std::system(
      ("(" + a + " > " + (d / "a.log").string() + " 2>&1 & " + b + " > " + (d / "b.log").string() + " 2>&1 & wait)")
          .c_str());
  ASSERT_EQ(rc, 0);
  std::vector<std::string> logs, plots;
  for (const auto& e : fs::directory_iterator(d / "runs"))
    if (e.path().extension() == ".lcmlog") logs.push_back(e.path().stem().string());
  for (const auto& e : fs::directory_iterator(d / "plots")) plots.push_back(e.path().filename().string());
  std::sort(logs.begin(), logs.end());
  std::sort(plots.begin(), plots.end());
  ASSERT_EQ(logs.size(), 2u) << "recordings: " << logs.size();
  EXPECT_NE(logs[0], logs[1]);
  EXPECT_EQ(plots, logs) << "each run's plots under its own name";
  for (const char* who : {"a.log", "b.log"}) {
    std::ifstream in(d / who);
    const std::string out((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    EXPECT_NE(out.find("experiment done"), std::string::npos) << who << ":\n" << out;
  }
}

TEST(Experiment, RunsTheStackRecordsItAndReachesTheGoal) {
  const fs::path d = scratch("run");
  const std::vector<double> goal = {0.2, 0.6, 0.0, -1.6, 0.0, 0.8, 0.0};
  // A 100 ms watchdog: with --no-rt on a host busy with parallel tests, the default 20 ms
  // trips now and then (tests/hal checks the watchdog itself).
  const fs::path f = write(d, "reach.yaml",
                           kHead + "hal: {watchdog_ms: 100}\n" +
                               "steps:\n  - enable\n  - switch: {to: joint_pd, blend_ms: 100}\n"
                               "  - goal: {joint: [0.2, 0.6, 0, -1.6, 0, 0.8, 0], duration: 1}\n"
                               "  - wait: 2\n  - status\n  - disable\n");
  const std::string url = "udpm://239.255.76.67:7874?ttl=0";
  const CliRun r = torquelab("experiment " + f.string() + " --no-rt --runs " + (d / "runs").string() + " --plots " +
                             (d / "plots").string() + " --lcm-url '" + url + "'");
  ASSERT_EQ(r.rc, 0) << r.out;
  EXPECT_NE(r.out.find("experiment done"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("joint_pd"), std::string::npos) << r.out;

  std::vector<fs::path> logs;
  for (const auto& e : fs::directory_iterator(d / "runs"))
    if (e.path().extension() == ".lcmlog") logs.push_back(e.path());
  ASSERT_EQ(logs.size(), 1u) << r.out;
  lcm::LogFile log(logs[0].string(), "r");
  ASSERT_TRUE(log.good());
  joint_state_t last{};
  std::vector<std::vector<double>> applied_after_enable;  // torque_applied of the first enabled states
  int states = 0, enabled_states = 0, commands = 0;
  std::vector<double> prev_command;  // the commanded torque, for the |Δτ| plot's check
  double largest_step = 0;
  // The runner's `wait: 2` is wall time; the states' time is the simulated arm's, which a HAL that
  // skips cycles on a loaded host (its states then carry the plant's time, 1 ms per cycle) puts
  // behind the wall clock. So the run's span is judged on the logger's wall-clock timestamps, and
  // holes in the recording on the states' time.
  double last_commanded_t = -1, first_t = -1, last_state_t = -1, last_hal_t = -1, max_gap_s = 0;
  while (const lcm::LogEvent* ev = log.readNextEvent()) {
    if (ev->channel == channels::joint_state("ARM")) {
      joint_state_t m;
      if (m.decode(ev->data, 0, ev->datalen) != ev->datalen) continue;
      const double wall_t = static_cast<double>(ev->timestamp) * 1e-6;
      if (first_t < 0) first_t = wall_t;
      if (last_hal_t >= 0) max_gap_s = std::max(max_gap_s, m.utime * 1e-6 - last_hal_t);
      last_hal_t = m.utime * 1e-6;
      last_state_t = wall_t;
      if (m.hal_state == 1) {  // ENABLED
        last = m, last_commanded_t = wall_t;
        ++enabled_states;
        if (applied_after_enable.size() < 60) applied_after_enable.push_back(m.torque_applied);
      }
      ++states;
    } else if (ev->channel == channels::joint_command("ARM")) {
      ++commands;
      joint_command_t c;
      if (c.decode(ev->data, 0, ev->datalen) != ev->datalen) continue;
      if (!prev_command.empty())
        for (size_t j = 0; j < c.torque.size() && j < prev_command.size(); ++j)
          largest_step = std::max(largest_step, std::abs(c.torque[j] - prev_command[j]));
      prev_command = c.torque;
    }
  }
  // The recording holds the whole run: more than the 2 s wait, with no hole. Before, a fixed 2000 states: a real-time HAL on a loaded host published 1990 in
  // a run that spanned more than 2 s (CI). Wall-clock throughput: a sanitizer build's HAL does not
  // keep 1 kHz (support/sanitized.h).
  const double span_s = last_state_t - first_t;
  EXPECT_GT(span_s, 2.0) << "the recording should hold the whole run (the 2 s wait and more)";
  EXPECT_LT(max_gap_s, 0.1) << "a hole in the recording";
  EXPECT_GT(states, 0.5 * span_s * 1000 * torquelab::testing::kThroughputShare)
      << "states recorded over " << span_s << " s at 1 kHz";
  // The commands are in the recording, through the enabled part of the run. Counted against the
  // enabled states recorded, not against a wall-clock rate: a fixed 1500 (half of 3 s at 1 kHz) was
  // missed on loaded CI hosts (1451 in release, 739 of 750 under ASan), where the supervisor,
  // draining to the newest state, answers only some of them.
  EXPECT_GT(enabled_states, 1500 * torquelab::testing::kThroughputShare) << "enabled states over 3 s at 1 kHz";
  EXPECT_GT(commands, 0.25 * enabled_states)
      << "commands recorded, of " << enabled_states << " enabled states (some go unanswered on a loaded host)";
  ASSERT_EQ(last.num_joints, 7);
  EXPECT_GT(last_commanded_t - first_t, 2.0) << "enabled through the goal and the 2 s wait";
  for (int i = 0; i < 7; ++i) EXPECT_NEAR(last.position[i], goal[i], 0.01) << "joint " << i + 1;
  // At enable the drives engage at the holding torque and the supervisor continues from it: no
  // ramp from zero at the rate limit (which lets the arm sag for tens of ms). State 0 still
  // reports the disabled step's zeros; from state 1 on the torque stays near the engage torque.
  ASSERT_EQ(applied_after_enable.size(), 60u);
  double worst = 0;
  for (size_t k = 2; k < applied_after_enable.size(); ++k)
    for (int i = 0; i < 7; ++i)
      worst = std::max(worst, std::abs(applied_after_enable[k][i] - applied_after_enable[1][i]));
  // A ramp from zero would put the worst near joint 2's 59 N·m holding torque. A sanitizer build's
  // stack answers late now and then on a shared host (3.13 N·m seen in CI's ASan stage): 10 there.
  EXPECT_LT(worst, torquelab::testing::kSanitized ? 10.0 : 3.0)
      << "N·m away from the engage torque within 60 ms of enable";
  EXPECT_TRUE(fs::exists(d / "plots")) << "summary plots";
  // The |Δτ| plot's data: one row per command after the first, its largest value the largest
  // change between two recorded commands, computed here from the recording.
  fs::path dtau;
  for (const auto& e : fs::recursive_directory_iterator(d / "plots"))
    if (e.path().string().ends_with("_dtau.csv")) dtau = e.path();
  ASSERT_FALSE(dtau.empty()) << "no NAME_dtau.csv under " << (d / "plots");
  EXPECT_TRUE(fs::exists(fs::path(dtau).replace_extension(".png"))) << "its plot";
  std::ifstream in(dtau);
  std::string line;
  std::getline(in, line);
  int rows = 0;
  double csv_max = 0;
  while (std::getline(in, line)) {
    ++rows;
    const size_t a = line.find(','), b = line.find(',', a + 1);
    csv_max = std::max(csv_max, std::stod(line.substr(a + 1, b - a - 1)));
  }
  EXPECT_EQ(rows, commands - 1);
  EXPECT_NEAR(csv_max, largest_step, 1e-4 * std::max(1.0, largest_step));  // the CSV has 6 digits
  fs::remove_all(d);
}

// The planar3 tour (issue 13) in lockstep: every step runs, and the phase summary shows the
// claims — computed torque reaches its last tip goal, the null-space phase moves the posture
// with the tip still (travel of the tip in that phase).
TEST(Experiment, Planar3TourRunsInLockstepAndMeetsItsClaims) {
  const fs::path d = scratch("planar3");
  const CliRun r = torquelab("experiment " + kSrc + "/experiments/planar3.yaml --mode lockstep --no-rt --runs " +
                                 (d / "runs").string() + " --plots " + (d / "plots").string() +
                                 " --lcm-url 'udpm://239.255.76.67:7876?ttl=0'",
                             kSrc);  // the file names its robot relative to the tree, as the demo does
  ASSERT_EQ(r.rc, 0) << r.out;
  EXPECT_NE(r.out.find("experiment done"), std::string::npos) << r.out;
  EXPECT_EQ(r.out.find("refused"), std::string::npos) << r.out;
  // Summary rows: name, start, duration, tip travel (m), goal error (mm), ...
  double ct_error = -1, ns_travel = -1, ns_duration = -1;
  std::istringstream lines(r.out);
  for (std::string line; std::getline(lines, line);) {
    if (line.rfind("torque smoothness", 0) == 0) break;  // the phase table ended
    double start, dur, travel, err;
    if (std::sscanf(line.c_str(), "computed_torque %lf %lf %lfm %lfmm", &start, &dur, &travel, &err) == 4)
      ct_error = err;
    if (std::sscanf(line.c_str(), "nullspace %lf %lf %lfm", &start, &dur, &travel) == 3)
      ns_travel = travel, ns_duration = dur;
  }
  ASSERT_GE(ct_error, 0) << r.out;
  ASSERT_GE(ns_travel, 0) << r.out;
  EXPECT_LT(ct_error, 1.0) << "mm from the last tip goal";
  EXPECT_NEAR(ns_duration, 2.5, 0.01) << "the wait is HAL time in lockstep";
  EXPECT_LT(ns_travel, 0.001) << "m of tip travel while the posture moves";
  fs::remove_all(d);
}

// The one word: `backend: can` talks SocketCAN; when the HAL cannot open the bus (here: no
// CAN in the kernel; on a lab PC: an interface that does not exist), the experiment stops
// cleanly with the reason in the stack log. The robot's can.yaml is copied with its buses
// renamed to interfaces no machine has, so on a lab PC with can0 this test never touches the
// arm's bus.
TEST(Experiment, BackendCanWithoutKernelCanStopsCleanlyWithTheReason) {
  const fs::path d = scratch("can");
  fs::create_directories(d / "robot");
  for (const char* f : {"robot.yaml", "iiwa14.urdf"}) fs::create_symlink(kSrc + "/robots/iiwa14/" + f, d / "robot" / f);
  {
    std::ifstream in(kSrc + "/robots/iiwa14/can.yaml");
    std::string can((std::istreambuf_iterator<char>(in)), {});
    std::string out;
    for (size_t i = 0; i < can.size(); ++i) {  // "can0".."can3" → "tlnocan0".."tlnocan3"
      if (can.compare(i, 3, "can") == 0 && i + 3 < can.size() && std::isdigit(static_cast<unsigned char>(can[i + 3])) &&
          (i == 0 || !std::isalnum(static_cast<unsigned char>(can[i - 1])))) {
        out += "tlno";
      }
      out += can[i];
    }
    std::ofstream(d / "robot" / "can.yaml") << out;
  }
  std::string body =
      "name: t\nrobot: " + (d / "robot" / "robot.yaml").string() + "\nbackend: can\nsteps:\n  - enable\n";
  const fs::path f = write(d, "can.yaml", body);
  const CliRun r = torquelab("experiment " + f.string() + " --no-rt --runs " + (d / "runs").string() +
                             " --lcm-url 'udpm://239.255.76.67:7875?ttl=0'");
  EXPECT_EQ(r.rc, 1) << r.out;
  EXPECT_NE(r.out.find("did not come up"), std::string::npos) << r.out;
  std::string stack_log;
  for (const auto& e : fs::directory_iterator(d / "runs"))
    if (e.path().string().find(".stack.log") != std::string::npos) {
      std::ifstream in(e.path());
      stack_log.assign(std::istreambuf_iterator<char>(in), {});
    }
  EXPECT_NE(stack_log.find("tlnocan0"), std::string::npos) << "names the bus: " << stack_log;
  EXPECT_NE(stack_log.find("torquelab-hal: CAN backend"), std::string::npos) << stack_log;
  fs::remove_all(d);
}

}  // namespace
}  // namespace torquelab::test
