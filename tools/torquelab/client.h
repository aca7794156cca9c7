// LCM client side of the CLI: send a request to torquelab-supervisor (or the HAL) and wait
// for its answer in the status (request_id echo).
#pragma once

#include <lcm/lcm-cpp.hpp>
#include <memory>
#include <optional>
#include <vector>
#include <string>

#include "torquelab/args.h"
#include "torquelab/hal_request_t.hpp"
#include "torquelab/hal_status_t.hpp"
#include "torquelab/setpoint_t.hpp"
#include "torquelab/supervisor_request_t.hpp"
#include "torquelab/supervisor_status_t.hpp"

namespace torquelab::cli {

/// The options every stack command takes (--prefix, --lcm-url, --timeout) and nothing else: the
/// command line of `enable`, say (cli_spec.cpp).
inline Options stack_options(const Args& args) { return Options("enable", args); }

/// The newest answer a Client of this process got or gave up on: the reply's message, or what was not
/// answered ("no reply from ..."). `torquelab experiment` names it as the reason a step was refused.
std::string last_reply();

/// The lockstep runner's gate move (hal_request_t RUN_TO to `steps`), its `n`-th request: the id is
/// n with this process's pid above, the requester "experiment:PID".
hal_request_t run_to_request(int64_t steps, int64_t n);

class Client {
 public:
  /// In a process that runs the stack itself (in_process.h), the client is on that stack's
  /// LCM instance, whatever --lcm-url says.
  explicit Client(const Options& opt);
  ~Client();
  Client(const Client&) = delete;
  Client& operator=(const Client&) = delete;
  const std::string& prefix() const { return prefix_; }

  /// Publishes `r` (request_id and utime filled in) and waits for the supervisor's reply.
  /// Prints the reply's message; returns 0 when granted, 1 when refused or no reply.
  int request(supervisor_request_t r);
  int request(setpoint_t sp);
  /// Same for a HAL request, answered in hal_status_t.
  int hal_request(int8_t kind);
  /// Publishes without waiting.
  void send(supervisor_request_t r);
  /// After a granted switch or reload to `controller`: waits until the blend into it has ended
  /// (the status shows it active, no blend in progress), within `blend_s` + the timeout. 0 when
  /// it is in control; 1, with the reason printed, when the blend ended elsewhere (a fallback to
  /// hold) or did not end in time.
  int wait_blend(const std::string& controller, double blend_s);

  /// Waits up to the timeout for the next status (supervisor; HAL when `with_hal`).
  std::optional<supervisor_status_t> next_status(double timeout_s);
  const std::optional<hal_status_t>& hal_status() const { return hal_; }
  /// The newest supervisor status (after request(): the one that carried the reply).
  const std::optional<supervisor_status_t>& last_status() const { return status_; }

 private:
  int wait_reply(int64_t id, const char* what);
  void on_status(const lcm::ReceiveBuffer*, const std::string&, const supervisor_status_t* m);
  void on_hal(const lcm::ReceiveBuffer*, const std::string&, const hal_status_t* m);
  int64_t new_id();

  std::string prefix_;
  double timeout_;
  std::unique_ptr<lcm::LCM> own_;  // its own instance, unless in process
  lcm::LCM* lcm_;
  std::vector<lcm::Subscription*> subs_;
  std::optional<supervisor_status_t> status_;
  std::optional<hal_status_t> hal_;
  int64_t status_count_ = 0;
};

}  // namespace torquelab::cli
