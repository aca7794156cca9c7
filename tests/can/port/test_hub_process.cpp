// The built program torquelab-can-hub serves a bus to ports in another process and exits
// cleanly (status 0) on SIGTERM and SIGINT.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <memory>
#include <string>
#include <thread>

#include "hal/can/port/hub.h"
#include "hal/can/port/hub_port.h"
#include "port_test_support.h"

namespace torquelab::can {
namespace {

using test::bus_name;
using test::frame;
using test::receive_within;
using test::same_bytes;

const std::string kHubProgram = std::string(TORQUELAB_BINARY_DIR) + "/bin/torquelab-can-hub";

pid_t spawn_hub(const std::string& bus) {
  const pid_t pid = ::fork();
  if (pid == 0) {
    ::prctl(PR_SET_PDEATHSIG, SIGKILL);  // never outlive the test
    ::execl(kHubProgram.c_str(), kHubProgram.c_str(), "--bus", bus.c_str(), static_cast<char*>(nullptr));
    ::_exit(127);
  }
  return pid;
}

// The hub needs a moment to bind: retry the connect until it serves the bus.
std::unique_ptr<HubPort> connect_when_up(const std::string& bus) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  for (;;) {
    try {
      return std::make_unique<HubPort>(bus);
    } catch (const CanPortError&) {
      if (std::chrono::steady_clock::now() > deadline) throw;
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
  }
}

// Returns the exit status, or -1 if it did not exit normally within the timeout.
int wait_exit(pid_t pid, std::chrono::seconds timeout = std::chrono::seconds(10)) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  int status = 0;
  while (::waitpid(pid, &status, WNOHANG) == 0) {
    if (std::chrono::steady_clock::now() > deadline) {
      ::kill(pid, SIGKILL);
      ::waitpid(pid, &status, 0);
      return -1;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

void exchange_and_stop(const std::string& tag, int stop_signal) {
  const std::string bus = bus_name(tag);
  const pid_t hub = spawn_hub(bus);
  ASSERT_GT(hub, 0);
  auto a = connect_when_up(bus);
  auto b = connect_when_up(bus);
  a->set_recv_own(true);

  const can_frame x = frame(0x185, {0x37, 0x02, 0xC0, 0x1D, 0xFE, 0xFF, 0xD6, 0xFF});
  // b may not be accepted yet when a sends: resend until b hears it (the hub is another process).
  ReceivedFrame rb;
  bool heard = false;
  for (int attempt = 0; attempt < 50 && !heard; ++attempt) {
    ASSERT_TRUE(a->send(x).ok());
    heard = receive_within(*b, rb, std::chrono::milliseconds(100));
  }
  ASSERT_TRUE(heard);
  EXPECT_TRUE(same_bytes(rb.frame, x));
  EXPECT_FALSE(rb.own);
  ReceivedFrame ra;
  ASSERT_TRUE(receive_within(*a, ra));
  EXPECT_TRUE(ra.own);
  EXPECT_TRUE(same_bytes(ra.frame, x));

  const can_frame y = frame(0x205, {0x0F, 0x00});
  ASSERT_TRUE(b->send(y).ok());
  // a may still hold more echoes of its resends; skip them to reach y.
  do {
    ASSERT_TRUE(receive_within(*a, ra));
  } while (ra.own);
  EXPECT_TRUE(same_bytes(ra.frame, y));

  ASSERT_EQ(::kill(hub, stop_signal), 0);
  EXPECT_EQ(wait_exit(hub), 0);
  // The ports notice the hub has gone.
  ReceiveStatus s;
  do {
    s = a->receive(ra);
  } while (s.has_frame());
  EXPECT_EQ(s.result, ReceiveResult::error) << s.message();
}

TEST(HubProcess, ServesPortsAndExitsCleanlyOnSigterm) { exchange_and_stop("proc-term", SIGTERM); }

TEST(HubProcess, ServesPortsAndExitsCleanlyOnSigint) { exchange_and_stop("proc-int", SIGINT); }

TEST(HubProcess, RefusesABusAlreadyServed) {
  Hub in_process(bus_name("proc-taken"));
  const pid_t hub = spawn_hub(in_process.bus());
  ASSERT_GT(hub, 0);
  EXPECT_EQ(wait_exit(hub), 1);
}

TEST(HubProcess, RejectsMissingBusArgument) {
  const pid_t pid = ::fork();
  if (pid == 0) {
    ::execl(kHubProgram.c_str(), kHubProgram.c_str(), static_cast<char*>(nullptr));
    ::_exit(127);
  }
  EXPECT_EQ(wait_exit(pid), 2);
}

}  // namespace
}  // namespace torquelab::can
