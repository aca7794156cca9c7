// <P>_SUPERVISOR_STATUS from the core's Status and what the LCM node knows (lease, commanding,
// the last request's answer, decode errors, a rival supervisor). A pure function: no LCM, no
// clock (utime is an argument).
#pragma once

#include <cstdint>
#include <string>

#include "controllers/supervisor/supervisor.h"
#include "lcmtypes/owner.h"
#include "torquelab/supervisor_status_t.hpp"

namespace torquelab::supervisor {

/// What the node adds to the core's Status.
struct NodeFacts {
  owner::Identity id;
  int64_t utime = 0;  // µs, wall clock
  std::string robot;
  bool commanding = false;
  int64_t lease = 0;
  std::string note;  // node-side reason (stale state, lease lost): the fallback reason if the core has none
  bool stale = false;
  Summary latency_us;  // state → command, this status period
  int64_t commands_published = 0;
  int64_t malformed_messages = 0;
  std::string last_error;
  int64_t request_id = 0;  // the last request answered
  bool request_ok = true;
  std::string request_message;
  int64_t request_utime = -1;
  int64_t other_owner_heard = 0;
  std::string other_owner;
};

supervisor_status_t encode_status(const Status& st, const NodeFacts& f);

}  // namespace torquelab::supervisor
