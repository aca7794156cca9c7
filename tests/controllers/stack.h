// End-to-end test rig: the real torquelab-hal (sim backend, lockstep) and the real
// torquelab-supervisor as child processes on a private LCM port, driven and recorded over
// LCM exactly as a user's tools would. Everything a test asserts comes from the recorded
// channels (joint states, F/T, commands, statuses), never from inside the processes.
#pragma once

#include <lcm/lcm-cpp.hpp>
#include <fcntl.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <filesystem>
#include <mutex>
#include <optional>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "lcmtypes/channels.h"
#include "torquelab/hal_status_t.hpp"
#include "torquelab/joint_command_t.hpp"
#include "torquelab/joint_state_t.hpp"
#include "torquelab/setpoint_t.hpp"
#include "torquelab/supervisor_request_t.hpp"
#include "torquelab/supervisor_status_t.hpp"
#include "torquelab/wrench_t.hpp"

extern char** environ;

namespace torquelab::testing {

struct StateSample {
  double t;  // s, HAL time
  int64_t seq;
  std::vector<double> q, qd, tau;  // tau = torque the HAL applied
  int8_t hal_state = 0;            // hal_status_t.STATE_* when it was published
};
struct WrenchSample {
  double t;
  int64_t seq;
  double f[3], m[3];
};
struct CommandSample {
  int64_t state_seq;
  std::vector<double> tau;
};

class Stack {
 public:
  /// Starts HAL + supervisor for `robot` (path relative to the source tree) on udpm port `port`.
  /// `record` = false: listen to the status channels only, not to the 1 kHz streams (a
  /// benchmark that should not add an observer to the path it measures).
  /// `sup_extra`: more torquelab-supervisor arguments (e.g. {"--no-rt"}).
  /// `emulated_can`: the HAL on the CAN backend over the emulated arm (robot's can.yaml), the
  /// three started by `torquelab up --backend can --emulate` as one process (its log: up.log).
  /// `plant`: the simulated arm, `ideal` (the closed-form claims) or `realistic` (the robot file's
  /// sensor, drive and friction effects: torquelab-hal --plant).
  Stack(const std::string& robot, int port, const std::string& hal_mode = "lockstep", bool record = true,
        const std::vector<std::string>& sup_extra = {}, bool emulated_can = false,
        const std::string& plant = "ideal")
      : url_("udpm://239.255.76.67:" + std::to_string(port) + "?ttl=0"), lcm_(url_) {
    if (!lcm_.good()) throw std::runtime_error("LCM init failed on " + url_);
    const std::string src = TORQUELAB_SOURCE_DIR, bin = TORQUELAB_BINARY_DIR;
    const std::string robot_yaml = robot[0] == '/' ? robot : src + "/" + robot;
    log_dir_ = std::filesystem::temp_directory_path() /
               ("torquelab_stack_" + std::to_string(getpid()) + "_" + std::to_string(port));
    std::filesystem::create_directories(log_dir_);
    if (record) {
      lcm_.subscribe(channels::joint_state("ARM"), &Stack::on_state, this);
      lcm_.subscribe(channels::ft("ARM"), &Stack::on_ft, this);
      lcm_.subscribe(channels::joint_command("ARM"), &Stack::on_command, this);
    }
    lcm_.subscribe(channels::supervisor_status("ARM"), &Stack::on_sup_status, this);
    lcm_.subscribe(channels::hal_status("ARM"), &Stack::on_hal_status, this);
    running_ = true;
    thread_ = std::thread([this] {
      while (running_) lcm_.handleTimeout(20);
    });
    // Lockstep: simulated time stands still while the HAL waits, so the wall-clock bounds
    // (HAL watchdog 20 ms, supervisor stale state 100 ms, 3 consecutive deadline overruns) say
    // nothing about the control claims these tests check; on a loaded 2-core host a descheduled
    // process trips them (seen: one watchdog trip in the switching run, one stale-state
    // fallback). Widened here so a trip means a real stall; tests/hal covers the bounds.
    std::vector<std::string> hal_args = {
        bin + "/bin/torquelab-hal", "--backend", "sim", "--robot", robot_yaml, "--mode", hal_mode, "--lcm-url", url_,
        "--plant", plant};
    std::vector<std::string> sup_args = {
        bin + "/bin/torquelab-supervisor", "--robot", robot_yaml, "--plugins", bin + "/plugins", "--lcm-url", url_};
    if (hal_mode == "lockstep") {
      hal_args.insert(hal_args.end(), {"--watchdog-ms", "250"});
      sup_args.insert(sup_args.end(), {"--stale-ms", "500", "--max-overruns", "50"});
    }
    sup_args.insert(sup_args.end(), sup_extra.begin(), sup_extra.end());
    if (emulated_can) {
      if (!sup_extra.empty()) throw std::invalid_argument("Stack: supervisor arguments with emulated_can");
      std::vector<std::string> up = {bin + "/bin/torquelab", "up", "--backend", "can", "--emulate", "--mode", hal_mode, "--robot",
                    robot_yaml, "--plugins", bin + "/plugins", "--lcm-url", url_, "--plant", plant};
      if (hal_mode == "lockstep") up.insert(up.end(), {"--watchdog-ms", "250"});
      hal_ = spawn(up, log_dir_ / "up.log");
      wait_for([&] { return last_sup_.has_value() && last_hal_.has_value(); }, 30.0, "HAL and supervisor status");
      return;
    }
    hal_ = spawn(hal_args, log_dir_ / "hal.log");
    sup_ = spawn(sup_args, log_dir_ / "supervisor.log");
    wait_for([&] { return last_sup_.has_value() && last_hal_.has_value(); }, 20.0, "HAL and supervisor status");
  }

