// The CAN path in real time, smoke test: `torquelab experiment … --backend can --emulate`, as a
// user starts it. One ctest (RUN_SERIAL): real time on a shared 2-core host is only fair with
// no other test running beside it.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <lcm/lcm-cpp.hpp>
#include <string>
#include <vector>

#include "lcmtypes/channels.h"
#include "torquelab/joint_state_t.hpp"

namespace torquelab::test {
namespace {
namespace fs = std::filesystem;
const std::string kBin = TORQUELAB_BINARY_DIR;
const std::string kSrc = TORQUELAB_SOURCE_DIR;
const std::string kHead = "name: t\nrobot: " + kSrc + "/robots/iiwa14/robot.yaml\nbackend: sim\n";

struct CliRun {
  int rc;
  std::string out;
};
CliRun torquelab(const std::string& args) {
  const std::string cmd = kBin + "/bin/torquelab " + args + " 2>&1";
  FILE* p = ::popen(cmd.c_str(), "r");
  std::string text;
  char buf[512];
  while (std::fgets(buf, sizeof buf, p)) text += buf;
  const int rc = ::pclose(p);
  return {WIFEXITED(rc) ? WEXITSTATUS(rc) : -1, text};
}
fs::path scratch(const std::string& tag) {
  const fs::path d = fs::temp_directory_path() / ("torquelab_can_rt_" + std::to_string(::getpid()) + "_" + tag);
  fs::create_directories(d);
  return d;
}
fs::path write(const fs::path& dir, const std::string& name, const std::string& text) {
  const fs::path f = dir / name;
  std::ofstream(f) << text;
  return f;
}

// The arm emulator on hub buses, the HAL's CAN master at 1 kHz, real-time priorities where
// permitted.
// Only robust outcomes are asserted: every step ran, the arm reached its joint goal, the HAL
// never left ENABLED for a fault or a hold, and no fallback. (Timing figures are a benchmark:
// bench/can_realtime.)
TEST(RealtimeCan, SmokeReachesAJointGoalWithoutAFault) {
  const fs::path d = scratch("can-rt");
  const std::vector<double> goal = {0.2, 0.6, 0.0, -1.6, 0.0, 0.8, 0.0};
  std::string body = kHead + "hal: {watchdog_ms: 100}\n" +
                     "steps:\n  - enable\n  - switch: {to: joint_pd, blend_ms: 100}\n"
                     "  - goal: {joint: [0.2, 0.6, 0, -1.6, 0, 0.8, 0], duration: 1}\n"
                     "  - wait: 2\n  - status\n  - disable\n";
  body.replace(body.find("backend: sim"), 12, "backend: can");
  const fs::path f = write(d, "reach-can.yaml", body);
  const CliRun r = torquelab("experiment " + f.string() + " --emulate --runs " + (d / "runs").string() + " --plots " +
                             (d / "plots").string() + " --lcm-url 'udpm://239.255.76.67:7877?ttl=0'");
  ASSERT_EQ(r.rc, 0) << r.out;
  EXPECT_NE(r.out.find("experiment done"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("fallbacks 0"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("hal         can enabled"), std::string::npos) << r.out;
  std::vector<fs::path> logs;
  for (const auto& e : fs::directory_iterator(d / "runs"))
    if (e.path().extension() == ".lcmlog") logs.push_back(e.path());
  ASSERT_EQ(logs.size(), 1u) << r.out;
  lcm::LogFile log(logs[0].string(), "r");
  ASSERT_TRUE(log.good());
  joint_state_t last{};
  int faults = 0, holds_after_enable = 0;
  bool enabled = false;
  while (const lcm::LogEvent* ev = log.readNextEvent()) {
    if (ev->channel != channels::joint_state("ARM")) continue;
    joint_state_t m;
    if (m.decode(ev->data, 0, ev->datalen) != ev->datalen) continue;
    if (m.hal_state == 3) ++faults;  // FAULT
    if (m.hal_state == 1) enabled = true, last = m;
    if (enabled && m.hal_state == 2) ++holds_after_enable;  // HOLD
  }
  EXPECT_EQ(faults, 0);
  EXPECT_EQ(holds_after_enable, 0);
  ASSERT_EQ(last.num_joints, 7);
  for (int i = 0; i < 7; ++i) EXPECT_NEAR(last.position[i], goal[i], 0.01) << "joint " << i + 1;
  fs::remove_all(d);
}

}  // namespace
}  // namespace torquelab::test
