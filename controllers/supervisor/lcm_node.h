// The LCM side of torquelab-supervisor: a thin layer around the LCM-free core.
//
//   control thread  (own lcm::LCM)  <P>_JOINT_STATE, <P>_FT  →  Supervisor::cycle()  →  <P>_JOINT_COMMAND
//                   decodes into preallocated messages and encodes into a preallocated buffer
//   service thread  (own lcm::LCM)  <P>_SUPERVISOR_REQUEST, <P>_SETPOINT, <P>_HAL_STATUS  →
//                   Supervisor service calls, the HAL lease protocol (ACQUIRE → ENABLE),
//                   stale-state detection, <P>_SUPERVISOR_STATUS at status_rate
#pragma once

#include <atomic>
#include <string>

#include "controllers/supervisor/supervisor.h"

namespace torquelab::supervisor {

struct NodeOptions {
  std::string prefix = "ARM";
  std::string lcm_url;                 // "" = LCM default (LCM_DEFAULT_URL or udpm ttl=0)
  double status_rate = 20;             // Hz
  double stale_timeout = 0.1;          // s without a joint state → stale: stop commanding, hold
  double hal_reply_timeout = 2.0;      // s to wait for the HAL's request echo
};

class Node {
 public:
  Node(Supervisor& core, NodeOptions options);
  ~Node();
  /// Runs until `stop` becomes true (control thread inside, service loop in the caller).
  /// Throws std::runtime_error when LCM cannot be initialised at the URL.
  void run(const std::atomic<bool>& stop);

 private:
  struct Impl;
  Impl* impl_;
};

}  // namespace torquelab::supervisor