  ~Stack() {
    for (pid_t p : {sup_, hal_})
      if (p > 0) kill(p, SIGTERM);
    for (pid_t p : {sup_, hal_})
      if (p > 0) waitpid(p, nullptr, 0);
    running_ = false;
    thread_.join();
  }

  struct Reply {
    bool ok;
    std::string message;
    double t = -1;  // s, HAL time of the cycle it took effect in (supervisor_status_t.request_utime), -1: none
  };

  Reply request(int8_t kind, const std::string& controller = "", double blend = -1, const std::string& param = "",
                double value = 0, const std::string& path = "") {
    supervisor_request_t r{};
    r.request_id = ++next_id_;
    r.kind = kind;
    r.controller = controller;
    r.path = path;
    r.blend_time = blend;
    r.param_name = param;
    r.param_value = value;
    lcm_.publish(channels::supervisor_request("ARM"), &r);
    return await(r.request_id);
  }
  Reply enable() { return request(supervisor_request_t::ENABLE); }
  Reply switch_to(const std::string& name, double blend = -1) {
    return request(supervisor_request_t::SWITCH, name, blend);
  }
  Reply param(const std::string& c, const std::string& k, double v) {
    return request(supervisor_request_t::SET_PARAM, c, -1, k, v);
  }
  Reply goal(int8_t kind, const std::vector<double>& values, double duration, int8_t mask = 0) {
    setpoint_t s{};
    s.request_id = ++next_id_;
    s.kind = kind;
    s.duration = duration;
    s.num_values = static_cast<int32_t>(values.size());
    s.values = values;
    s.force_mask = mask;
    lcm_.publish(channels::setpoint("ARM"), &s);
    return await(s.request_id);
  }

  /// Blocks until the HAL has published a state at or after HAL time t (s).
  void run_until(double t, double wall_timeout = 120) {
    wait_for([&] { return !states_.empty() && states_.back().t >= t; }, wall_timeout, "HAL time");
  }
  double now() {
    std::lock_guard<std::mutex> l(m_);
    return states_.empty() ? 0 : states_.back().t;
  }
  std::vector<StateSample> states() {
    std::lock_guard<std::mutex> l(m_);
    return states_;
  }
  std::vector<WrenchSample> wrenches() {
    std::lock_guard<std::mutex> l(m_);
    return wrenches_;
  }
  std::vector<CommandSample> commands() {
    std::lock_guard<std::mutex> l(m_);
    return commands_;
  }
  supervisor_status_t supervisor_status() {
    std::lock_guard<std::mutex> l(m_);
    return *last_sup_;
  }
  hal_status_t hal_status() {
    std::lock_guard<std::mutex> l(m_);
    return *last_hal_;
  }
  std::string logs() const {
    std::string out;
    for (const char* f : {"hal.log", "supervisor.log", "up.log"}) {
      std::FILE* p = std::fopen((log_dir_ / f).c_str(), "r");
      if (!p) continue;
      char buf[4096];
      out += std::string("---- ") + f + "\n";
      while (size_t n = std::fread(buf, 1, sizeof buf, p)) out.append(buf, n);
      std::fclose(p);
    }
    return out;
  }

