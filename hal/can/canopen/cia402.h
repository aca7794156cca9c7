// CiA 402 drive state machine, master side (docs/canopen.md §8.1–8.3): statusword (0x6041)
// decode, the controlword (0x6040) of each command and transition, and a pure step function
// that walks a drive toward a target state, one controlword per cycle.
#pragma once

#include <cstdint>
#include <optional>

#include "hal/can/canopen/pdo.h"

namespace torquelab::canopen {

enum class DriveState : uint8_t {
  NotReadyToSwitchOn,
  SwitchOnDisabled,
  ReadyToSwitchOn,
  SwitchedOn,
  OperationEnabled,
  QuickStopActive,
  FaultReactionActive,
  Fault,
  Unknown,  // a bit pattern none of the eight states has (broken or non-402 device)
};
const char* to_string(DriveState s);

/// State from statusword bits 0–3, 5, 6 (masks 0x4F / 0x6F of §8.2).
DriveState decode_statusword(uint16_t statusword);

namespace statusword {
inline constexpr uint16_t kReadyToSwitchOn = 1u << 0, kSwitchedOn = 1u << 1, kOperationEnabled = 1u << 2,
                          kFault = 1u << 3, kVoltageEnabled = 1u << 4, kQuickStop = 1u << 5,  // 1 = NOT in quick stop
    kSwitchOnDisabled = 1u << 6, kWarning = 1u << 7, kRemote = 1u << 9, kTargetReached = 1u << 10,
                          kInternalLimit = 1u << 11,
                          kFollowsCommand = 1u << 12;  // CSx: target value is being used
}  // namespace statusword

/// Controlword commands (bits 7, 3, 2, 1, 0 of §8.1; bit 2 quick stop is active low).
enum class DriveCommand : uint8_t {
  Shutdown,          // 0x0006: transitions 2, 6, 8
  SwitchOn,          // 0x0007: 3
  EnableOperation,   // 0x000F: 4, 16 (and 3 then 4 from Ready to switch on)
  DisableOperation,  // 0x0007: 5
  DisableVoltage,    // 0x0000: 7, 9, 10, 12
  QuickStop,         // 0x0002: 7, 10, 11
  FaultReset,        // 0x0080, only after a frame with bit 7 = 0 (acts on the rising edge): 15
};
uint16_t controlword(DriveCommand c);

namespace controlword_bits {
inline constexpr uint16_t kSwitchOn = 1u << 0, kEnableVoltage = 1u << 1,
                          kQuickStop = 1u << 2,  // 0 = quick stop requested
    kEnableOperation = 1u << 3, kFaultReset = 1u << 7, kHalt = 1u << 8;
}  // namespace controlword_bits

/// The controlword that triggers transition `number` of §8.3, nullopt for the automatic
/// ones (0, 1, 13, 14) and for numbers outside 0..16. Where two commands trigger it (7, 10,
/// 12) the Disable voltage one is returned.
std::optional<uint16_t> controlword_for_transition(int number);

enum class DriveTarget : uint8_t {
  OperationEnabled,  // SOD → ready → switched on → enabled; faults are reset on the way
  SwitchedOn,        // powered, torque off, brake closed: SOD → ready → switched on, and from
                     // Operation enabled by Disable operation 0x0007 (transition 5: the drive
                     // stops per 0x605C and closes its brake); Quick stop active → SOD first
  SwitchOnDisabled,  // disable voltage (faults are reset too: Fault → SOD is transition 15)
  QuickStop,         // quick stop: ends in Quick stop active (0x605A = 5..8) or SOD
};

/// The controlword to send this cycle to move a drive in `current` one step toward
/// `target`; `last_sent` is the controlword of the previous cycle, needed for the
/// fault-reset rising edge (in Fault: 0x0080 when last_sent has bit 7 clear; when it is set,
/// 0x0080 again while `hold_reset`, else 0x0000 — a new edge next cycle).
/// Toward OperationEnabled, Quick stop active goes through Switch on disabled (transition
/// 12, not 16), so every enable passes the same steps as a cold start. States the master
/// cannot command (not ready, fault reaction, unknown) get 0x0000. Pure.
uint16_t next_controlword(DriveState current, DriveTarget target, uint16_t last_sent, bool hold_reset = false);

/// next_controlword with the fault reset held: CiA 402 transition 15 acts on the rising edge
/// of bit 7, but a drive may take a while to clear its fault and leave Fault only while the
/// bit is still set (python-canopen's reset_from_fault keeps 0x0080 and polls the statusword
/// for up to 0.4 s). So in Fault bit 7 is held for `reset_hold_cycles` cycles or until the
/// statusword leaves Fault, whichever comes first; still in Fault then, one 0x0000 and a new
/// edge. reset_hold_cycles = 1 is the plain pulse (0x0080, 0x0000, 0x0080, …). Pure state, no
/// clock: one step() per cycle.
class ControlwordStepper {
 public:
  explicit ControlwordStepper(int reset_hold_cycles = 1)
      : hold_cycles_(reset_hold_cycles < 1 ? 1 : reset_hold_cycles) {}
  uint16_t step(DriveState current, DriveTarget target);
  uint16_t last() const { return last_; }
  void set_last(uint16_t cw) {
    last_ = cw;
    held_ = (cw & 0x0080) ? 1 : 0;
  }
  int reset_hold_cycles() const { return hold_cycles_; }

 private:
  int hold_cycles_;
  int held_ = 0;  // frames of the current fault-reset pulse sent with bit 7 set
  uint16_t last_ = 0;
};

/// CiA 402 PDO mapping entries (§4).
namespace map402 {
inline constexpr PdoMapEntry kControlword{0x6040, 0, 16};
inline constexpr PdoMapEntry kStatusword{0x6041, 0, 16};
inline constexpr PdoMapEntry kModesOfOperation{0x6060, 0, 8};
inline constexpr PdoMapEntry kModesOfOperationDisplay{0x6061, 0, 8};
inline constexpr PdoMapEntry kTargetTorque{0x6071, 0, 16};
inline constexpr PdoMapEntry kTorqueActual{0x6077, 0, 16};
inline constexpr PdoMapEntry kPositionActual{0x6064, 0, 32};
inline constexpr PdoMapEntry kVelocityActual{0x606C, 0, 32};
inline constexpr PdoMapEntry kErrorCode{0x603F, 0, 16};
inline constexpr PdoMapEntry kTorqueOffset{0x60B2, 0, 16};
}  // namespace map402

/// Modes of operation (0x6060 / 0x6061, INTEGER8).
inline constexpr int8_t kModeCst = 10;

}  // namespace torquelab::canopen
