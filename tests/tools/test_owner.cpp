// One owner per arm on the bus, as a user meets it: a second HAL, a second supervisor or a
// second `torquelab up` on the same prefix and LCM URL refuses to start and names the first;
// two that missed each other at start (started together, --bus-check-ms 0) go to hold and
// refuse ENABLE, naming each other, until one is stopped. Either start order of one stack, and
// the restart of one process, still work.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <functional>
#include <lcm/lcm-cpp.hpp>
#include <map>
#include <string>
#include <thread>
#include <vector>

#include "lcmtypes/channels.h"
#include "support/processes.h"
#include "support/sanitized.h"
#include "torquelab/hal_status_t.hpp"
#include "torquelab/supervisor_status_t.hpp"

namespace torquelab::test {
namespace {
using Clock = std::chrono::steady_clock;
const std::string kBin = TORQUELAB_BINARY_DIR;
const std::string kSrc = TORQUELAB_SOURCE_DIR;
const std::string kRobot = kSrc + "/robots/iiwa14/robot.yaml";
const std::string kHal = kBin + "/bin/torquelab-hal";
const std::string kSup = kBin + "/bin/torquelab-supervisor";
const double kSlow = torquelab::testing::kWallClockFactor;

std::string url(int port) { return "udpm://239.255.76.67:" + std::to_string(port) + "?ttl=0"; }

using torquelab::testing::kill_and_reap;
using torquelab::testing::Reaper;
using torquelab::testing::spawn;
void stop(pid_t& pid, int sig = SIGINT) { kill_and_reap(pid, sig); }
int run(const std::string& cmd, std::string* out) { return torquelab::testing::run_command(cmd, out); }
std::vector<std::string> hal_args(const std::string& u, std::vector<std::string> extra = {}) {
  std::vector<std::string> a = {kHal,        "--backend", "sim",     "--robot",       kRobot,
                                "--lcm-url", u,           "--no-rt", "--watchdog-ms", std::to_string(int(20 * kSlow))};
  a.insert(a.end(), extra.begin(), extra.end());
  return a;
}
std::vector<std::string> sup_args(const std::string& u, std::vector<std::string> extra = {}) {
  std::vector<std::string> a = {
      kSup, "--robot", kRobot, "--lcm-url", u, "--stale-ms", std::to_string(int(100 * kSlow))};
  a.insert(a.end(), extra.begin(), extra.end());
  return a;
}
std::string quoted(const std::vector<std::string>& argv) {
  std::string s;
  for (const auto& a : argv) s += "'" + a + "' ";
  return s;
}
int cli(const std::string& u, const std::string& args, std::string* out) {
  return run(kBin + "/bin/torquelab " + args + " --lcm-url '" + u + "'", out);
}

/// The statuses on one prefix, by publisher pid.
struct Listener {
  lcm::LCM lcm;
  hal_status_t hal{};
  supervisor_status_t sup{};
  std::map<int32_t, hal_status_t> hal_by_pid;
  int64_t hal_count = 0, sup_count = 0;
  explicit Listener(const std::string& u, const std::string& prefix = "ARM") : lcm(u) {
    lcm.subscribe(channels::hal_status(prefix), &Listener::on_hal, this);
    lcm.subscribe(channels::supervisor_status(prefix), &Listener::on_sup, this);
  }
  void on_hal(const lcm::ReceiveBuffer*, const std::string&, const hal_status_t* m) {
    hal = *m, hal_by_pid[m->pid] = *m, ++hal_count;
  }
  void on_sup(const lcm::ReceiveBuffer*, const std::string&, const supervisor_status_t* m) { sup = *m, ++sup_count; }
  bool wait(const std::function<bool()>& pred, double timeout_s) {
    const auto t0 = Clock::now();
    while (std::chrono::duration<double>(Clock::now() - t0).count() < timeout_s * kSlow) {
      lcm.handleTimeout(10);
      if (pred()) return true;
    }
    return false;
  }
};

TEST(OneOwner, ASecondHalOnThePrefixRefusesToStartNamingTheFirst) {
  const std::string u = url(7881);
  Listener l(u);
  pid_t first = spawn(hal_args(u));
  Reaper r{{&first}};
  ASSERT_TRUE(l.wait([&] { return l.hal_count > 2; }, 10)) << "the first HAL did not come up";

  std::string out;
  EXPECT_EQ(run(quoted(hal_args(u)), &out), 2) << out;
  EXPECT_NE(out.find("refusing to start"), std::string::npos) << out;
  EXPECT_NE(out.find("a HAL on ARM_HAL_STATUS"), std::string::npos) << out;
  EXPECT_NE(out.find("robot 'iiwa14', backend sim"), std::string::npos) << out;
  EXPECT_NE(out.find("pid " + std::to_string(first)), std::string::npos) << out;
  EXPECT_NE(out.find("--prefix"), std::string::npos) << "says what to do: " << out;
  // The first never heard a second one (it refused before publishing anything).
  ASSERT_TRUE(l.wait([&] { return l.hal_count > 10; }, 5));
  EXPECT_EQ(l.hal.pid, first);
  EXPECT_EQ(l.hal.other_owner_heard, 0);

  // On another prefix, the same URL: a second arm, welcome.
  Listener l2(u, "ARM2");
  pid_t second = spawn(hal_args(u, {"--prefix", "ARM2"}));
  Reaper r2{{&second}};
  EXPECT_TRUE(l2.wait([&] { return l2.hal_count > 2 && l2.hal.pid == second; }, 10));
}

TEST(OneOwner, ASecondSupervisorOnThePrefixRefusesToStartNamingTheFirst) {
  const std::string u = url(7882);
  Listener l(u);
  pid_t first = spawn(sup_args(u));
  Reaper r{{&first}};
  ASSERT_TRUE(l.wait([&] { return l.sup_count > 2; }, 10)) << "the first supervisor did not come up";
  EXPECT_EQ(l.sup.pid, first);
  EXPECT_NE(l.sup.instance, 0);

  std::string out;
  EXPECT_EQ(run(quoted(sup_args(u)), &out), 2) << out;
  EXPECT_NE(out.find("refusing to start: heard a supervisor on ARM_SUPERVISOR_STATUS"), std::string::npos) << out;
  EXPECT_NE(out.find("pid " + std::to_string(first)), std::string::npos) << out;
}

// Either start order of one stack comes up and enables; then each process restarts alone
// (the restarted one does not take the survivor for a rival: other channels, or its
// predecessor is gone).
class OneOwnerOrder : public ::testing::TestWithParam<bool> {};
TEST_P(OneOwnerOrder, OneStackStartsInEitherOrderAndEachProcessRestarts) {
  const bool hal_first = GetParam();
  const std::string u = url(hal_first ? 7883 : 7884);
  Listener l(u);
  pid_t hal = 0, sup = 0;
  Reaper r{{&sup, &hal}};
  if (hal_first) {
    hal = spawn(hal_args(u));
    ASSERT_TRUE(l.wait([&] { return l.hal_count > 0; }, 10));
    sup = spawn(sup_args(u));
  } else {
    sup = spawn(sup_args(u));
    ASSERT_TRUE(l.wait([&] { return l.sup_count > 0; }, 10));
    hal = spawn(hal_args(u));
  }
  ASSERT_TRUE(l.wait([&] { return l.hal_count > 2 && l.sup_count > 2 && l.sup.cycles > 0; }, 10));
  std::string out;
  ASSERT_EQ(cli(u, "enable", &out), 0) << out;
  EXPECT_TRUE(l.wait([&] { return l.hal.state == hal_status_t::STATE_ENABLED && l.sup.commanding; }, 3));

  stop(sup, SIGKILL);
  sup = spawn(sup_args(u));
  ASSERT_TRUE(l.wait([&] { return l.sup.pid == sup && l.sup.cycles > 10; }, 10)) << "restarted supervisor";
  ASSERT_EQ(cli(u, "enable", &out), 0) << out;

  stop(hal, SIGKILL);
  hal = spawn(hal_args(u));
  ASSERT_TRUE(l.wait([&] { return l.hal.pid == hal && l.hal_count > 0; }, 10)) << "restarted HAL";
  ASSERT_TRUE(l.wait([&] { return !l.sup.state_stale; }, 5));
  ASSERT_EQ(cli(u, "enable", &out), 0) << out;
  EXPECT_TRUE(l.wait([&] { return l.hal.state == hal_status_t::STATE_ENABLED && l.sup.commanding; }, 3));
  EXPECT_EQ(l.hal.other_owner_heard, 0);
  EXPECT_EQ(l.sup.other_owner_heard, 0);
}
INSTANTIATE_TEST_SUITE_P(HalFirstOrSupervisorFirst, OneOwnerOrder, ::testing::Bool());

TEST(OneOwner, TwoHalsThatMissedEachOtherHoldAndRefuseEnableUntilOneStops) {
  const std::string u = url(7885);
  Listener l(u);
  pid_t hal = spawn(hal_args(u)), sup = 0, rival = 0;
  Reaper r{{&rival, &sup, &hal}};
  ASSERT_TRUE(l.wait([&] { return l.hal_count > 0; }, 10));
  sup = spawn(sup_args(u));
  ASSERT_TRUE(l.wait([&] { return l.sup_count > 2 && l.sup.cycles > 0; }, 10));
  std::string out;
  ASSERT_EQ(cli(u, "enable", &out), 0) << out;
  ASSERT_TRUE(l.wait([&] { return l.hal.state == hal_status_t::STATE_ENABLED; }, 3));

  // A second HAL that did not listen first (as if both started at the same instant).
  rival = spawn(hal_args(u, {"--bus-check-ms", "0"}));
  ASSERT_TRUE(l.wait(
      [&] {
        return l.hal_by_pid.count(hal) && l.hal_by_pid[hal].state == hal_status_t::STATE_HOLD &&
               l.hal_by_pid.count(rival) && l.hal_by_pid[rival].other_owner_heard > 0;
      },
      10));
  const hal_status_t mine = l.hal_by_pid[hal];
  EXPECT_NE(mine.state_reason.find("another HAL on these channels: robot 'iiwa14', backend sim"), std::string::npos)
      << mine.state_reason;
  EXPECT_NE(mine.state_reason.find("pid " + std::to_string(rival)), std::string::npos) << mine.state_reason;
  EXPECT_GT(mine.other_owner_heard, 0);
  EXPECT_NE(l.hal_by_pid[rival].other_owner.find("pid " + std::to_string(hal)), std::string::npos);
  EXPECT_NE(cli(u, "enable", &out), 0) << out;
  EXPECT_NE(out.find("another HAL publishes on these channels"), std::string::npos) << out;

  // Stop the rival: once it has been silent for the window (1 s), enable works again.
  stop(rival);
  std::this_thread::sleep_for(std::chrono::milliseconds(int(1200 * kSlow)));
  ASSERT_EQ(cli(u, "enable", &out), 0) << out;
  EXPECT_TRUE(l.wait([&] { return l.hal_by_pid[hal].state == hal_status_t::STATE_ENABLED; }, 3));
}

TEST(OneOwner, TwoSupervisorsThatMissedEachOtherStopCommandingUntilOneStops) {
  const std::string u = url(7886);
  Listener l(u);
  pid_t hal = spawn(hal_args(u)), sup = 0, rival = 0;
  Reaper r{{&rival, &sup, &hal}};
  ASSERT_TRUE(l.wait([&] { return l.hal_count > 0; }, 10));
  sup = spawn(sup_args(u));
  ASSERT_TRUE(l.wait([&] { return l.sup_count > 2 && l.sup.cycles > 0; }, 10));
  std::string out;
  ASSERT_EQ(cli(u, "enable", &out), 0) << out;
  ASSERT_TRUE(l.wait([&] { return l.sup.commanding && l.hal.state == hal_status_t::STATE_ENABLED; }, 3));

  rival = spawn(sup_args(u, {"--bus-check-ms", "0"}));
  ASSERT_TRUE(l.wait([&] { return l.sup.pid == sup && !l.sup.commanding && l.sup.other_owner_heard > 0; }, 10));
  EXPECT_NE(l.sup.fallback_reason.find("another supervisor on ARM_SUPERVISOR_STATUS"), std::string::npos)
      << l.sup.fallback_reason;
  EXPECT_NE(l.sup.other_owner.find("pid " + std::to_string(rival)), std::string::npos) << l.sup.other_owner;
  // Nobody commands: the HAL holds on its watchdog, the arm is safe.
  EXPECT_TRUE(l.wait([&] { return l.hal.state == hal_status_t::STATE_HOLD; }, 3)) << l.hal.state_reason;
  EXPECT_NE(cli(u, "enable", &out), 0) << out;
  EXPECT_NE(out.find("another supervisor publishes on ARM_SUPERVISOR_STATUS"), std::string::npos) << out;

  stop(rival);
  std::this_thread::sleep_for(std::chrono::milliseconds(int(1200 * kSlow)));
  ASSERT_EQ(cli(u, "enable", &out), 0) << out;
  EXPECT_TRUE(l.wait([&] { return l.sup.commanding && l.hal.state == hal_status_t::STATE_ENABLED; }, 3));
}

TEST(OneOwner, ASecondUpRefusesBeforeStartingAnythingAndSaysWhatToDo) {
  const std::string u = url(7887);
  Listener l(u);
  pid_t up = spawn({kBin + "/bin/torquelab", "up", "--backend", "sim", "--robot", kRobot, "--no-rt", "--lcm-url", u});
  Reaper r{{&up}};
  ASSERT_TRUE(l.wait([&] { return l.hal_count > 2 && l.sup_count > 2; }, 15)) << "the first stack did not come up";
  std::string out;
  EXPECT_EQ(run(kBin + "/bin/torquelab up --backend sim --robot '" + kRobot + "' --no-rt --lcm-url '" + u + "'", &out),
            2)
      << out;
  EXPECT_NE(out.find("another stack is running on prefix ARM on " + u), std::string::npos) << out;
  EXPECT_NE(out.find("a HAL on ARM_HAL_STATUS (robot 'iiwa14', backend sim"), std::string::npos) << out;
  EXPECT_NE(out.find("a supervisor on ARM_SUPERVISOR_STATUS (robot 'iiwa14'"), std::string::npos) << out;
  EXPECT_NE(out.find("--prefix ARM2"), std::string::npos) << out;
  EXPECT_EQ(out.find("torquelab-hal pid"), std::string::npos) << "started something: " << out;
  // The first stack never heard a rival.
  ASSERT_TRUE(l.wait([&] { return l.hal_count > 10; }, 5));
  EXPECT_EQ(l.hal.other_owner_heard, 0);
  EXPECT_EQ(l.sup.other_owner_heard, 0);
  stop(up);
}

// Two emulated arms on one machine, each stack on its own LCM port: each `up --emulate` serves its
// buses under its own hub namespace (prefix and port), so both come up, enable and move. Before,
// hub bus names were global to the machine: the second was refused with "another stack is running
// on prefix ARM on <its own URL>" and "kill the pids above", naming none. A second stack on the
// SAME port is still refused, and the message names the process that serves the bus.
TEST(OneOwner, TwoEmulatedStacksOnTwoPortsRunSideBySide) {
  const std::string u1 = url(7743), u2 = url(7744);
  Listener l1(u1), l2(u2);
  auto up = [&](const std::string& u) {
    // Lockstep: the watchdog (wall time) only has to catch a supervisor that is gone, as the
    // experiment runner sets it (an instrumented build missed the default 20 ms).
    return spawn({kBin + "/bin/torquelab", "up", "--backend", "can", "--emulate", "--mode", "lockstep", "--robot",
                  kRobot, "--no-rt", "--watchdog-ms", std::to_string(int(1000 * kSlow)), "--lcm-url", u});
  };
  pid_t a = up(u1), b = -1;  // both outlive the reaper that holds their addresses
  Reaper r{{&a, &b}};
  ASSERT_TRUE(l1.wait([&] { return l1.hal_count > 2 && l1.sup_count > 2; }, 30 * kSlow)) << "the first stack";
  b = up(u2);
  ASSERT_TRUE(l2.wait([&] { return l2.hal_count > 2 && l2.sup_count > 2; }, 30 * kSlow)) << "the second stack";
  std::string out;
  for (const std::string& u : {u1, u2}) {
    ASSERT_EQ(cli(u, "enable", &out), 0) << u << ": " << out;
    ASSERT_EQ(cli(u, "switch joint_pd --blend-ms 50 --no-wait", &out), 0) << u << ": " << out;
  }
  EXPECT_EQ(l1.hal.backend, "can");
  EXPECT_EQ(l2.hal.backend, "can");
  EXPECT_EQ(l1.hal.other_owner_heard, 0);
  EXPECT_EQ(l2.hal.other_owner_heard, 0);
  // A third on the first one's port: refused before it starts anything, naming who serves the bus.
  EXPECT_EQ(run(kBin + "/bin/torquelab up --backend can --emulate --mode lockstep --no-rt --robot '" + kRobot +
                    "' --lcm-url '" + u1 + "'",
                &out),
            2)
      << out;
  EXPECT_NE(out.find("hub bus 'ARM-7743.can0' already served by pid"), std::string::npos) << out;
  EXPECT_NE(out.find("(torquelab-arm-e)"), std::string::npos) << out;  // its comm: the first 15 characters
  stop(b);
  stop(a);
}

}  // namespace
}  // namespace torquelab::test
