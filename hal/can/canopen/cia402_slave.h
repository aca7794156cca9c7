// A minimal simulated CiA 402 drive state machine (slave side of docs/canopen.md §8.1–8.3),
// for tests and for the drive emulator: takes the controlword latched at a SYNC, produces the
// statusword. No OD, no timing, no motion: the emulator adds those around it.
//
// Statuswords are the §8.2 examples: not ready 0x0000, switch on disabled 0x0250, ready
// 0x0231, switched on 0x0233, operation enabled 0x1237 (bit 12: CST target followed), quick
// stop active 0x0217, fault reaction active 0x021F, fault 0x0218.
#pragma once

#include <array>
#include <cstdint>
#include <span>

#include "hal/can/canopen/cia402.h"

namespace torquelab::canopen {

class Cia402Slave {
 public:
  struct Options {
    /// 0x605A quick-stop option: 0..4 → the stop ends in Switch on disabled (transition 12),
    /// 5..8 → the drive stays in Quick stop active until Enable operation (16) or Disable voltage.
    int quick_stop_option = 2;
    /// Steps the quick-stop ramp takes before transition 12 (options 0..4); ≥ 1, so Quick stop
    /// active is visible in at least one statusword.
    int quick_stop_steps = 1;
    /// Steps (SYNCs) bit 7 must stay set, counting the one with the rising edge, before the
    /// fault reset takes effect (transition 15). 1 = the edge alone (CiA 402's minimum); some
    /// drives clear a fault only while the bit is held for a few ms.
    int fault_reset_hold_steps = 1;
  };

  Cia402Slave() : Cia402Slave(Options{}) {}
  /// Starts in Not ready to switch on (after transition 0); the first step does transition 1.
  explicit Cia402Slave(Options options) : options_(options) {}

  /// Applies one controlword (one SYNC), returns the new statusword. Fault reset acts only
  /// on a 0 → 1 edge of bit 7 relative to the previous step's controlword.
  uint16_t step(uint16_t controlword);

  /// A fault is detected: → Fault reaction active now (transition 13), Fault at the next
  /// step (14). With `persists`, fault reset is refused until clear_fault_condition().
  void inject_fault(uint16_t error_code, bool persists = false);
  void clear_fault_condition() { fault_condition_ = false; }
  /// The device's own command, not the controlword's (CiA 402 0x6007 abort connection option
  /// 2 = disable voltage, 3 = quick stop): from Operation enabled, quick stop → Quick stop
  /// active (11, then the ramp as for the controlword's), disable voltage → Switch on
  /// disabled (9); from Ready to switch on / Switched on → Switch on disabled (7 / 10).
  void local_quick_stop();
  void local_disable_voltage();

  DriveState state() const { return state_; }
  uint16_t statusword() const;
  /// 0x603F: the last fault's EMCY code (kept after reset, as drives do).
  uint16_t error_code() const { return error_code_; }
  /// Torque is applied only in Operation enabled.
  bool torque_enabled() const { return state_ == DriveState::OperationEnabled; }
  /// §8.3 transition numbers taken by the last step() or inject_fault() (0–2 of them; two
  /// for "switch on + enable operation" from Ready to switch on: 3 then 4).
  std::span<const int> last_transitions() const { return {transitions_.data(), n_transitions_}; }

 private:
  void go(DriveState to, int transition);

  Options options_;
  DriveState state_ = DriveState::NotReadyToSwitchOn;
  uint16_t previous_cw_ = 0;
  uint16_t error_code_ = 0;
  bool fault_condition_ = false;
  int ramp_left_ = 0;
  int reset_held_ = 0;  // steps bit 7 has been set since its rising edge
  std::array<int, 2> transitions_{};
  size_t n_transitions_ = 0;
};

}  // namespace torquelab::canopen
