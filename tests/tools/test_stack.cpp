// The whole stack as processes (realtime sim, no SCHED_FIFO): torquelab-hal + torquelab-supervisor, driven by
// the torquelab CLI. Kill the supervisor → the HAL holds on its watchdog; kill the HAL → the
// supervisor reports stale state and stops commanding; restart either → recovers with enable.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <functional>
#include <lcm/lcm-cpp.hpp>
#include <string>
#include <thread>
#include <vector>

#include "lcmtypes/channels.h"
#include "support/processes.h"
#include "support/sanitized.h"
#include "torquelab/hal_request_t.hpp"
#include "torquelab/hal_status_t.hpp"
#include "torquelab/joint_state_t.hpp"
#include "torquelab/supervisor_status_t.hpp"

namespace torquelab::test {
namespace {
using Clock = std::chrono::steady_clock;
const std::string kBin = TORQUELAB_BINARY_DIR;
const std::string kSrc = TORQUELAB_SOURCE_DIR;
// One port per test (ctest runs them in parallel); each test sets its own first.
std::string kUrl = "udpm://239.255.76.67:7871?ttl=0";
const std::string kRobot = kSrc + "/robots/iiwa14/robot.yaml";

using torquelab::testing::kill_and_reap;
using torquelab::testing::Reaper;
using torquelab::testing::spawn;
std::string g_mode = "realtime";  // the HAL's timing mode for the next start_hal()
// The HAL's command watchdog (its default, 20 ms) and the supervisor's stale-state timeout; both
// ×5 in a sanitizer build, whose processes run several times slower (support/sanitized.h).
const int kWatchdogMs = 20 * torquelab::testing::kWallClockFactor;
const int kStaleMs = 100 * torquelab::testing::kWallClockFactor;
pid_t start_hal() {
  return spawn({kBin + "/bin/torquelab-hal", "--backend", "sim", "--robot", kRobot, "--mode", g_mode, "--lcm-url", kUrl,
                "--no-rt", "--watchdog-ms", std::to_string(kWatchdogMs)});
}
pid_t start_supervisor() {
  return spawn({kBin + "/bin/torquelab-supervisor", "--robot", kRobot, "--lcm-url", kUrl, "--stale-ms",
                std::to_string(kStaleMs)});
}

/// Runs the CLI; returns exit code, output in `out`.
int cli(const std::string& args, std::string* out = nullptr) {
  return torquelab::testing::run_command(kBin + "/bin/torquelab " + args + " --lcm-url '" + kUrl + "'", out);
}

struct Listener {
  lcm::LCM lcm{kUrl};
  hal_status_t hal{};
  supervisor_status_t sup{};
  int64_t hal_count = 0, sup_count = 0;
  Listener() {
    lcm.subscribe(channels::hal_status("ARM"), &Listener::on_hal, this);
    lcm.subscribe(channels::supervisor_status("ARM"), &Listener::on_sup, this);
  }
  void on_hal(const lcm::ReceiveBuffer*, const std::string&, const hal_status_t* m) { hal = *m, ++hal_count; }
  void on_sup(const lcm::ReceiveBuffer*, const std::string&, const supervisor_status_t* m) { sup = *m, ++sup_count; }
  bool wait(const std::function<bool()>& pred, double timeout_s) {
    const auto t0 = Clock::now();
    while (std::chrono::duration<double>(Clock::now() - t0).count() < timeout_s) {
      lcm.handleTimeout(10);
      if (pred()) return true;
    }
    return false;
  }
};

// In both timing modes: the watchdog runs on the wall clock in lockstep too (a HAL waiting for
// an answer that never comes holds after the same kWatchdogMs).
class StackProcessesIn : public ::testing::TestWithParam<const char*> {};

TEST_P(StackProcessesIn, KillAndRestartEitherProcessRecoversWithExplicitEnable) {
  g_mode = GetParam();
  kUrl = g_mode == "realtime" ? "udpm://239.255.76.67:7871?ttl=0" : "udpm://239.255.76.67:7873?ttl=0";
  Listener l;
  pid_t hal = start_hal(), sup = start_supervisor();
  Reaper reaper{{&hal, &sup}};
  ASSERT_TRUE(l.wait([&] { return l.sup_count > 2 && l.hal_count > 2 && l.sup.cycles > 0; }, 10))
      << "stack did not come up";

  std::string out;
  ASSERT_EQ(cli("enable", &out), 0) << out;
  ASSERT_EQ(cli("switch joint_pd --blend-ms 100", &out), 0) << out;
  ASSERT_EQ(cli("goal joint 0.1,0.8,0,-1.5,0,0.8,0 --duration 0.5", &out), 0) << out;
  EXPECT_EQ(cli("goal joint 0.1,0.8 --duration 0.5", &out), 1);
  EXPECT_NE(out.find("expected 7"), std::string::npos) << out;
  EXPECT_EQ(cli("param joint_pd stiffness_scale 9", &out), 1);
  EXPECT_NE(out.find("[0, 3]"), std::string::npos) << out;
  EXPECT_EQ(cli("switch nope", &out), 1);
  ASSERT_TRUE(l.wait([&] { return l.hal.state == hal_status_t::STATE_ENABLED && l.sup.commanding; }, 3));

  // Kill the supervisor: the HAL's watchdog (kWatchdogMs) sends it to hold.
  const int64_t trips = l.hal.watchdog_trips;
  kill_and_reap(sup, SIGKILL);
  EXPECT_TRUE(l.wait([&] { return l.hal.state == hal_status_t::STATE_HOLD && l.hal.watchdog_trips > trips; }, 2))
      << "HAL state " << int(l.hal.state) << " reason " << l.hal.state_reason;
  // ... at its first cycle past the 20 ms: the reason gives the command's age at the trip. The
  // HAL runs without SCHED_FIFO here (a test on a shared host), so allow a few late cycles.
  double age_ms = 0;
  ASSERT_EQ(std::sscanf(l.hal.state_reason.c_str(), "watchdog: no command for %lf ms", &age_ms), 1)
      << l.hal.state_reason;
  EXPECT_GE(age_ms, kWatchdogMs) << l.hal.state_reason;
  EXPECT_LT(age_ms, kWatchdogMs + 15.0 * torquelab::testing::kWallClockFactor) << l.hal.state_reason;

  // Restart it: it comes up in hold, not commanding, until an explicit enable.
  sup = start_supervisor();
  ASSERT_TRUE(l.wait([&] { return l.sup_count > 0 && l.sup.cycles > 10 && !l.sup.commanding; }, 10));
  EXPECT_EQ(int(l.hal.state), int(hal_status_t::STATE_HOLD));
  ASSERT_EQ(cli("enable", &out), 0) << out;
  EXPECT_TRUE(l.wait([&] { return l.hal.state == hal_status_t::STATE_ENABLED && l.sup.commanding; }, 3));

  // Kill the HAL: the supervisor reports stale state and stops commanding.
  kill_and_reap(hal, SIGKILL);
  EXPECT_TRUE(l.wait([&] { return l.sup.state_stale && !l.sup.commanding; }, 3));
  EXPECT_NE(l.sup.fallback_reason.find("stale state"), std::string::npos) << l.sup.fallback_reason;
  const int64_t published = l.sup.commands_published;
  l.wait([] { return false; }, 0.3);
  EXPECT_EQ(l.sup.commands_published, published) << "still commanding without a HAL";
  EXPECT_EQ(cli("enable", &out), 1) << out;  // no HAL: refused

  // Restart the HAL: enable again acquires the new lease and commands.
  const int64_t hal_seen = l.hal_count;
  hal = start_hal();
  ASSERT_TRUE(l.wait([&] { return !l.sup.state_stale && l.hal_count > hal_seen; }, 10));
  ASSERT_EQ(cli("enable", &out), 0) << out;
  EXPECT_TRUE(l.wait([&] { return l.hal.state == hal_status_t::STATE_ENABLED && l.sup.commanding; }, 3));
  EXPECT_EQ(l.hal.lease_holder, "torquelab-supervisor");

  kill_and_reap(sup, SIGINT);
  kill_and_reap(hal, SIGINT);
}

INSTANTIATE_TEST_SUITE_P(Modes, StackProcessesIn, ::testing::Values("realtime", "lockstep"),
                         [](const auto& info) { return std::string(info.param); });

// Garbage and wrong-sized input on every channel the supervisor reads: each is dropped and
// counted, the newest named in the status; the stack keeps commanding and answering requests.
TEST(StackProcesses, SupervisorDropsMalformedInputAndKeepsCommanding) {
  g_mode = "realtime";
  kUrl = "udpm://239.255.76.67:7872?ttl=0";
  Listener l;
  pid_t hal = start_hal(), sup = start_supervisor();
  Reaper reaper{{&hal, &sup}};
  ASSERT_TRUE(l.wait([&] { return l.sup_count > 2 && l.hal_count > 2 && l.sup.cycles > 0; }, 10))
      << "stack did not come up";
  std::string out;
  ASSERT_EQ(cli("enable", &out), 0) << out;
  ASSERT_EQ(cli("switch joint_pd --blend-ms 50", &out), 0) << out;
  ASSERT_EQ(l.sup.malformed_messages, 0) << l.sup.last_error;

  const uint8_t junk[5] = {0xde, 0xad, 0xbe, 0xef, 0x00};
  for (const std::string& ch : {channels::supervisor_request("ARM"), channels::setpoint("ARM"),
                                channels::hal_status("ARM"), channels::ft("ARM"), channels::joint_state("ARM")})
    l.lcm.publish(ch, junk, sizeof junk);
  ASSERT_TRUE(l.wait([&] { return l.sup.malformed_messages >= 5; }, 3))
      << "counted " << l.sup.malformed_messages << ", last error: " << l.sup.last_error;
  EXPECT_NE(l.sup.last_error.find("5 bytes"), std::string::npos) << l.sup.last_error;
  EXPECT_NE(l.sup.last_error.find("ARM_"), std::string::npos) << l.sup.last_error;

  // A well-formed joint state of the wrong size: no command answers it.
  joint_state_t wrong{};
  wrong.seq = -7;
  wrong.num_joints = 3;
  for (auto* v : {&wrong.position, &wrong.velocity, &wrong.torque_measured, &wrong.torque_applied}) v->assign(3, 0.0);
  l.lcm.publish(channels::joint_state("ARM"), &wrong);
  ASSERT_TRUE(l.wait([&] { return l.sup.last_error.find("with 3 joints") != std::string::npos; }, 3))
      << l.sup.last_error;
  EXPECT_NE(l.sup.last_error.find("expected 7"), std::string::npos) << l.sup.last_error;

  // Still in control: commanding, the HAL enabled, requests answered.
  const int64_t published = l.sup.commands_published;
  ASSERT_TRUE(l.wait([&] { return l.sup.commands_published > published + 100; }, 3));
  EXPECT_TRUE(l.sup.commanding);
  EXPECT_EQ(l.sup.active, "joint_pd");
  EXPECT_EQ(int(l.hal.state), int(hal_status_t::STATE_ENABLED)) << l.hal.state_reason;
  EXPECT_EQ(cli("goal joint 0,0.6,0,-1.2,0,0.6,0 --duration 2", &out), 0) << out;
  EXPECT_EQ(cli("status", &out), 0) << out;
  EXPECT_NE(out.find("malformed input"), std::string::npos) << out;

  kill_and_reap(sup, SIGINT);
  kill_and_reap(hal, SIGINT);
}

// The first hour's rule: whatever would move the arm (switch, reload, goal) is refused, with the
// reason and what to type, while nothing the supervisor computes reaches the drives; switches
// typed back to back work, because `switch` returns when its blend has ended (--no-wait: at once,
// as before). Before: `switch` and `goal` answered success on a disabled stack, the next `enable`
// was refused ("a switch to joint_pd is in progress"), and a second switch typed straight after
// the first was refused the same way.
TEST(StackProcesses, MovingCommandsAreRefusedUntilEnabledAndSwitchesWaitForTheirBlend) {
  g_mode = "realtime";
  kUrl = "udpm://239.255.76.67:7741?ttl=0";
  Listener l;
  pid_t hal = start_hal(), sup = start_supervisor();
  Reaper reaper{{&hal, &sup}};
  ASSERT_TRUE(l.wait([&] { return l.sup_count > 2 && l.hal_count > 2 && l.sup.cycles > 0; }, 10))
      << "stack did not come up";
  std::string out;
  EXPECT_EQ(cli("switch joint_pd", &out), 1) << out;
  EXPECT_NE(out.find("cannot switch to joint_pd: the arm is not enabled: `torquelab enable` first"), std::string::npos)
      << out;
  EXPECT_EQ(cli("goal joint 0,0.6,0,-1.2,0,0.6,0 --duration 1", &out), 1) << out;
  EXPECT_NE(out.find("goal refused: the arm is not enabled"), std::string::npos) << out;
  ASSERT_EQ(cli("enable", &out), 0) << out;
  EXPECT_EQ(l.sup.active, "hold");

  // Back to back: each switch returns once its controller is in charge.
  ASSERT_EQ(cli("switch joint_pd --blend-ms 300", &out), 0) << out;
  ASSERT_EQ(cli("switch computed_torque --blend-ms 200", &out), 0) << out;
  ASSERT_TRUE(l.wait([&] { return l.sup_count > 0; }, 1));
  EXPECT_EQ(cli("goal pose 0.55,0.1,0.4 --quat 0,0,1,0 --duration 1", &out), 0) << out;
  // --no-wait keeps the old behaviour: the next switch meets the blend.
  ASSERT_EQ(cli("switch joint_pd --blend-ms 5000 --no-wait", &out), 0) << out;  // long: a slow host still meets it
  EXPECT_EQ(cli("switch hold --no-wait", &out), 1) << out;
  EXPECT_NE(out.find("a switch to joint_pd is in progress"), std::string::npos) << out;

  // A hold of the HAL's own (here: asked for directly): refused with the HAL's state and reason.
  hal_request_t hold{};
  hold.request_id = 77;
  hold.kind = hal_request_t::HOLD;
  hold.requester = "test";
  l.lcm.publish(channels::hal_request("ARM"), &hold);
  ASSERT_TRUE(l.wait([&] { return l.hal.state == hal_status_t::STATE_HOLD && !l.sup.commanding; }, 3))
      << l.hal.state_reason;
  EXPECT_EQ(cli("goal joint 0,0.6,0,-1.2,0,0.6,0 --duration 1", &out), 1) << out;
  EXPECT_NE(out.find("goal refused: the HAL is in hold"), std::string::npos) << out;
  EXPECT_NE(out.find("`torquelab enable` again first"), std::string::npos) << out;
  EXPECT_EQ(cli("switch joint_pd", &out), 1) << out;
  EXPECT_NE(out.find("the HAL is in hold"), std::string::npos) << out;
  ASSERT_EQ(cli("enable", &out), 0) << out;
  EXPECT_EQ(cli("switch joint_pd --blend-ms 100", &out), 0) << out;

  kill_and_reap(sup, SIGINT);
  kill_and_reap(hal, SIGINT);
}

}  // namespace
}  // namespace torquelab::test
