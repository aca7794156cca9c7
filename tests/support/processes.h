// Child processes for the tests that run the stack as processes (tests/tools): start one with
// its stdout discarded and killed if the test dies, stop it, reap what an early ASSERT leaves,
// run a command for its exit code and output.
#pragma once

#include <signal.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <string>
#include <vector>

namespace torquelab::testing {

/// Starts argv[0] (a path) with `argv`; its stdout goes to /dev/null, stderr to the test's. It
/// gets SIGKILL when the test process dies (a test that fails or times out leaves nothing behind).
inline pid_t spawn(std::vector<std::string> argv) {
  const pid_t pid = ::fork();
  if (pid == 0) {
    ::prctl(PR_SET_PDEATHSIG, SIGKILL);
    std::vector<char*> c;
    for (auto& a : argv) c.push_back(a.data());
    c.push_back(nullptr);
    std::freopen("/dev/null", "w", stdout);
    ::execv(c[0], c.data());
    ::_exit(127);
  }
  return pid;
}

/// Sends `sig`, waits for the process to end, sets pid to 0. Nothing if pid <= 0.
inline void kill_and_reap(pid_t& pid, int sig) {
  if (pid <= 0) return;
  ::kill(pid, sig);
  ::waitpid(pid, nullptr, 0);
  pid = 0;
}

/// Kills (SIGKILL) and reaps whatever is still running when a test ends early on an ASSERT.
struct Reaper {
  std::vector<pid_t*> pids;
  ~Reaper() {
    for (pid_t* p : pids) kill_and_reap(*p, SIGKILL);
  }
};

/// Runs `cmd` in a shell with stderr joined to stdout; returns its exit code (-1 if it did not
/// exit normally), its output in `out`.
inline int run_command(const std::string& cmd, std::string* out) {
  FILE* p = ::popen((cmd + " 2>&1").c_str(), "r");
  std::string text;
  char buf[512];
  while (std::fgets(buf, sizeof buf, p)) text += buf;
  const int rc = ::pclose(p);
  if (out) *out = text;
  return WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
}

}  // namespace torquelab::testing
