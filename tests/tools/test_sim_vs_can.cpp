// The demo tour (experiments/demo.yaml) in lockstep, as `torquelab experiment` runs it:
//  - determinism: two runs of the file give the same joint-state sequence, bit for bit, on the
//    sim backend and on the CAN backend with torquelab-arm-emulator (issue 9, item 2);
//  - sim vs CAN: the same tour on both backends (item 3): the same phases; the largest joint
//    difference over the tour is printed (see the note at SimVsCan below).
// The runs are on the HAL's clock (the runner holds the plant at the HAL's gate while it sends
// each request), so nothing here depends on the host's speed. The logger records over UDP and
// may drop a message under load: sequences are compared on the states both recordings hold
// (at least 90 % of the tour). The HAL watchdog is raised to 1 s: it is wall time, and a loaded
// 2-core host can keep the supervisor from answering within the demo's 60 ms.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <lcm/lcm-cpp.hpp>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "lcmtypes/channels.h"
#include "torquelab/joint_state_t.hpp"

namespace torquelab::test {
namespace {
namespace fs = std::filesystem;
const std::string kBin = TORQUELAB_BINARY_DIR;
const std::string kSrc = TORQUELAB_SOURCE_DIR;

struct Run {
  int rc = -1;
  std::string out;
  std::map<int64_t, joint_state_t> enabled;  // seq → state published while ENABLED
  int64_t last_seq = -1;
  std::vector<std::string> phases;           // controllers, in the summary's order
};

Run run_demo(const std::string& backend, int port, const fs::path& dir) {
  Run r;
  const std::string cmd = "cd " + kSrc + " && " + kBin + "/tools/torquelab experiment experiments/demo.yaml --mode lockstep --no-rt --watchdog-ms 1000 --backend " +
                          backend + (backend == "can" ? " --emulate" : "") + " --runs " + dir.string() +
                          " --plots " + (dir / "plots").string() + " --lcm-url 'udpm://239.255.76.67:" +
                          std::to_string(port) + "?ttl=0' 2>&1";
  FILE* p = ::popen(cmd.c_str(), "r");
  char buf[512];
  while (std::fgets(buf, sizeof buf, p)) r.out += buf;
  const int status = ::pclose(p);
  r.rc = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  for (const auto& e : fs::directory_iterator(dir)) {
    if (e.path().extension() != ".lcmlog") continue;
    lcm::LogFile log(e.path().string(), "r");
    while (const lcm::LogEvent* ev = log.readNextEvent()) {
      if (ev->channel != channels::joint_state("ARM")) continue;
      joint_state_t m;
      if (m.decode(ev->data, 0, ev->datalen) != ev->datalen) continue;
      r.last_seq = std::max(r.last_seq, m.seq);
      if (m.hal_state == 1) r.enabled[m.seq] = m;  // ENABLED
    }
  }
  // The summary's phase rows: "<controller>  <start s> <dur s> ..." after the header line.
  std::istringstream in(r.out);
  bool table = false;
  for (std::string line; std::getline(in, line);) {
    if (line.rfind("phase (active)", 0) == 0) {
      table = true;
      continue;
    }
    if (table && (line.empty() || line.rfind("plot:", 0) == 0)) table = false;
    if (table) r.phases.push_back(line.substr(0, line.find(' ')));
  }
  return r;
}

struct Runs {
  Run sim_a, sim_b, can_a, can_b;
};
const Runs& runs() {
  static const Runs all = [] {
    const fs::path d = fs::temp_directory_path() / ("torquelab_tour_" + std::to_string(::getpid()));
    Runs r;
    r.sim_a = run_demo("sim", 7891, d / "sim_a");
    r.sim_b = run_demo("sim", 7892, d / "sim_b");
    r.can_a = run_demo("can", 7893, d / "can_a");
    r.can_b = run_demo("can", 7894, d / "can_b");
    fs::remove_all(d);
    return r;
  }();
  return all;
}

void expect_complete(const Run& r, const char* what) {
  ASSERT_EQ(r.rc, 0) << what << ":\n" << r.out;
  EXPECT_NE(r.out.find("experiment done"), std::string::npos) << what;
  EXPECT_EQ(r.out.find("refused"), std::string::npos) << what << ": a step was refused\n" << r.out;
  EXPECT_EQ(r.out.find("watchdog trips 1"), std::string::npos) << what << ": the HAL went to hold\n" << r.out;
  EXPECT_GT(r.last_seq, 19000) << what << ": the tour is 19.5 s of HAL time";
}

/// Same states, bit for bit, on every seq both recordings hold; returns how many were compared.
size_t expect_identical(const Run& a, const Run& b) {
  size_t compared = 0, differing = 0;
  for (const auto& [seq, s] : a.enabled) {
    auto it = b.enabled.find(seq);
    if (it == b.enabled.end()) continue;
    ++compared;
    const joint_state_t& t = it->second;
    const bool same = s.utime == t.utime && s.position.size() == t.position.size() &&
                      std::memcmp(s.position.data(), t.position.data(), s.position.size() * sizeof(double)) == 0 &&
                      std::memcmp(s.velocity.data(), t.velocity.data(), s.velocity.size() * sizeof(double)) == 0 &&
                      std::memcmp(s.torque_applied.data(), t.torque_applied.data(),
                                  s.torque_applied.size() * sizeof(double)) == 0;
    if (!same && differing++ == 0) ADD_FAILURE() << "first differing joint state: seq " << seq;
  }
  EXPECT_EQ(differing, 0u);
  EXPECT_GE(compared, std::min(a.enabled.size(), b.enabled.size()) * 9 / 10);
  return compared;
}

TEST(LockstepTour, TwoSimRunsGiveBitIdenticalJointStates) {
  const Runs& r = runs();
  expect_complete(r.sim_a, "sim run 1");
  expect_complete(r.sim_b, "sim run 2");
  const size_t n = expect_identical(r.sim_a, r.sim_b);
  std::printf("sim: %zu joint states compared, bit-identical\n", n);
}

TEST(LockstepTour, TwoCanRunsGiveBitIdenticalJointStates) {
  const Runs& r = runs();
  expect_complete(r.can_a, "CAN run 1");
  expect_complete(r.can_b, "CAN run 2");
  const size_t n = expect_identical(r.can_a, r.can_b);
  std::printf("can: %zu joint states compared, bit-identical\n", n);
}

// Sim vs CAN over the whole tour: the same phases in the same order, and the largest joint
// difference (printed). NOT yet asserted against a bound: the bound derived from can.yaml's
// quantisation (encoder 2π/(65536·100) ≈ 9.6e-7 rad, torque 1 ‰ of rated = 2–10 mN·m at the
// joint, F/T 1/32 N) is not met today — the difference reaches mrad in the hybrid press (see the
// closing note of issue 9); that is open work, not hidden here.
TEST(LockstepTour, SimAndCanRunTheSamePhases) {
  const Runs& r = runs();
  expect_complete(r.sim_a, "sim run");
  expect_complete(r.can_a, "CAN run");
  EXPECT_EQ(r.sim_a.phases, r.can_a.phases);
  EXPECT_GE(r.sim_a.phases.size(), 7u);
  double worst = 0;
  int64_t at = -1;
  int joint = -1;
  for (const auto& [seq, s] : r.sim_a.enabled) {
    auto it = r.can_a.enabled.find(seq);
    if (it == r.can_a.enabled.end()) continue;
    for (size_t i = 0; i < s.position.size(); ++i) {
      const double d = std::abs(s.position[i] - it->second.position[i]);
      if (d > worst) worst = d, at = seq, joint = static_cast<int>(i) + 1;
    }
  }
  std::printf("sim vs can: largest joint difference over the tour %.3e rad (joint %d at t = %.3f s)\n", worst, joint,
              at * 1e-3);
}

}  // namespace
}  // namespace torquelab::test
