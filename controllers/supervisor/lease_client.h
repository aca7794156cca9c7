// The supervisor's side of the HAL's command lease (the HAL's side is hal/safety.h): acquire the
// lease, enable, command, and notice when commanding must stop because the HAL no longer applies
// what the supervisor sends. Pure decision logic, like hal/safety.h: no LCM, no clock (time is an
// argument, in seconds on any monotonic clock), no thread. The node (lcm_node.cpp) publishes the
// requests it returns, hands it every HAL status, and mirrors commanding() to the control thread.
//
//                    enable()                     echo ok, lease ≠ 0
//   ┌──────┐ ───────────────────▶ ┌───────────┐ ─────────────────────▶ ┌────────────────┐
//   │ Idle │  (ACQUIRE sent; or   │ Acquiring │                        │ ReadyToEnable  │
//   └──────┘   the lease is ours: └───────────┘                        └────────────────┘
//      ▲       straight to Ready)       │ refused, no lease, no echo           │ confirm_enable():
//      │◀───────────────────────────────┘ within reply_timeout                 │ ENABLE sent,
//      │                                                                       ▼ commanding from here
//      │  refused / no echo   ┌──────────┐           echo ok          ┌────────────┐
//      │◀──────────────────── │ Enabling │ ─────────────────────────▶ │ Commanding │
//      │                      └──────────┘                            └────────────┘
//      │◀──── stop(): disable, e-stop, reset, a rival supervisor, a stale state ──┘
//      │◀──── the HAL says so (on_status, while Enabling or Commanding; while Enabling the
//      │      ENABLE's echo still ends it: "HAL refused enable: …", or Idle with this reason):
//               - the lease is someone else's now (the HAL restarted, or granted it away);
//               - the HAL left ENABLED by itself: e-stop, fault, or hold (watchdog, a limit, its
//                 contact reflex). Hold counts only as a transition from ENABLED: a status sent
//                 before the HAL handled our ENABLE still says HOLD and must not undo it.
//
// Requests are answered by the HAL's status echoing their id (hal_status_t.request_id, _ok,
// _message); one request is outstanding at a time (request()).
#pragma once

#include <cstdint>
#include <optional>
#include <string>

#include "torquelab/hal_request_t.hpp"
#include "torquelab/hal_status_t.hpp"

namespace torquelab::supervisor {

class LeaseClient {
 public:
  enum class State { kIdle, kAcquiring, kReadyToEnable, kEnabling, kCommanding };
  /// What on_status() or poll() found.
  enum class Event {
    kNone,
    kLeaseLost,       // commanding stopped: the lease is no longer ours (reason())
    kHalLeftEnabled,  // commanding stopped: the HAL is in e-stop, fault or hold (reason())
  };
  /// The answer to the outstanding request.
  struct Echo {
    bool ok = false;
    std::string message;
  };

  /// `requester`: the name the HAL grants the lease to (stable across restarts, so a restarted
  /// supervisor gets its lease back). `request_channel`: named in the no-answer message.
  LeaseClient(std::string requester, std::string request_channel, int64_t first_request_id, double reply_timeout);

  /// Starts enabling (also when commanding already: enable again). The lease already ours (the
  /// newest status grants our lease to us): no request, state ReadyToEnable. Else: the ACQUIRE to
  /// publish, state Acquiring.
  std::optional<hal_request_t> enable(double now);
  /// ReadyToEnable → Enabling: the ENABLE to publish; commanding() is true from here, so the
  /// HAL's watchdog never sees a gap (its commands before ENABLE are rejected, not applied).
  hal_request_t confirm_enable(double now);
  /// Commanding off, back to Idle (the lease is kept). True if it was commanding. Also ends an
  /// enable that cannot go on (hold refused to start).
  bool stop();
  /// Forget the lease (after RELEASE).
  void drop_lease() { lease_ = 0; }

  /// A request of `kind` under the current lease (DISABLE, RELEASE, ESTOP, RESET, TARE), now the
  /// outstanding one.
  hal_request_t request(int8_t kind, double now);
  /// The outstanding request's echo, once a status carried it.
  const std::optional<Echo>& echo() const { return echo_; }
  /// No echo of the outstanding request within reply_timeout.
  bool expired(double now) const { return !echo_ && pending_id_ != 0 && now - pending_since_ > reply_timeout_; }

  /// Every HAL status, in order of arrival.
  Event on_status(const hal_status_t& s);
  /// Acquiring or Enabling with no echo within reply_timeout → Idle (reason()).
  void poll(double now);

  State state() const { return state_; }
  /// The control thread publishes commands: from confirm_enable() until an enable fails, stop(),
  /// or a status says the HAL applies them no more. (Enable while commanding keeps it on.)
  bool commanding() const { return commanding_; }
  int64_t lease() const { return lease_; }
  const std::string& requester() const { return requester_; }
  /// Why the last enable failed or commanding stopped, as the operator should read it.
  const std::string& reason() const { return reason_; }
  /// The newest HAL status's state (hal_status_t::STATE_*, -1 before any) and its reason.
  int8_t hal_state() const { return prev_hal_state_; }
  const std::string& hal_reason() const { return hal_reason_; }
  /// A status has been heard, and its lease is ours.
  bool lease_is_ours() const;
  /// Why nothing this supervisor computes reaches the drives now (call when not commanding), and
  /// what to type: "the HAL is disabled: enable first", "the HAL is in hold (watchdog …): enable
  /// again", a fault or e-stop: reset, then enable; no HAL status heard at all.
  std::string why_not_commanding() const;

 private:
  std::string requester_, channel_;
  double reply_timeout_;
  int64_t next_id_;
  State state_ = State::kIdle;
  bool commanding_ = false;
  int64_t lease_ = 0;
  std::string reason_;
  // the outstanding request
  int64_t pending_id_ = 0;
  double pending_since_ = 0;
  std::optional<Echo> echo_;
  // the newest status
  bool heard_ = false;
  int64_t hal_lease_ = 0;
  std::string hal_holder_;
  std::string hal_reason_;
  int8_t prev_hal_state_ = -1;
};

}  // namespace torquelab::supervisor
