#include "controllers/supervisor/lease_client.h"

#include <utility>

namespace torquelab::supervisor {

LeaseClient::LeaseClient(std::string requester, std::string request_channel, int64_t first_request_id,
                         double reply_timeout)
    : requester_(std::move(requester)),
      channel_(std::move(request_channel)),
      reply_timeout_(reply_timeout),
      next_id_(first_request_id) {}

bool LeaseClient::lease_is_ours() const {
  return heard_ && hal_lease_ != 0 && hal_holder_ == requester_ && hal_lease_ == lease_;
}

hal_request_t LeaseClient::request(int8_t kind, double now) {
  hal_request_t r{};
  r.request_id = ++next_id_;
  r.kind = kind;
  r.requester = requester_;
  r.lease = kind == hal_request_t::ACQUIRE ? 0 : lease_;
  pending_id_ = r.request_id;
  pending_since_ = now;
  echo_.reset();
  return r;
}

std::optional<hal_request_t> LeaseClient::enable(double now) {
  reason_.clear();
  if (lease_is_ours()) {
    state_ = State::kReadyToEnable;
    return std::nullopt;
  }
  state_ = State::kAcquiring;
  return request(hal_request_t::ACQUIRE, now);
}

hal_request_t LeaseClient::confirm_enable(double now) {
  state_ = State::kEnabling;
  commanding_ = true;
  return request(hal_request_t::ENABLE, now);
}

bool LeaseClient::stop() {
  state_ = State::kIdle;
  return std::exchange(commanding_, false);
}

LeaseClient::Event LeaseClient::on_status(const hal_status_t& s) {
  heard_ = true;
  hal_lease_ = s.lease;
  hal_holder_ = s.lease_holder;
  hal_reason_ = s.state_reason;
  if (pending_id_ != 0 && !echo_ && s.request_id == pending_id_) echo_ = Echo{bool(s.request_ok), s.request_message};
  const int8_t prev = std::exchange(prev_hal_state_, s.state);

  // While commanding: does the HAL still apply what we send? (While Enabling, commanding stops
  // but the ENABLE's own echo still decides how the enable ends, and says why.)
  Event event = Event::kNone;
  if (commanding_) {
    if (s.lease != lease_ || s.lease_holder != requester_) {
      commanding_ = false;
      if (state_ != State::kEnabling) state_ = State::kIdle;
      reason_ = "HAL lease lost (holder now '" + s.lease_holder + "'): stopped commanding; enable again";
      event = Event::kLeaseLost;
    }
    const bool left = s.state == hal_status_t::STATE_ESTOP || s.state == hal_status_t::STATE_FAULT ||
                      (s.state == hal_status_t::STATE_HOLD && prev == hal_status_t::STATE_ENABLED);
    if (event == Event::kNone && left) {
      commanding_ = false;
      if (state_ != State::kEnabling) state_ = State::kIdle;
      const char* what = s.state == hal_status_t::STATE_ESTOP   ? "e-stop"
                         : s.state == hal_status_t::STATE_FAULT ? "fault"
                                                                : "hold";
      reason_ = "HAL in " + std::string(what) + " (" + s.state_reason + "): stopped commanding" +
                (s.state == hal_status_t::STATE_HOLD ? "; enable again" : "");
      event = Event::kHalLeftEnabled;
    }
  }

  // The enable sequence, on its request's echo.
  if (state_ == State::kAcquiring && echo_) {
    if (!echo_->ok) {
      state_ = State::kIdle;
      reason_ = "HAL refused the lease: " + echo_->message;
    } else if (s.lease == 0) {
      state_ = State::kIdle;
      reason_ = "HAL granted no lease";
    } else {
      lease_ = s.lease;
      state_ = State::kReadyToEnable;
    }
  } else if (state_ == State::kEnabling && echo_) {
    if (!echo_->ok) {
      stop();
      reason_ = "HAL refused enable: " + echo_->message;
    } else if (!commanding_) {
      state_ = State::kIdle;  // granted, but the HAL applies our commands no more (reason_ says why)
    } else {
      state_ = State::kCommanding;
    }
  }
  return event;
}

std::string LeaseClient::why_not_commanding() const {
  if (!heard_) return "no status from the HAL (is torquelab-hal running, on this --prefix and LCM URL?)";
  const std::string why = hal_reason_.empty() ? "" : " (" + hal_reason_ + ")";
  switch (prev_hal_state_) {
    case hal_status_t::STATE_DISABLED: return "the arm is not enabled: `torquelab enable` first (it starts in hold)";
    case hal_status_t::STATE_HOLD: return "the HAL is in hold" + why + ": `torquelab enable` again first";
    case hal_status_t::STATE_FAULT: return "the HAL is in fault" + why + ": `torquelab reset`, then `torquelab enable`";
    case hal_status_t::STATE_ESTOP:
      return "the HAL is in e-stop" + why + ": `torquelab reset`, then `torquelab enable`";
    case hal_status_t::STATE_ENABLED:
      return "the HAL is enabled, but not for this supervisor (lease holder '" + hal_holder_ +
             "'): `torquelab enable` to take it over";
  }
  return "the arm is not enabled: `torquelab enable` first";
}

void LeaseClient::poll(double now) {
  if (!expired(now)) return;
  if (state_ == State::kAcquiring) {
    state_ = State::kIdle;
    reason_ = "no answer from the HAL on " + channel_ + " (is torquelab-hal running?)";
  } else if (state_ == State::kEnabling) {
    stop();
    reason_ = "no answer from the HAL to enable";
  }
}

}  // namespace torquelab::supervisor
