#include "hal/can/master/cia402_drive.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <stdexcept>

#include "hal/can/canopen/cob_id.h"
#include "hal/can/canopen/cst_units.h"
#include "hal/can/canopen/pdo.h"
#include "hal/can/master/cst_pdo.h"

namespace torquelab::can::master {

using canopen::DriveState;
using canopen::DriveTarget;

namespace {
void require(bool ok, const Cia402DriveConfig& c, const char* what, double value) {
  if (ok) return;
  char buf[200];
  std::snprintf(buf, sizeof buf, "CiA 402 drive '%s' (node %d): %s, got %g", c.name.c_str(), c.node, what, value);
  throw std::invalid_argument(buf);
}
}  // namespace

Cia402Drive::Cia402Drive(Cia402DriveConfig config) : config_(std::move(config)) {
  require(canopen::valid_node_id(config_.node), config_, "node-id must be 1..127", config_.node);
  require(config_.inc_per_rev > 0, config_, "encoder increments per revolution must be > 0", config_.inc_per_rev);
  require(config_.gear_ratio > 0, config_, "gear ratio must be > 0", config_.gear_ratio);
  require(config_.rated_torque_mNm > 0, config_, "rated torque [mNm] must be > 0", config_.rated_torque_mNm);
  require(config_.efficiency > 0 && config_.efficiency <= 1, config_, "gearbox efficiency must be in (0, 1]",
          config_.efficiency);
  require(config_.cycle_ns > 0, config_, "cycle period [ns] must be > 0", static_cast<double>(config_.cycle_ns));
  require(config_.velocity != Cia402DriveConfig::Velocity::TrackingObserver ||
              (std::isfinite(config_.observer_hz) && config_.observer_hz > 0 &&
               config_.observer_hz * static_cast<double>(config_.cycle_ns) * 1e-9 < 0.5),
          config_, "velocity observer bandwidth [Hz] must be > 0 and below half the cycle rate", config_.observer_hz);
  require(config_.fault_reset_hold_ns > 0, config_, "fault reset hold [ns] must be > 0",
          static_cast<double>(config_.fault_reset_hold_ns));
  stepper_ = canopen::ControlwordStepper(reset_hold_cycles());
}

int Cia402Drive::reset_hold_cycles() const {
  return static_cast<int>(
      std::max<int64_t>(1, (config_.fault_reset_hold_ns + config_.cycle_ns - 1) / config_.cycle_ns));
}

hal::DriveState Cia402Drive::state() const {
  if (latched_) return hal::DriveState::Fault;
  if (recovering_) return hal::DriveState::Disabled;
  switch (cia402_state()) {
    case DriveState::Fault:
    case DriveState::FaultReactionActive: return resetting_ > 0 ? hal::DriveState::Disabled : hal::DriveState::Fault;
    case DriveState::OperationEnabled: return hal::DriveState::Enabled;
    case DriveState::QuickStopActive: return hal::DriveState::QuickStop;
    default: return hal::DriveState::Disabled;
  }
}

int32_t Cia402Drive::fault_code() const {
  if (latched_) return latched_code_;
  if (state() == hal::DriveState::Fault) return last_emcy_code_ ? last_emcy_code_ : error_code_603F_;
  return 0;
}

std::string Cia402Drive::fault_message() const {
  if (latched_) return latched_message_;
  if (state() == hal::DriveState::Fault) {
    char buf[128];
    std::snprintf(buf, sizeof buf, "node %d: drive in %s (statusword 0x%04X, error code 0x%04X)", config_.node,
                  canopen::to_string(cia402_state()), statusword_, static_cast<unsigned>(fault_code()));
    return last_emcy_text_.empty() ? std::string(buf) : std::string(buf) + ", " + last_emcy_text_;
  }
  return {};
}

void Cia402Drive::enable() {
  latched_ = false;
  latched_code_ = 0;
  target_ = DriveTarget::OperationEnabled;
}
void Cia402Drive::reset_fault() {
  latched_ = false;
  latched_code_ = 0;
  target_ = DriveTarget::SwitchedOn;
  staged_permille_ = 0;
  residual_permille_ = 0;
  const DriveState s = cia402_state();
  resetting_ = (s == DriveState::Fault || s == DriveState::FaultReactionActive) ? reset_cycles() : 0;
}

void Cia402Drive::disable() {
  target_ = DriveTarget::SwitchedOn;
  staged_permille_ = 0;
  residual_permille_ = 0;
}
void Cia402Drive::quick_stop() {
  target_ = DriveTarget::QuickStop;
  staged_permille_ = 0;
  residual_permille_ = 0;
}

void Cia402Drive::write_torque(double torque) {
  const double tau_motor = torque / (config_.gear_ratio * config_.efficiency);
  if (!std::isfinite(tau_motor)) {
    staged_permille_ = 0;
    residual_permille_ = 0;
    return;
  }
  const double exact = tau_motor / (config_.rated_torque_mNm * 1e-3) * 1000.0 + residual_permille_;
  const double limit = std::min<double>(config_.max_torque_permille, 32767);
  const double t = std::clamp(std::round(exact), -limit, limit);
  residual_permille_ = std::abs(exact) <= limit ? exact - t : 0.0;  // no wind-up at the limit
  staged_permille_ = static_cast<int16_t>(t);
}

void Cia402Drive::set_bus_state(uint16_t last_controlword, uint16_t statusword) {
  stepper_.set_last(last_controlword);
  last_cw_ = last_controlword;
  statusword_ = statusword;
}

void Cia402Drive::observe(double q, int64_t sync_ns) {
  if (!observing_) {
    observing_ = true;
    observer_ = {q, 0, 0, sync_ns};
    observer_before_ = observer_;
    observed_last_q_ = q;
    return;
  }
  const double h = static_cast<double>(sync_ns - observer_.sync_ns) * 1e-9;
  if (h <= 0) return;
  observer_before_ = observer_;
  observed_last_q_ = q;
  const double p = std::exp(-2 * M_PI * config_.observer_hz * h), u = 1 - p;
  Observer& o = observer_;
  const double e = q - (o.q + h * o.qd + 0.5 * h * h * o.qdd);  // measured − predicted
  o.q += h * o.qd + 0.5 * h * h * o.qdd + (1 - p * p * p) * e;
  o.qd += h * o.qdd + 1.5 * u * u * (1 + p) / h * e;
  o.qdd += u * u * u / (h * h) * e;
  o.sync_ns = sync_ns;
}

void Cia402Drive::reattribute(int64_t sync_ns) {
  sample_sync_ns_ = sync_ns;
  if (config_.velocity == Cia402DriveConfig::Velocity::TrackingObserver) {
    if (observer_pending_) {  // the held sample, now with its SYNC
      observer_pending_ = false;
      observe(pending_q_, sync_ns);
    } else if (observing_ && observer_.sync_ns > sync_ns) {  // redo the last step at the right time
      observer_ = observer_before_;
      observe(observed_last_q_, sync_ns);
    }
    sample_.velocity = observer_.qd;
  }
  if (have_previous_) previous_h_ = static_cast<double>(sync_ns - previous_sync_ns_) * 1e-9;
}

bool Cia402Drive::on_tpdo(const can_frame& f, int64_t sync_ns, bool hold_velocity) {
  int64_t v[3];
  if (canopen::unpack_pdo(cst_tpdo1_layout(), f, v) != canopen::PdoStatus::Ok) return false;
  const auto in_fault = [](DriveState s) { return s == DriveState::Fault || s == DriveState::FaultReactionActive; };
  const bool was_fault = in_fault(cia402_state());
  statusword_ = static_cast<uint16_t>(v[0]);
  if (in_fault(cia402_state()) && !was_fault) {
    // Never reset a drive fault on our own: hold (quick stop keeps the fault, §8.1) until
    // enable() asks for the reset.
    fault_entered_ = true;
    target_ = DriveTarget::QuickStop;
    staged_permille_ = 0;
  }
  if (was_fault && !in_fault(cia402_state())) {
    last_emcy_code_ = 0;  // fault reset: the next fault reports its own code
    error_code_603F_ = 0;
    last_emcy_text_.clear();
    resetting_ = 0;
  }
  const double q =
      canopen::position_inc_to_rad(v[1], config_.inc_per_rev, config_.gear_ratio, config_.position_offset_inc);
  sample_.torque = canopen::torque_permille_to_Nm(static_cast<int32_t>(v[2]), config_.rated_torque_mNm) *
                   config_.gear_ratio * config_.efficiency;
  const double h1 = have_sample_ ? static_cast<double>(sync_ns - sample_sync_ns_) * 1e-9 : 0.0;
  if (have_sample_ && h1 <= 0) {  // the same SYNC answered again: position only
    sample_.position = q;
    return true;
  }
  const double h2 = previous_h_;
  if (config_.velocity == Cia402DriveConfig::Velocity::TrackingObserver) {
    // A held sample (its SYNC not known yet) is observed once reattribute() tells its SYNC, or,
    // if none did, at the SYNC it came with, before this one.
    if (observer_pending_) observe(pending_q_, pending_sync_ns_);
    observer_pending_ = hold_velocity;
    if (hold_velocity) {
      pending_q_ = q;
      pending_sync_ns_ = sync_ns;
    } else {
      observe(q, sync_ns);
    }
    sample_.velocity = observer_.qd;
  } else if (!have_sample_) {
    sample_.velocity = 0.0;
  } else if (hold_velocity) {
    // keep the last velocity: the interval is not known yet
  } else if (config_.velocity == Cia402DriveConfig::Velocity::SecondOrder && have_previous_ && h2 > 0) {
    sample_.velocity = (2 * h1 + h2) / (h1 * (h1 + h2)) * q - (h1 + h2) / (h1 * h2) * sample_.position +
                       h1 / (h2 * (h1 + h2)) * previous_q_;
  } else {
    sample_.velocity = (q - sample_.position) / h1;
  }
  have_previous_ = have_sample_;
  previous_q_ = sample_.position;
  previous_h_ = h1;
  previous_sync_ns_ = sample_sync_ns_;
  sample_.position = q;
  sample_sync_ns_ = sync_ns;
  have_sample_ = true;
  return true;
}

void Cia402Drive::on_emcy(const canopen::Emcy& e) {
  if (e.is_reset()) return;  // the error cleared on the drive; a latched fault stays until enable()
  last_emcy_code_ = e.error_code;
  char buf[200];
  std::snprintf(buf, sizeof buf, "node %d: EMCY 0x%04X %s (error register 0x%02X: %s)", config_.node, e.error_code,
                canopen::emcy_code_text(e.error_code), e.error_register,
                canopen::error_register_text(e.error_register).c_str());
  last_emcy_text_ = buf;
  latch_fault(e.error_code, buf);
}

void Cia402Drive::latch_fault(int32_t code, std::string message) {
  if (latched_) return;  // keep the first cause
  latched_ = true;
  latched_code_ = code;
  latched_message_ = std::move(message);
  target_ = DriveTarget::QuickStop;
  staged_permille_ = 0;
}

can_frame Cia402Drive::rpdo_frame() {
  if (resetting_ > 0) --resetting_;
  last_cw_ = stepper_.step(cia402_state(), target_);
  // The torque goes with the controlword that enables (0x000F from Switched on, transition 4):
  // the drive opens its brake on Operation enabled and applies 0x6071 at once, so the first
  // enabled cycle already holds the arm (the HAL stages g(q) then, hal/safety.h).
  const DriveState s = cia402_state();
  const bool enabling =
      s == DriveState::SwitchedOn && last_cw_ == canopen::controlword(canopen::DriveCommand::EnableOperation);
  const bool torque_on =
      !latched_ && target_ == DriveTarget::OperationEnabled && (s == DriveState::OperationEnabled || enabling);
  if (!torque_on) residual_permille_ = 0;  // nothing applied: nothing to carry
  can_frame r{};
  r.can_id = canopen::rpdo_id(1, config_.node);
  const int64_t v[2] = {last_cw_, torque_on ? staged_permille_ : 0};
  canopen::pack_pdo(cst_rpdo1_layout(), v, r);
  return r;
}

}  // namespace torquelab::can::master
