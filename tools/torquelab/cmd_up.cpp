// `torquelab up --backend sim|can [--robot …] [--mode realtime|lockstep] [--can CAN.yaml]
// [--emulate]`: starts torquelab-hal and torquelab-supervisor, forwards Ctrl-C (SIGINT/SIGTERM)
// to both, and stops both when one exits. `--backend can --emulate` first starts
// torquelab-arm-emulator (the simulated arm's drives and F/T sensor on hub buses named as in
// can.yaml), waits until it serves every bus, and runs the HAL on those buses (--can-hub); the
// emulator runs in the HAL's --mode.
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cctype>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <future>
#include <thread>

#include <yaml-cpp/yaml.h>

#include <fstream>
#include <set>
#include <sstream>

#include "lcmtypes/owner.h"
#include "robots/description/install_paths.h"
#include "torquelab/args.h"
#include "torquelab/commands.h"

namespace torquelab::cli {
namespace {
namespace fs = std::filesystem;
volatile std::sig_atomic_t g_signal = 0;
void on_signal(int s) { g_signal = s; }

/// Finds a stack executable: next to this one, in the build tree around it, then on PATH.

pid_t spawn(const std::vector<std::string>& argv) {
  std::vector<char*> c;
  for (const auto& a : argv) c.push_back(const_cast<char*>(a.c_str()));
  c.push_back(nullptr);
  const pid_t pid = ::fork();
  if (pid < 0) throw std::runtime_error("fork failed: " + std::string(std::strerror(errno)));
  if (pid == 0) {
    ::execv(c[0], c.data());
    std::fprintf(stderr, "torquelab up: cannot run %s: %s\n", c[0], std::strerror(errno));
    ::_exit(127);
  }
  return pid;
}

void stop_child(pid_t pid, const char* name) {
  if (pid <= 0) return;
  ::kill(pid, SIGINT);
  for (int i = 0; i < 300; ++i) {  // 3 s to exit cleanly
    if (::waitpid(pid, nullptr, WNOHANG) == pid) return;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  std::fprintf(stderr, "torquelab up: %s did not stop, killing it\n", name);
  ::kill(pid, SIGKILL);
  ::waitpid(pid, nullptr, 0);
}

/// The bus names of a can.yaml (the HAL checks the rest of the file).
std::vector<std::string> can_buses(const std::string& file) {
  std::vector<std::string> names;
  try {
    const YAML::Node root = YAML::LoadFile(file);
    for (const auto& b : root["buses"]) names.push_back(b["name"].as<std::string>());
  } catch (const YAML::Exception& e) {
    throw UsageError{"--can: cannot read the bus names of '" + file + "': " + e.what()};
  }
  if (names.empty()) throw UsageError{"--can: '" + file + "' names no buses"};
  return names;
}

/// The hub buses being served (abstract AF_UNIX names "@torquelab-<bus>").
std::set<std::string> hub_buses() {
  std::ifstream in("/proc/net/unix");
  std::set<std::string> seen;
  for (std::string line; std::getline(in, line);) {
    const auto at = line.find("@torquelab-");
    if (at != std::string::npos) seen.insert(line.substr(at + 11));
  }
  return seen;
}

/// The hub namespace of an emulated stack: "<prefix>-<LCM port>" ("ARM-7667" on LCM's default),
/// "<prefix>-<scheme>" for another transport (memq).
std::string hub_namespace(const std::string& url_option, const std::string& prefix) {
  const char* env = std::getenv("LCM_DEFAULT_URL");
  const std::string url = !url_option.empty() ? url_option : env && *env ? env : "udpm://239.255.76.67:7667?ttl=0";
  const auto scheme = url.find("://");
  const std::string rest = scheme == std::string::npos ? url : url.substr(scheme + 3);
  const auto colon = rest.rfind(':');
  std::string port;
  if (colon != std::string::npos)
    for (size_t i = colon + 1; i < rest.size() && std::isdigit(static_cast<unsigned char>(rest[i])); ++i)
      port += rest[i];
  if (port.empty()) port = scheme == std::string::npos ? "lcm" : url.substr(0, scheme);
  return prefix + "-" + port;
}

/// The process serving hub bus `bus` ("pid N (name)"), from /proc/net/unix's socket inode and
/// the processes' open descriptors; "" if it cannot be told.
std::string hub_owner(const std::string& bus) {
  std::ifstream in("/proc/net/unix");
  std::string inode;
  for (std::string line; std::getline(in, line);) {
    const std::string name = "@torquelab-" + bus;
    if (line.size() < name.size() || line.compare(line.size() - name.size(), std::string::npos, name) != 0) continue;
    std::istringstream fields(line);
    std::string f;
    for (int i = 0; i < 7 && fields >> f; ++i) {
    }
    inode = f;  // Num RefCount Protocol Flags Type St Inode Path: the 7th field
    break;
  }
  if (inode.empty()) return "";
  const std::string target = "socket:[" + inode + "]";
  std::error_code ec;
  for (const auto& p : fs::directory_iterator("/proc", ec)) {
    const std::string pid = p.path().filename().string();
    if (pid.find_first_not_of("0123456789") != std::string::npos) continue;
    for (const auto& fd : fs::directory_iterator(p.path() / "fd", ec)) {
      std::error_code e2;
      if (fs::read_symlink(fd.path(), e2).string() != target) continue;
      std::ifstream comm(p.path() / "comm");
      std::string name;
      std::getline(comm, name);
      return "pid " + pid + " (" + name + ")";
    }
  }
  return "";
}

/// True when every bus has a hub listening.
bool hubs_listening(const std::vector<std::string>& buses) {
  const std::set<std::string> seen = hub_buses();
  for (const auto& b : buses)
    if (!seen.count(b)) return false;
  return true;
}

/// Before anything starts: another stack on this prefix and URL, or another emulator serving
/// these hub buses? Returns what was heard and what to do, "" if the bus is free.
std::string another_stack(const std::string& url, const std::string& prefix, const std::vector<std::string>& buses) {
  std::string heard;
  // Both listen at once (each its own LCM): one 0.3 s window, not two in a row, before every start.
  auto other_supervisor =
      std::async(std::launch::async, [&] { return owner::listen_for_supervisor(url, prefix, 0.3); });
  const std::string hal = owner::listen_for_hal(url, prefix, 0.3);
  if (!hal.empty()) heard += "\n  " + hal;
  const std::string sup = other_supervisor.get();
  if (!sup.empty()) heard += "\n  " + sup;
  const bool on_lcm = !heard.empty();
  const std::set<std::string> served = hub_buses();
  for (const auto& b : buses)
    if (served.count(b)) {
      const std::string owner = hub_owner(b);
      heard += "\n  hub bus '" + b + "' already served by " +
               (owner.empty() ? std::string("another torquelab-arm-emulator or torquelab-can-hub") : owner);
    }
  if (heard.empty()) return "";
  const std::string where = "prefix " + prefix + " on " + (url.empty() ? std::string("the default LCM URL") : url);
  return std::string(on_lcm ? "another stack is running on " + where : "this stack's emulated buses are taken") + ":" +
         heard +
         "\nStop it (Ctrl-C in its terminal, or kill the pid named), or start this one on another prefix "
         "(--prefix ARM2) or LCM port (--lcm-url 'udpm://239.255.76.67:7668?ttl=0'): an emulated stack's hub "
         "buses are named after both";
}

}  // namespace

std::filesystem::path find_program(const std::string& name) {
  std::error_code ec;
  const fs::path self = fs::read_symlink("/proc/self/exe", ec);
  if (!ec) {
    const fs::path here = self.parent_path(), build = here.parent_path();
    for (const fs::path& p : {here / name, build / "bin" / name, build / "hal" / name, build / "controllers" / name})
      if (fs::exists(p, ec)) return p;
  }
  if (const char* path = std::getenv("PATH")) {
    std::string s = path;
    for (size_t b = 0, e; b <= s.size(); b = e + 1) {
      e = s.find(':', b);
      if (e == std::string::npos) e = s.size();
      const fs::path p = fs::path(s.substr(b, e - b)) / name;
      if (fs::exists(p, ec)) return p;
    }
  }
  throw std::runtime_error("cannot find " + name + " (build it, or put it on PATH)");
}

int cmd_up(const Args& args) {
  const Options opt("up", args);
  const std::string backend = opt.require("backend");
  if (backend != "sim" && backend != "can") throw UsageError{"--backend: '" + backend + "' (expected sim or can)"};
  if (backend != "can" && (opt.get("can") || opt.flag("emulate")))
    throw UsageError{"--can / --emulate: only with --backend can"};
  // Resolved here (a relative path outside the working directory: the installed share/torquelab or
  // the source tree), so the HAL, the supervisor and the emulator get one absolute file.
  const std::string robot = install::data_file(opt.get("robot").value_or("robots/iiwa14/robot.yaml")).string();
  std::vector<std::string> hal = {find_program("torquelab-hal").string(), "--backend", backend, "--robot", robot};
  std::vector<std::string> emulator;
  std::vector<std::string> buses;
  if (backend == "can") {
    const std::string can =
        install::data_file(opt.get("can").value_or((fs::path(robot).parent_path() / "can.yaml").string())).string();
    hal.insert(hal.end(), {"--can", can});
    if (opt.flag("emulate")) {
      // The emulated buses of this stack: their own hub namespace, from the prefix and the LCM
      // port, so another stack on another port (a second user, a parallel test) has its own.
      const std::string ns = hub_namespace(opt.get("lcm-url").value_or(""), opt.get("prefix").value_or("ARM"));
      for (const std::string& b : can_buses(can)) buses.push_back(ns + "." + b);
      hal.insert(hal.end(), {"--can-hub", "--hub-namespace", ns});
      emulator = {find_program("torquelab-arm-emulator").string(),
                  "--robot",
                  robot,
                  "--can",
                  can,
                  "--mode",
                  opt.get("mode").value_or("realtime"),
                  "--hub-namespace",
                  ns};
    }
  }
  std::vector<std::string> sup = {find_program("torquelab-supervisor").string(), "--robot", robot};
  for (const char* o : {"prefix", "lcm-url"})
    if (auto v = opt.get(o)) {
      hal.insert(hal.end(), {std::string("--") + o, *v});
      sup.insert(sup.end(), {std::string("--") + o, *v});
    }
  for (const char* o : {"mode", "rate", "watchdog-ms"})
    if (auto v = opt.get(o)) hal.insert(hal.end(), {std::string("--") + o, *v});
  if (auto v = opt.get("plant")) {
    if (*v != "realistic" && *v != "ideal") throw UsageError{"--plant: '" + *v + "' (expected realistic or ideal)"};
    if (backend == "sim")
      hal.insert(hal.end(), {"--plant", *v});
    else if (!emulator.empty())
      emulator.insert(emulator.end(), {"--plant", *v});
    else
      throw UsageError{"--plant: only with --backend sim or --emulate (the real arm is what it is)"};
  }
  if (auto v = opt.get("seed")) {
    if (backend != "sim") throw UsageError{"--seed: only with --backend sim (the simulated sensor's noise)"};
    hal.insert(hal.end(), {"--seed", *v});
  }
  if (opt.flag("no-rt")) hal.push_back("--no-rt");
  if (auto v = opt.get("plugins")) sup.insert(sup.end(), {"--plugins", *v});
  // Lockstep: the plant (and so the joint state) may wait for a client between steps
  // (`torquelab experiment` holds it while it sends a request); that is not a stale state.
  if (opt.get("mode").value_or("realtime") == "lockstep") sup.insert(sup.end(), {"--stale-ms", "10000"});

  // One stack per arm: look before starting anything.
  if (const std::string other =
          another_stack(opt.get("lcm-url").value_or(""), opt.get("prefix").value_or("ARM"), buses);
      !other.empty()) {
    std::fprintf(stderr, "torquelab up: %s\n", other.c_str());
    return 2;
  }

  struct sigaction sa {};
  sa.sa_handler = on_signal;
  ::sigaction(SIGINT, &sa, nullptr);
  ::sigaction(SIGTERM, &sa, nullptr);
  pid_t emu_pid = 0;
  if (!emulator.empty()) {
    emu_pid = spawn(emulator);
    bool ready = false;
    for (int i = 0; i < 500 && !ready && !g_signal; ++i) {  // 10 s
      if (::waitpid(emu_pid, nullptr, WNOHANG) == emu_pid) {
        std::fprintf(stderr, "torquelab up: torquelab-arm-emulator exited before serving its buses\n");
        return 1;
      }
      ready = hubs_listening(buses);
      if (!ready) std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    if (!ready) {
      std::fprintf(stderr, "torquelab up: torquelab-arm-emulator does not serve its buses after 10 s\n");
      stop_child(emu_pid, "torquelab-arm-emulator");
      return 1;
    }
    std::fprintf(stderr, "torquelab up: torquelab-arm-emulator pid %d serves the buses\n", emu_pid);
  }
  const pid_t hal_pid = spawn(hal);
  const pid_t sup_pid = spawn(sup);
  std::fprintf(stderr, "torquelab up: torquelab-hal pid %d, torquelab-supervisor pid %d; Ctrl-C stops both\n", hal_pid,
               sup_pid);
  int rc = 0;
  pid_t hal_left = hal_pid, sup_left = sup_pid;
  while (!g_signal) {
    int status = 0;
    const pid_t done = ::waitpid(-1, &status, WNOHANG);
    if (emu_pid > 0 && done == emu_pid) {
      std::fprintf(stderr, "torquelab up: torquelab-arm-emulator exited; stopping the stack\n");
      emu_pid = 0;
      rc = 1;
      break;
    }
    if (done == hal_pid || done == sup_pid) {
      const char* who = done == hal_pid ? "torquelab-hal" : "torquelab-supervisor";
      std::fprintf(stderr, "torquelab up: %s exited (%s %d); stopping the other\n", who,
                   WIFEXITED(status) ? "status" : "signal", WIFEXITED(status) ? WEXITSTATUS(status) : WTERMSIG(status));
      (done == hal_pid ? hal_left : sup_left) = 0;
      rc = 1;
      break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  stop_child(sup_left, "torquelab-supervisor");  // supervisor first: the HAL then holds on its watchdog
  stop_child(hal_left, "torquelab-hal");
  stop_child(emu_pid, "torquelab-arm-emulator");  // the arm last: the HAL has disabled the drives
  return rc;
}

}  // namespace torquelab::cli
