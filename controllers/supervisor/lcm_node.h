// The LCM side of torquelab-supervisor: a thin layer around the LCM-free core.
//
//   control thread  (the one receiving lcm::LCM)  <P>_JOINT_STATE, <P>_FT  →  Supervisor::cycle()
//                   →  <P>_JOINT_COMMAND; decodes into preallocated messages and encodes into a
//                   preallocated buffer. <P>_SUPERVISOR_REQUEST, <P>_SETPOINT and <P>_HAL_STATUS
//                   are copied, undecoded, to the service thread's inbox.
//   service thread  (a publish-only lcm::LCM)  the inbox  →  Supervisor service calls, the HAL
//                   lease protocol (ACQUIRE → ENABLE), stale-state detection,
//                   <P>_SUPERVISOR_STATUS at status_rate
// One receiver, not two: LCM 1.3 gives each subscribed instance its own receive thread and
// every instance wakes for every message on the group, so a second receiver costs two more
// wake-ups per joint state, on the same cores as the control cycle.
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <string>

namespace lcm {
class LCM;
}

#include "controllers/supervisor/supervisor.h"

namespace torquelab::supervisor {

struct NodeOptions {
  std::string prefix = "ARM";
  std::string lcm_url;             // "" = LCM default (LCM_DEFAULT_URL or udpm ttl=0)
  double status_rate = 20;         // Hz
  double stale_timeout = 0.1;      // s without a joint state → stale: stop commanding, hold
  double hal_reply_timeout = 2.0;  // s to wait for the HAL's request echo
  int rt_priority = 0;             // SCHED_FIFO priority of the control thread (and its LCM
                                   // receive thread); 0 = ordinary scheduling. Below the HAL's 80.
};

class Node {
 public:
  Node(Supervisor& core, NodeOptions options);
  ~Node();
  /// Runs until `stop` becomes true (control thread inside, service loop in the caller).
  /// Throws std::runtime_error when LCM cannot be initialised at the URL.
  void run(const std::atomic<bool>& stop);

  /// In place of run(): one thread for the whole process (`torquelab experiment --in-process`,
  /// beside a cooperative HalLoop on the same memq:// instance). The node subscribes on `bus`
  /// and publishes there; `clock_ns` is the process's clock (the HAL's simulated time: the status
  /// rate, stale detection and request timeouts run on it); `pump` drains `bus` and says whether
  /// anything was delivered, so the HAL answers while a request waits for it.
  void attach(lcm::LCM& bus, std::function<int64_t()> clock_ns, std::function<bool()> pump);
  /// Attached: one control cycle on the newest state (if one came) and one round of service
  /// work (requests, set-points, statuses due). False when there was nothing to do.
  bool poll();
  /// Attached: <P>_SUPERVISOR_STATUS now.
  void publish_status();
  /// Attached, at the end: hands the HAL's lease back (as run() does when it stops).
  void detach();

 private:
  struct Impl;
  Impl* impl_;
};

}  // namespace torquelab::supervisor