 private:
  // The child gets SIGKILL when the test process dies (PR_SET_PDEATHSIG): a test that crashes
  // leaves no HAL or supervisor behind. Before, one from a crashed run kept 70 % of a core busy
  // for the next 40 minutes, through a whole CI build.
  static pid_t spawn(const std::vector<std::string>& argv, const std::filesystem::path& log) {
    std::vector<char*> args;
    for (const auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
    args.push_back(nullptr);
    const pid_t parent = ::getpid();
    const pid_t pid = ::fork();
    if (pid < 0) throw std::runtime_error("cannot start " + argv[0]);
    if (pid == 0) {
      ::prctl(PR_SET_PDEATHSIG, SIGKILL);
      if (::getppid() != parent) ::_exit(127);  // the parent died before prctl
      const int fd = ::open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
      if (fd >= 0) {
        ::dup2(fd, 1);
        ::dup2(fd, 2);
        ::close(fd);
      }
      ::execv(args[0], args.data());
      ::_exit(127);
    }
    return pid;
  }

  template <typename Pred>
  void wait_for(Pred pred, double timeout, const char* what) {
    std::unique_lock<std::mutex> l(m_);
    if (!cv_.wait_for(l, std::chrono::duration<double>(timeout), pred)) {
      l.unlock();
      throw std::runtime_error(std::string("timed out waiting for ") + what + "\n" + logs());
    }
  }

  Reply await(int64_t id) {
    Reply r{false, "no reply"};
    wait_for([&] { return last_sup_ && last_sup_->request_id == id; }, 10.0, "supervisor reply");
    std::lock_guard<std::mutex> l(m_);
    r = {bool(last_sup_->request_ok), last_sup_->request_message,
         last_sup_->request_utime >= 0 ? last_sup_->request_utime * 1e-6 : -1.0};
    return r;
  }

  void on_state(const lcm::ReceiveBuffer*, const std::string&, const joint_state_t* m) {
    std::lock_guard<std::mutex> l(m_);
    states_.push_back({m->utime * 1e-6, m->seq, m->position, m->velocity, m->torque_applied, m->hal_state});
    cv_.notify_all();
  }
  void on_ft(const lcm::ReceiveBuffer*, const std::string&, const wrench_t* m) {
    std::lock_guard<std::mutex> l(m_);
    wrenches_.push_back(
        {m->utime * 1e-6, m->seq, {m->force[0], m->force[1], m->force[2]}, {m->torque[0], m->torque[1], m->torque[2]}});
  }
  void on_command(const lcm::ReceiveBuffer*, const std::string&, const joint_command_t* m) {
    std::lock_guard<std::mutex> l(m_);
    commands_.push_back({m->state_seq, m->torque});
  }
  void on_sup_status(const lcm::ReceiveBuffer*, const std::string&, const supervisor_status_t* m) {
    std::lock_guard<std::mutex> l(m_);
    last_sup_ = *m;
    cv_.notify_all();
  }
  void on_hal_status(const lcm::ReceiveBuffer*, const std::string&, const hal_status_t* m) {
    std::lock_guard<std::mutex> l(m_);
    last_hal_ = *m;
    cv_.notify_all();
  }

  std::string url_;
  lcm::LCM lcm_;
  std::filesystem::path log_dir_;
  std::thread thread_;
  std::atomic<bool> running_{false};
  pid_t hal_ = -1, sup_ = -1;
  int64_t next_id_ = 1000;
  std::mutex m_;
  std::condition_variable cv_;
  std::vector<StateSample> states_;
  std::vector<WrenchSample> wrenches_;
  std::vector<CommandSample> commands_;
  std::optional<supervisor_status_t> last_sup_;
  std::optional<hal_status_t> last_hal_;
};

}  // namespace torquelab::testing
