#include "hal/can/canopen/cia402_slave.h"

#include <algorithm>

namespace torquelab::canopen {
namespace {

enum class Cmd { DisableVoltage, QuickStop, Shutdown, SwitchOn, EnableOperation, None };

// Bits 3, 2, 1, 0 of §8.1 (bit 7 is handled as an edge, bits 4–15 have no state function).
Cmd command_of(uint16_t cw) {
  const bool so = cw & 0x1, ev = cw & 0x2, qs = cw & 0x4, eo = cw & 0x8;
  if (!ev) return Cmd::DisableVoltage;
  if (!qs) return Cmd::QuickStop;
  if (!so) return Cmd::Shutdown;
  return eo ? Cmd::EnableOperation : Cmd::SwitchOn;
}

}  // namespace

void Cia402Slave::go(DriveState to, int transition) {
  state_ = to;
  if (n_transitions_ < transitions_.size()) transitions_[n_transitions_++] = transition;
}

uint16_t Cia402Slave::step(uint16_t cw) {
  n_transitions_ = 0;
  const bool reset_edge = (cw & 0x80) && !(previous_cw_ & 0x80);
  // Bit 7 held since a rising edge seen in Fault (an edge in any other state does not count).
  reset_held_ = state_ != DriveState::Fault ? 0
                : reset_edge                ? 1
                                            : ((cw & 0x80) && reset_held_ > 0 ? reset_held_ + 1 : 0);
  previous_cw_ = cw;
  const Cmd c = command_of(cw);
  using S = DriveState;
  switch (state_) {
    case S::NotReadyToSwitchOn: go(S::SwitchOnDisabled, 1); break;
    case S::SwitchOnDisabled:
      if (c == Cmd::Shutdown) go(S::ReadyToSwitchOn, 2);
      break;
    case S::ReadyToSwitchOn:
      if (c == Cmd::SwitchOn)
        go(S::SwitchedOn, 3);
      else if (c == Cmd::EnableOperation) {
        go(S::SwitchedOn, 3);
        go(S::OperationEnabled, 4);
      } else if (c == Cmd::DisableVoltage || c == Cmd::QuickStop)
        go(S::SwitchOnDisabled, 7);
      break;
    case S::SwitchedOn:
      if (c == Cmd::EnableOperation)
        go(S::OperationEnabled, 4);
      else if (c == Cmd::Shutdown)
        go(S::ReadyToSwitchOn, 6);
      else if (c == Cmd::DisableVoltage || c == Cmd::QuickStop)
        go(S::SwitchOnDisabled, 10);
      break;
    case S::OperationEnabled:
      if (c == Cmd::SwitchOn)
        go(S::SwitchedOn, 5);
      else if (c == Cmd::Shutdown)
        go(S::ReadyToSwitchOn, 8);
      else if (c == Cmd::DisableVoltage)
        go(S::SwitchOnDisabled, 9);
      else if (c == Cmd::QuickStop) {
        go(S::QuickStopActive, 11);
        ramp_left_ = options_.quick_stop_steps < 1 ? 1 : options_.quick_stop_steps;
      }
      break;
    case S::QuickStopActive:
      if (c == Cmd::DisableVoltage)
        go(S::SwitchOnDisabled, 12);
      else if (options_.quick_stop_option >= 5) {
        if (c == Cmd::EnableOperation) go(S::OperationEnabled, 16);
      } else if (--ramp_left_ <= 0) {
        go(S::SwitchOnDisabled, 12);
      }
      break;
    case S::FaultReactionActive: go(S::Fault, 14); break;
    case S::Fault:
      if (reset_held_ >= std::max(1, options_.fault_reset_hold_steps) && !fault_condition_) go(S::SwitchOnDisabled, 15);
      break;
    case S::Unknown: break;
  }
  return statusword();
}

void Cia402Slave::local_quick_stop() {
  n_transitions_ = 0;
  using S = DriveState;
  if (state_ == S::OperationEnabled) {
    go(S::QuickStopActive, 11);
    ramp_left_ = options_.quick_stop_steps < 1 ? 1 : options_.quick_stop_steps;
  } else if (state_ == S::ReadyToSwitchOn) {
    go(S::SwitchOnDisabled, 7);
  } else if (state_ == S::SwitchedOn) {
    go(S::SwitchOnDisabled, 10);
  }
}

void Cia402Slave::local_disable_voltage() {
  n_transitions_ = 0;
  using S = DriveState;
  switch (state_) {
    case S::ReadyToSwitchOn: go(S::SwitchOnDisabled, 7); break;
    case S::SwitchedOn: go(S::SwitchOnDisabled, 10); break;
    case S::OperationEnabled: go(S::SwitchOnDisabled, 9); break;
    case S::QuickStopActive: go(S::SwitchOnDisabled, 12); break;
    default: break;
  }
}

void Cia402Slave::inject_fault(uint16_t error_code, bool persists) {
  n_transitions_ = 0;
  error_code_ = error_code;
  fault_condition_ = persists;
  go(DriveState::FaultReactionActive, 13);
}

uint16_t Cia402Slave::statusword() const {
  switch (state_) {
    case DriveState::NotReadyToSwitchOn: return 0x0000;
    case DriveState::SwitchOnDisabled: return 0x0250;
    case DriveState::ReadyToSwitchOn: return 0x0231;
    case DriveState::SwitchedOn: return 0x0233;
    case DriveState::OperationEnabled: return 0x1237;
    case DriveState::QuickStopActive: return 0x0217;
    case DriveState::FaultReactionActive: return 0x021F;
    case DriveState::Fault: return 0x0218;
    case DriveState::Unknown: return 0x0000;
  }
  return 0x0000;
}

}  // namespace torquelab::canopen
