// torquelab-hal as a program: usage errors exit 2 with a message naming the bad value,
// SIGTERM disables the drives and exits 0.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <lcm/lcm-cpp.hpp>

#include <chrono>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "lcmtypes/channels.h"
#include "torquelab/hal_request_t.hpp"
#include "torquelab/hal_status_t.hpp"

namespace {

const std::string kHal = std::string(TORQUELAB_BINARY_DIR) + "/bin/torquelab-hal";
const std::string kRobot = std::string(TORQUELAB_SOURCE_DIR) + "/robots/iiwa14/robot.yaml";

struct Child {
  pid_t pid = -1;
  int err_fd = -1;
};

Child spawn(std::vector<std::string> args) {
  int p[2];
  EXPECT_EQ(pipe(p), 0);
  Child c;
  c.pid = fork();
  if (c.pid == 0) {
    dup2(p[1], 2);
    close(p[0]);
    std::vector<char*> argv;
    argv.push_back(const_cast<char*>(kHal.c_str()));
    for (auto& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    execv(kHal.c_str(), argv.data());
    _exit(127);
  }
  close(p[1]);
  c.err_fd = p[0];
  return c;
}

std::pair<int, std::string> finish(Child c) {
  std::string err;
  char buf[4096];
  ssize_t k;
  while ((k = read(c.err_fd, buf, sizeof buf)) > 0) err.append(buf, k);
  close(c.err_fd);
  int status = 0;
  waitpid(c.pid, &status, 0);
  return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, err};
}

std::pair<int, std::string> run(std::vector<std::string> args) { return finish(spawn(std::move(args))); }

// --backend can: bad usage exits 2 naming what is wrong; a bus that cannot be opened exits 1
// naming the bus (here: the kernel has no SocketCAN, and no hub serves the hub buses).
TEST(HalCli, CanBackendErrorsNameTheBusOrTheOption) {
  {
    auto [rc, err] = run({"--backend", "can", "--robot", kRobot});
    EXPECT_EQ(rc, 1) << err;
    EXPECT_NE(err.find("CAN interface 'can0'"), std::string::npos) << err;
  }
  {
    auto [rc, err] = run({"--backend", "can", "--robot", kRobot, "--can-hub"});
    EXPECT_EQ(rc, 1) << err;
    EXPECT_NE(err.find("no hub serves this bus"), std::string::npos) << err;
  }
  {
    // Lockstep on CAN is for the emulated arm (hub buses); on SocketCAN it is refused.
    auto [rc, err] = run({"--backend", "can", "--robot", kRobot, "--mode", "lockstep"});
    EXPECT_EQ(rc, 2) << err;
    EXPECT_NE(err.find("a real arm runs in real time"), std::string::npos) << err;
  }
  {
    // A real interface (here the loopback: a link with no CAN kind) is refused by its link kind;
    // only a virtual one (vcan, vxcan) would be accepted (scripts/test-socketcan runs that case).
    std::ifstream in(std::string(TORQUELAB_SOURCE_DIR) + "/robots/iiwa14/can.yaml");
    std::stringstream text;
    text << in.rdbuf();
    std::string yaml = text.str();
    for (size_t at; (at = yaml.find("can0")) != std::string::npos;) yaml.replace(at, 4, "lo");
    const std::string file = ::testing::TempDir() + "/can_on_lo_" + std::to_string(::getpid()) + ".yaml";
    std::ofstream(file) << yaml;
    auto [rc, err] = run({"--backend", "can", "--robot", kRobot, "--can", file, "--mode", "lockstep"});
    std::remove(file.c_str());
    EXPECT_EQ(rc, 2) << err;
    EXPECT_NE(err.find("bus 'lo' is a SocketCAN interface (link kind none)"), std::string::npos) << err;
    EXPECT_NE(err.find("a real arm runs in real time"), std::string::npos) << err;
  }
  {
    // On hub buses it is accepted; without a hub the bus is what fails.
    auto [rc, err] = run({"--backend", "can", "--robot", kRobot, "--mode", "lockstep", "--can-hub"});
    EXPECT_EQ(rc, 1) << err;
    EXPECT_NE(err.find("no hub serves this bus"), std::string::npos) << err;
  }
  {
    auto [rc, err] = run({"--backend", "sim", "--robot", kRobot, "--can-hub"});
    EXPECT_EQ(rc, 2) << err;
    EXPECT_NE(err.find("only with --backend can"), std::string::npos) << err;
  }
  {
    auto [rc, err] = run({"--backend", "can", "--robot", kRobot, "--can", "/nonexistent/can.yaml"});
    EXPECT_EQ(rc, 2) << err;
    EXPECT_NE(err.find("/nonexistent/can.yaml"), std::string::npos) << err;
  }
  {
    auto [rc, err] = run({"--backend", "can", "--robot", kRobot, "--rate", "500"});
    EXPECT_EQ(rc, 2) << err;
    EXPECT_NE(err.find("cycle_hz"), std::string::npos) << err;
  }
}

TEST(HalCli, BadOptionsExit2AndNameTheValue) {
  struct Case {
    std::vector<std::string> args;
    std::string expect;
  };
  const std::vector<Case> cases = {
      {{"--robot", kRobot, "--mode", "fast"}, "'fast'"},
      {{"--robot", kRobot, "--rate", "-5"}, "--rate"},
      {{"--robot", kRobot, "--rate", "1k"}, "'1k'"},
      {{"--robot", kRobot, "--frobnicate"}, "--frobnicate"},
      {{"--robot", kRobot, "--backend", "ros"}, "'ros'"},
      {{"--robot", kRobot, "--prefix", "A-B"}, "'A-B'"},
      {{"--robot", kRobot, "--rate"}, "needs a value"},
      {{"--backend", "sim"}, "--robot"},
      {{"--robot", "/nonexistent/robot.yaml"}, "/nonexistent/robot.yaml"},
  };
  for (const auto& c : cases) {
    auto [rc, err] = run(c.args);
    EXPECT_EQ(rc, 2) << c.args.back();
    EXPECT_NE(err.find(c.expect), std::string::npos) << "expected '" << c.expect << "' in: " << err;
  }
}

#ifdef TORQUELAB_HAL_HAVE_SIM
TEST(HalCli, SigtermDisablesTheDrivesAndExitsCleanly) {
  const std::string url = "udpm://239.255.76.67:7701?ttl=0";
  lcm::LCM lcm(url);
  ASSERT_TRUE(lcm.good());
  std::optional<torquelab::hal_status_t> status;
  auto sub = lcm.subscribeFunction(
      torquelab::channels::hal_status("CLI"),
      +[](const lcm::ReceiveBuffer*, const std::string&, const torquelab::hal_status_t* m,
          std::optional<torquelab::hal_status_t>* s) { *s = *m; },
      &status);
  sub->setQueueCapacity(100);
  Child c = spawn({"--robot", kRobot, "--prefix", "CLI", "--lcm-url", url, "--no-rt"});
  auto pump_until = [&](auto pred, double seconds) {
    const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
    while (!pred() && std::chrono::steady_clock::now() < end) lcm.handleTimeout(20);
    return pred();
  };
  ASSERT_TRUE(pump_until([&] { return status.has_value(); }, 20)) << "no status from torquelab-hal";
  // Acquire + hold: drives on, so the shutdown has something to switch off.
  torquelab::hal_request_t r{};
  r.request_id = 1;
  r.kind = torquelab::hal_request_t::HOLD;
  r.requester = "test";
  lcm.publish(torquelab::channels::hal_request("CLI"), &r);
  ASSERT_TRUE(pump_until([&] { return status->request_id == 1; }, 5));
  ASSERT_TRUE(pump_until([&] { return status->drive_state[0] == torquelab::hal_status_t::DRIVE_ENABLED; }, 5));
  kill(c.pid, SIGTERM);
  // The final status after shutdown reports every drive disabled.
  pump_until([&] { return status->drive_state[0] == torquelab::hal_status_t::DRIVE_DISABLED; }, 5);
  auto [rc, err] = finish(c);
  EXPECT_EQ(rc, 0) << err;
  for (int8_t d : status->drive_state) EXPECT_EQ(d, int(torquelab::hal_status_t::DRIVE_DISABLED));
  EXPECT_NE(err.find("drives disabled"), std::string::npos) << err;
}
#endif

}  // namespace
