#include "hal/safety.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>

#include "robots/description/robot.h"

namespace torquelab::hal {

const char* to_string(HalState s) {
  switch (s) {
    case HalState::Disabled: return "disabled";
    case HalState::Enabled: return "enabled";
    case HalState::Hold: return "hold";
    case HalState::Fault: return "fault";
    case HalState::Estop: return "estop";
  }
  return "?";
}

const char* to_string(Rejection r) {
  switch (r) {
    case Rejection::None: return "accepted";
    case Rejection::JointCount: return "wrong joint count";
    case Rejection::NonFinite: return "non-finite torque";
    case Rejection::ForeignLease: return "foreign lease";
    case Rejection::NotEnabled: return "not enabled";
    case Rejection::Stale: return "stale state_seq";
  }
  return "?";
}

SafetyConfig SafetyConfig::from_robot(const RobotConfig& robot, double period, double watchdog_timeout,
                                      bool hold_by_torque, bool lockstep) {
  SafetyConfig c;
  const int n = robot.num_joints();
  for (int i = 0; i < n; ++i) {
    const JointLimits& j = robot.joints[i];
    c.joint_names.push_back(j.name);
    c.torque_limit.push_back(j.torque);
    c.velocity_limit.push_back(j.velocity);
    c.soft_min.push_back(j.position_min + robot.soft_limit_margin);
    c.soft_max.push_back(j.position_max - robot.soft_limit_margin);
    c.hold_damping.push_back(static_cast<int>(robot.damping.size()) == n ? robot.damping[i] : 10.0);
  }
  c.torque_rate_limit = robot.torque_rate_limit;
  if (robot.ft_limits.enabled) {
    const FtLimits& L = robot.ft_limits;
    c.contact_limit = {L.hal_force[0],  L.hal_force[1],  L.hal_force[2],
                       L.hal_torque[0], L.hal_torque[1], L.hal_torque[2]};
  }
  c.period = period;
  c.watchdog_timeout = watchdog_timeout;
  c.hold_by_torque = hold_by_torque;
  c.lockstep = lockstep;
  return c;
}

SafetyCore::SafetyCore(SafetyConfig config, GravitySource* gravity, uint64_t lease_seed)
    : cfg_(std::move(config)), gravity_(gravity), n_(cfg_.num_joints()) {
  lease_state_ =
      lease_seed ? lease_seed : static_cast<uint64_t>(std::chrono::steady_clock::now().time_since_epoch().count());
  for (auto* v : {&command_, &previous_, &desired_, &g_, &q_, &upper_, &lower_}) v->assign(n_, 0.0);
  upper_ = cfg_.soft_max;
  lower_ = cfg_.soft_min;
}

void SafetyCore::enter(HalState s, std::string reason) {
  state_ = s;
  reason_ = std::move(reason);
}

int64_t SafetyCore::new_lease() {
  // splitmix64: ids differ between grants and between HAL runs, never 0 or negative.
  uint64_t z = (lease_state_ += 0x9E3779B97F4A7C15ull);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  z ^= z >> 31;
  const int64_t id = static_cast<int64_t>(z & 0x7FFFFFFFFFFFFFFFull);
  return id == 0 ? 1 : id;
}

RequestResult SafetyCore::refuse(std::string message) {
  last_error_ = message;
  return {false, std::move(message)};
}

RequestResult SafetyCore::on_request(const RequestView& r, double now) {
  const bool latched = state_ == HalState::Estop || state_ == HalState::Fault;
  const std::string who = r.requester.empty() ? std::string("(anonymous)") : std::string(r.requester);
  switch (static_cast<RequestKind>(r.kind)) {
    case RequestKind::Acquire:
      if (lease_ != 0 && lease_holder_ != who) return refuse("acquire refused: lease held by '" + lease_holder_ + "'");
      if (lease_ == 0) {
        lease_ = new_lease();
        lease_holder_ = who;
      }
      return {true, "lease " + std::to_string(lease_) + " granted to '" + who + "'"};
    case RequestKind::Release:
      if (lease_ == 0 || r.lease != lease_)
        return refuse("release refused: lease " + std::to_string(r.lease) + " is not the current lease");
      lease_ = 0;
      lease_holder_.clear();
      if (state_ == HalState::Enabled) enter(HalState::Hold, "lease released while enabled");
      return {true, "lease released"};
    case RequestKind::Enable:
      if (latched) return refuse(std::string("enable refused: in ") + to_string(state_) + ", RESET first");
      // Before the lease: with two HALs on the channels, the other's lease is not ours either,
      // and "not the current lease" would say nothing of why.
      if (!other_owner_.empty() && now - other_owner_time_ < cfg_.other_owner_window)
        return refuse("enable refused: another HAL publishes on these channels (" + other_owner_ +
                      "): stop it, or run this one on another --prefix or LCM port");
      if (lease_ == 0 || r.lease != lease_)
        return refuse("enable refused: lease " + std::to_string(r.lease) +
                      " is not the current lease (ACQUIRE first, pass its id)");
      if (state_ != HalState::Enabled) {
        enter(HalState::Enabled, "enabled by '" + who + "'");
        have_command_ = false;
        limits_armed_ = false;
        last_command_time_ = now;
      }
      return {true, "enabled"};
    case RequestKind::Disable:
      if (latched) return refuse(std::string("disable refused: in ") + to_string(state_) + ", RESET first");
      enter(HalState::Disabled, "disabled by '" + who + "'");
      return {true, "disabled"};
    case RequestKind::Hold:
      if (latched) return refuse(std::string("hold refused: in ") + to_string(state_) + ", RESET first");
      enter(HalState::Hold, "hold requested by '" + who + "'");
      return {true, "holding"};
    case RequestKind::Estop:
      // The first e-stop names who stopped the arm; a second one (`torquelab estop` sends it to
      // the HAL, then the supervisor forwards its own) must not rename it.
      if (state_ == HalState::Estop) return {true, "already in e-stop (" + reason_ + "): hold until RESET"};
      enter(HalState::Estop, "e-stop by '" + who + "'");
      return {true, "e-stop: hold until RESET"};
    case RequestKind::Reset:
      if (!latched) return {true, std::string("nothing to reset (") + to_string(state_) + ")"};
      enter(HalState::Disabled, "reset by '" + who + "'");
      return {true, "reset: drives disabled, ENABLE to continue"};
    case RequestKind::Tare: return {true, "tare"};
  }
  return refuse("unknown request kind " + std::to_string(r.kind));
}

Rejection SafetyCore::on_command(const CommandView& c, double now) {
  Rejection why = Rejection::None;
  if (c.num_joints != n_ || static_cast<int>(c.torque.size()) != n_) {
    why = Rejection::JointCount;
  } else if (!std::all_of(c.torque.begin(), c.torque.end(), [](double t) { return std::isfinite(t); })) {
    why = Rejection::NonFinite;
  } else if (lease_ == 0 || c.lease != lease_) {
    why = Rejection::ForeignLease;
  } else if (state_ != HalState::Enabled) {
    why = Rejection::NotEnabled;
  } else if (c.state_seq < last_accepted_seq_ || c.state_seq > published_seq_ ||
             (cfg_.lockstep && c.state_seq != published_seq_)) {
    why = Rejection::Stale;
  }
  switch (why) {
    case Rejection::None:
      ++counters_.commands_accepted;
      std::copy(c.torque.begin(), c.torque.end(), command_.begin());
      have_command_ = true;
      last_accepted_seq_ = c.state_seq;
      last_command_time_ = now;
      return why;
    case Rejection::JointCount: ++counters_.rejected_joint_count; break;
    case Rejection::NonFinite: ++counters_.rejected_non_finite; break;
    case Rejection::ForeignLease: ++counters_.rejected_foreign_lease; break;
    case Rejection::NotEnabled: ++counters_.rejected_not_enabled; break;
    case Rejection::Stale: ++counters_.rejected_stale; break;
  }
  last_error_ = std::string("command rejected: ") + to_string(why);
  return why;
}

void SafetyCore::hold_torque(std::span<const JointSample> s, std::span<double> tau) {
  for (int i = 0; i < n_; ++i) q_[i] = s[i].position;
  if (gravity_) {
    gravity_->gravity(q_, g_);
  } else {
    std::fill(g_.begin(), g_.end(), 0.0);
  }
  for (int i = 0; i < n_; ++i) tau[i] = g_[i] - cfg_.hold_damping[i] * s[i].velocity;
}

bool SafetyCore::check_limits(std::span<const JointSample> s) {
  const double tol = cfg_.limit_recovery_tolerance;
  char buf[160];
  for (int i = 0; i < n_; ++i) {
    const double q = s[i].position;
    if (!limits_armed_) {  // first ENABLED cycle: a joint already outside may move back in
      upper_[i] = std::max(cfg_.soft_max[i], q + tol);
      lower_[i] = std::min(cfg_.soft_min[i], q - tol);
    } else {  // tighten as the joint moves back in; inside the soft range: the soft limit
      upper_[i] = q <= cfg_.soft_max[i] ? cfg_.soft_max[i] : std::min(upper_[i], q + tol);
      lower_[i] = q >= cfg_.soft_min[i] ? cfg_.soft_min[i] : std::max(lower_[i], q - tol);
    }
    const char* what = nullptr;
    double value = q, bound = 0;
    if (q > upper_[i]) {
      what = "soft position limit", bound = upper_[i];
    } else if (q < lower_[i]) {
      what = "soft position limit", bound = lower_[i];
    } else if (std::abs(s[i].velocity) > cfg_.velocity_limit[i]) {
      what = "velocity limit", value = s[i].velocity, bound = cfg_.velocity_limit[i];
    }
    if (what) {
      std::snprintf(buf, sizeof buf, "%s: %s at %.4f (bound %.4f)", what, cfg_.joint_names[i].c_str(), value, bound);
      limit_joint_ = cfg_.joint_names[i];
      ++counters_.limit_trips;
      enter(HalState::Hold, buf);
      limits_armed_ = true;
      return false;
    }
  }
  limits_armed_ = true;
  return true;
}

void SafetyCore::supervise(std::span<const JointSample> samples, std::span<const DriveState> drive_states, double now) {
  for (int i = 0; i < n_ && i < static_cast<int>(drive_states.size()); ++i) {
    if (drive_states[i] == DriveState::Fault && state_ != HalState::Fault && state_ != HalState::Estop) {
      enter(HalState::Fault, "drive fault: " + cfg_.joint_names[i]);
      break;
    }
  }
  if (state_ == HalState::Enabled && now - last_command_time_ > cfg_.watchdog_timeout) {
    char buf[96];
    std::snprintf(buf, sizeof buf, "watchdog: no command for %.1f ms", (now - last_command_time_) * 1e3);
    ++counters_.watchdog_trips;
    enter(HalState::Hold, buf);
  }
  if (state_ == HalState::Enabled && cfg_.max_sample_age > 0) {
    for (int i = 0; i < n_ && i < static_cast<int>(samples.size()); ++i) {
      if (samples[i].age_s <= cfg_.max_sample_age) continue;
      char buf[160];
      std::snprintf(buf, sizeof buf, "stale feedback: the sample of %s is %.1f ms old (limit %.1f ms)",
                    cfg_.joint_names[i].c_str(), samples[i].age_s * 1e3, cfg_.max_sample_age * 1e3);
      ++counters_.stale_feedback_trips;
      enter(HalState::Hold, buf);
      return;
    }
  }
  if (state_ == HalState::Enabled) check_limits(samples);
}

void SafetyCore::on_other_owner(std::string_view who, double now) {
  ++counters_.other_owner_heard;
  other_owner_.assign(who);
  other_owner_time_ = now;
  if (state_ == HalState::Enabled) enter(HalState::Hold, "another HAL on these channels: " + other_owner_);
}

void SafetyCore::check_sensor(FtStatus status) {
  if (status != FtStatus::Fault || state_ == HalState::Fault || state_ == HalState::Estop) return;
  enter(HalState::Fault, "F/T sensor fault");
}

void SafetyCore::check_contact(std::span<const double> contact, FtStatus status) {
  if (state_ != HalState::Enabled || cfg_.contact_limit.size() != 6) return;
  if (status == FtStatus::Saturated) {
    ++counters_.contact_trips;
    enter(HalState::Hold, "contact-force reflex (HAL): the F/T sensor is saturated");
    return;
  }
  if (status != FtStatus::Ok || contact.size() != 6) return;
  static const char* axis[] = {"fx", "fy", "fz", "tx", "ty", "tz"};
  for (int i = 0; i < 6; ++i)
    if (!(std::abs(contact[i]) <= cfg_.contact_limit[i])) {  // NaN trips too
      const char* unit = i < 3 ? "N" : "N*m";
      char buf[160];
      std::snprintf(buf, sizeof buf,
                    "contact-force reflex (HAL): %s = %.1f %s at the sensor exceeds the limit %.1f %s "
                    "(robot.yaml ft_limits.hal_%s)",
                    axis[i], contact[i], unit, cfg_.contact_limit[i], unit, i < 3 ? "force" : "torque");
      ++counters_.contact_trips;
      enter(HalState::Hold, buf);
      return;
    }
}

DriveMode SafetyCore::output(std::span<const JointSample> samples, std::span<double> tau_out) {
  DriveMode mode = DriveMode::Torque;
  switch (state_) {
    case HalState::Disabled:
      mode = DriveMode::Off;
      std::fill(desired_.begin(), desired_.end(), 0.0);
      break;
    case HalState::Enabled:
      if (have_command_) {
        std::copy(command_.begin(), command_.end(), desired_.begin());
      } else {
        hold_torque(samples, desired_);  // until the first command: hold, bumplessly
      }
      break;
    case HalState::Hold:
    case HalState::Fault:
    case HalState::Estop:
      if (!cfg_.hold_by_torque) {
        mode = DriveMode::QuickStop;
        std::fill(desired_.begin(), desired_.end(), 0.0);
      } else {
        hold_torque(samples, desired_);
      }
      break;
  }
  if (mode == DriveMode::Torque && torque_off_) {
    // Drives engaging after off/quick stop: the brakes held the arm, so the rate limit starts
    // from the holding torque g(q) — ramping up from zero would let the arm sag for ~60 ms —
    // saturated like every output (the rate limit steps from it, so it bounds the output).
    hold_torque(samples, previous_);
    for (int i = 0; i < n_; ++i) previous_[i] = std::clamp(previous_[i], -cfg_.torque_limit[i], cfg_.torque_limit[i]);
    torque_off_ = false;
  }
  if (mode != DriveMode::Torque) {
    torque_off_ = true;
    std::fill(previous_.begin(), previous_.end(), 0.0);
    std::fill(tau_out.begin(), tau_out.end(), 0.0);
    return mode;
  }
  const double max_step = cfg_.torque_rate_limit * cfg_.period;
  for (int i = 0; i < n_; ++i) {
    double t = desired_[i];
    const double lim = cfg_.torque_limit[i];
    if (t > lim || t < -lim) {
      t = std::clamp(t, -lim, lim);
      ++counters_.torque_saturations;
    }
    const double step = t - previous_[i];
    if (step > max_step || step < -max_step) {
      t = previous_[i] + std::clamp(step, -max_step, max_step);
      ++counters_.rate_limited;
    }
    tau_out[i] = previous_[i] = t;
  }
  return mode;
}

}  // namespace torquelab::hal
