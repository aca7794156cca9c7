#include "hal/can/canopen/cia402.h"

namespace torquelab::canopen {

const char* to_string(DriveState s) {
  switch (s) {
    case DriveState::NotReadyToSwitchOn: return "not ready to switch on";
    case DriveState::SwitchOnDisabled: return "switch on disabled";
    case DriveState::ReadyToSwitchOn: return "ready to switch on";
    case DriveState::SwitchedOn: return "switched on";
    case DriveState::OperationEnabled: return "operation enabled";
    case DriveState::QuickStopActive: return "quick stop active";
    case DriveState::FaultReactionActive: return "fault reaction active";
    case DriveState::Fault: return "fault";
    case DriveState::Unknown: return "unknown";
  }
  return "?";
}

DriveState decode_statusword(uint16_t sw) {
  switch (sw & 0x4F) {
    case 0x00: return DriveState::NotReadyToSwitchOn;
    case 0x40: return DriveState::SwitchOnDisabled;
    case 0x0F: return DriveState::FaultReactionActive;
    case 0x08: return DriveState::Fault;
  }
  switch (sw & 0x6F) {
    case 0x21: return DriveState::ReadyToSwitchOn;
    case 0x23: return DriveState::SwitchedOn;
    case 0x27: return DriveState::OperationEnabled;
    case 0x07: return DriveState::QuickStopActive;
  }
  return DriveState::Unknown;
}

uint16_t controlword(DriveCommand c) {
  switch (c) {
    case DriveCommand::Shutdown: return 0x0006;
    case DriveCommand::SwitchOn: return 0x0007;
    case DriveCommand::EnableOperation: return 0x000F;
    case DriveCommand::DisableOperation: return 0x0007;
    case DriveCommand::DisableVoltage: return 0x0000;
    case DriveCommand::QuickStop: return 0x0002;
    case DriveCommand::FaultReset: return 0x0080;
  }
  return 0x0000;
}

std::optional<uint16_t> controlword_for_transition(int number) {
  switch (number) {
    case 2:
    case 6:
    case 8: return controlword(DriveCommand::Shutdown);
    case 3: return controlword(DriveCommand::SwitchOn);
    case 4:
    case 16: return controlword(DriveCommand::EnableOperation);
    case 5: return controlword(DriveCommand::DisableOperation);
    case 7:
    case 9:
    case 10:
    case 12: return controlword(DriveCommand::DisableVoltage);
    case 11: return controlword(DriveCommand::QuickStop);
    case 15: return controlword(DriveCommand::FaultReset);
    default: return std::nullopt;
  }
}

uint16_t next_controlword(DriveState current, DriveTarget target, uint16_t last_sent, bool hold_reset) {
  if (target == DriveTarget::QuickStop) return controlword(DriveCommand::QuickStop);
  if (current == DriveState::Fault)
    return (last_sent & controlword_bits::kFaultReset) && !hold_reset ? controlword(DriveCommand::DisableVoltage)
                                                                      : controlword(DriveCommand::FaultReset);
  if (target == DriveTarget::SwitchOnDisabled) return controlword(DriveCommand::DisableVoltage);
  if (target == DriveTarget::SwitchedOn) {
    switch (current) {
      case DriveState::SwitchOnDisabled: return controlword(DriveCommand::Shutdown);
      case DriveState::ReadyToSwitchOn:
      case DriveState::SwitchedOn: return controlword(DriveCommand::SwitchOn);
      case DriveState::OperationEnabled: return controlword(DriveCommand::DisableOperation);  // transition 5
      default: return controlword(DriveCommand::DisableVoltage);  // quick stop active: 12, then 2, 3
    }
  }
  switch (current) {  // toward Operation enabled
    case DriveState::SwitchOnDisabled: return controlword(DriveCommand::Shutdown);
    case DriveState::ReadyToSwitchOn: return controlword(DriveCommand::SwitchOn);
    case DriveState::SwitchedOn:
    case DriveState::OperationEnabled: return controlword(DriveCommand::EnableOperation);
    default: return controlword(DriveCommand::DisableVoltage);
  }
}

uint16_t ControlwordStepper::step(DriveState current, DriveTarget target) {
  const bool in_reset = current == DriveState::Fault && target != DriveTarget::QuickStop;
  const bool hold = in_reset && (last_ & controlword_bits::kFaultReset) && held_ < hold_cycles_;
  last_ = next_controlword(current, target, last_, hold);
  held_ = in_reset && (last_ & controlword_bits::kFaultReset) ? held_ + 1 : 0;
  return last_;
}

}  // namespace torquelab::canopen
