// Cia402Drive: one CiA 402 drive in cyclic synchronous torque mode behind hal::Drive
// (docs/architecture.md §3; docs/canopen.md §8). It holds no port: CanMaster feeds it the TPDO1 of each
// cycle and sends the RPDO1 it builds, so the driver is testable on frames alone.
//
//   enable()     → target Operation enabled (faults are reset on the way: 0x0000, then 0x0080
//                held — see ControlwordStepper). From Switched on, where bring-up leaves the
//                drive, that is one frame: controlword 0x000F with the staged torque (the
//                HAL's holding torque g(q)) in the same RPDO1, so the drive opening its brake
//                on Operation enabled takes the load at once.
//   reset_fault() (HAL RESET) → clear the latch, fault reset (bit 7 held up to
//                fault_reset_hold_ns, until the statusword leaves Fault), then to Switched on
//   disable()    → target Switched on: Disable operation 0x0007 (transition 5) from Operation
//                enabled — the drive stops per its 0x605C option and closes its brake while
//                still powered — never disable voltage 0x0000 (power off at once, the joint
//                free until the brake engages); torque 0 (docs/real-drives.md)
//   quick_stop() → quick stop 0x0002, torque 0 (the drive's 0x605A reaction)
//   state()      Fault when the statusword says Fault / Fault reaction active or the master
//                latched a fault (heartbeat loss, EMCY, missing TPDOs); Enabled in Operation
//                enabled; QuickStop in Quick stop active; Disabled otherwise.
//   fault_code() the latched fault's code (EMCY code, 0x8130 heartbeat, 0x8100 for TPDO
//                silence), else — while the drive is in Fault — the last EMCY code or, without
//                one, 0x603F as the master read it by SDO on entering Fault; else 0.
//   read()       TPDO1 in SI: q = pos_inc · 2π / (inc_per_rev · N) (cst_units.h), τ_joint =
//                t‰ / 1000 · τ_rated · N · η, and q̇ from the positions (0x606C is not mapped
//                to fit the bus budget), over the cycles between the TPDO1s (h1 the last
//                interval, h2 the one before), by config.velocity:
//                  BackwardDifference  (q_k − q_{k−1}) / h1: the mean velocity of the last
//                                      interval, half a cycle behind
//                  SecondOrder         the derivative at t_k of the parabola through the last
//                                      three samples: (2h1+h2)/(h1(h1+h2)) q_k
//                                      − (h1+h2)/(h1 h2) q_{k−1} + h1/(h2(h1+h2)) q_{k−2};
//                                      no lag under constant acceleration (the velocity a
//                                      simulated joint reports), twice the backward
//                                      difference's gain on count noise at the Nyquist rate
//                  TrackingObserver    a third-order tracking observer on the counts (position,
//                                      velocity, acceleration; a type-3 loop): per sample, after
//                                      an interval h, predict q̂⁻ = q̂ + h v̂ + h²/2 â, v̂⁻ = v̂ + h â,
//                                      e = q − q̂⁻, then q̂ = q̂⁻ + L1 e, v̂ = v̂⁻ + L2 e, â += L3 e,
//                                      with the three poles of the error dynamics at
//                                      p = exp(−ω h), ω = 2π·observer_hz: L1 = 1 − p³,
//                                      L2 = 3(1 − p)²(1 + p)/(2h), L3 = (1 − p)³/h². q̇ := v̂.
//                                      No error at constant acceleration (a second-order
//                                      observer lags 2a/ω there); ≈ 1° of phase at 5 Hz, 14° at
//                                      16 Hz for 40 Hz, with up to +26 % gain near ω/2 — still
//                                      too much lag for a light wrist joint under joint PD in
//                                      real time (docs/can.md), hence not the iiwa14 default. Count noise at the Nyquist rate:
//                                      2(1 − p)²(2p + 1)/(1 + p)³ of the backward difference's,
//                                      1/22 at 40 Hz and 1 kHz
//   write_torque(τ_joint) stages t‰ = clamp(round(τ_joint / (N · η) / τ_rated · 1000 + e),
//                ±min(0x6072, 32767)); sent only while the drive is in Operation enabled and
//                no fault is latched, else 0. e is the rounding residual of the last cycle
//                (error feedback: e := exact − t‰, 0 when clamped or not sending torque), so
//                the torque the drive applies equals the commanded one on average, to one ‰
//                over any number of cycles: rounding adds no bias that a weakly held motion
//                (an arm's null-space self-motion, damped only) would integrate.
// A drive entering Fault (statusword) or a latched fault turns the target to Quick stop (the
// hardware hold, §9 step 8; in Fault it sends no reset edge), so a fault is never reset without
// an enable(). enable() clears the latch (the master latches again if the cause persists) and
// walks the drive through the fault reset. Real-time path:
// on_tpdo(), rpdo_frame(), read(), write_torque() do not allocate; latch_fault() does.
#pragma once

#include <cstdint>
#include <string>

#include "hal/can/canopen/cia402.h"
#include "hal/can/canopen/emcy.h"
#include "hal/devices.h"

namespace torquelab::can::master {

struct Cia402DriveConfig {
  std::string name;                      // joint name (robot.yaml)
  int node = 0;                          // 1..127
  double inc_per_rev = 0;                // encoder increments per motor revolution (0x608F)
  double gear_ratio = 1;                 // N, motor rev per joint rev (0x6091)
  double rated_torque_mNm = 0;           // 0x6076
  uint16_t max_torque_permille = 32767;  // 0x6072
  double efficiency = 1;                 // η of the gearbox, τ_joint = τ_motor · N · η
  int64_t cycle_ns = 1'000'000;          // SYNC period, for q̇
  int64_t position_offset_inc = 0;       // increments at q = 0
  enum class Velocity : uint8_t { BackwardDifference, SecondOrder, TrackingObserver };
  Velocity velocity = Velocity::BackwardDifference;  // how q̇ is derived from the positions (read())
  double observer_hz = 40;                           // TrackingObserver's ω / 2π, Hz (> 0)
  int64_t fault_reset_hold_ns = 400'000'000;         // longest a fault reset holds bit 7 (ControlwordStepper)
};

class Cia402Drive final : public hal::Drive {
 public:
  /// Throws std::invalid_argument naming the bad value (node, resolution, gear, rated torque…).
  explicit Cia402Drive(Cia402DriveConfig config);

  // hal::Drive
  const std::string& name() const override { return config_.name; }
  hal::DriveState state() const override;
  int32_t fault_code() const override;
  void enable() override;
  void disable() override;
  void quick_stop() override;
  hal::JointSample read() const override { return sample_; }
  void write_torque(double torque) override;

  // Master side.
  const Cia402DriveConfig& config() const { return config_; }
  int node() const { return config_.node; }
  /// After bring-up: the controlword last sent and the statusword seen.
  void set_bus_state(uint16_t last_controlword, uint16_t statusword);
  /// A TPDO1 of this node answering the SYNC sent at `sync_ns` (monotonic or bus time, ns);
  /// false (and ignored) when its length does not match the mapping. An answer to the same
  /// SYNC as the last one (sync_ns not later) updates the sample but not the velocity.
  /// With hold_velocity (the master cannot yet tell which SYNC it answers), the position is
  /// taken and the velocity kept; a later reattribute() + on_tpdo() computes it.
  bool on_tpdo(const can_frame& f, int64_t sync_ns, bool hold_velocity = false);
  /// The last sample answered the SYNC at `sync_ns` after all (an earlier one than on_tpdo
  /// was told: a late answer, known once the answer to the next SYNC arrived).
  void reattribute(int64_t sync_ns);
  /// An EMCY of this node: a non-zero code latches a fault with its text.
  void on_emcy(const canopen::Emcy& e);
  /// The RPDO1 to send this cycle (controlword one step toward the target, staged torque).
  can_frame rpdo_frame();
  /// The SYNC time of the sample (on_tpdo's sync_ns); false before the first TPDO1.
  bool has_sample() const { return have_sample_; }
  int64_t sample_sync_ns() const { return sample_sync_ns_; }
  /// The master's view of how old the sample is (now − its SYNC), set each cycle.
  void set_sample_age(int64_t age_ns) { sample_.age_s = static_cast<double>(age_ns) * 1e-9; }

  /// 0x603F as read by SDO (the master reads it when the drive enters Fault).
  void set_error_code(uint16_t code) { error_code_603F_ = code; }
  /// True once per entry into Fault / Fault reaction active (seen in a TPDO1).
  bool take_fault_entered() {
    const bool e = fault_entered_;
    fault_entered_ = false;
    return e;
  }

  void latch_fault(int32_t code, std::string message);
  bool fault_latched() const { return latched_; }
  /// Why the drive is in Fault (empty when it is not).
  std::string fault_message() const override;
  /// The HAL's RESET: clears the latch and, when the drive is in CiA 402 Fault, walks it to
  /// Switch on disabled (fault reset edge 0x0080). Meanwhile state() says Disabled; a drive
  /// still in Fault after reset_cycles() cycles reports Fault again (the cause persists).
  void reset_fault();
  /// Cycles bit 7 is held at most (fault_reset_hold_ns in cycles, at least 1).
  int reset_hold_cycles() const;
  /// Cycles a RESET waits for the drive to leave Fault: the hold and 50 cycles more.
  int reset_cycles() const { return reset_hold_cycles() + 50; }
  /// A recovery bring-up runs (the master's): state() says Disabled, no torque.
  void set_recovering(bool on) { recovering_ = on; }

  canopen::DriveState cia402_state() const { return canopen::decode_statusword(statusword_); }
  uint16_t statusword() const { return statusword_; }
  uint16_t last_controlword() const { return last_cw_; }
  int16_t staged_permille() const { return staged_permille_; }

 private:
  Cia402DriveConfig config_;
  canopen::DriveTarget target_ = canopen::DriveTarget::SwitchedOn;
  canopen::ControlwordStepper stepper_;
  uint16_t statusword_ = 0;
  uint16_t last_cw_ = 0;
  int16_t staged_permille_ = 0;
  double residual_permille_ = 0;  // error feedback of the torque rounding (write_torque)
  hal::JointSample sample_{};
  bool have_sample_ = false;
  bool have_previous_ = false;    // a sample before the last (SecondOrder)
  double previous_q_ = 0;         // q_{k−1} as of the last sample
  double previous_h_ = 0;         // s, the interval before the last
  int64_t sample_sync_ns_ = 0;    // the SYNC the sample answers
  int64_t previous_sync_ns_ = 0;  // the SYNC the sample before answered
  struct Observer {
    double q = 0, qd = 0, qdd = 0;  // q̂ rad, v̂ rad/s, â rad/s²
    int64_t sync_ns = 0;            // the SYNC of the last sample it took
  };
  void observe(double q, int64_t sync_ns);  // one TrackingObserver step to the sample at sync_ns
  bool observing_ = false;                  // TrackingObserver: observer_ holds a state
  Observer observer_, observer_before_;     // now, and before the last step (reattribute() redoes it)
  double observed_last_q_ = 0;              // the sample of the last step
  bool observer_pending_ = false;           // a held sample (hold_velocity) not yet observed
  double pending_q_ = 0;
  int64_t pending_sync_ns_ = 0;
  bool latched_ = false;
  int32_t latched_code_ = 0;
  std::string latched_message_;
  uint16_t last_emcy_code_ = 0;
  uint16_t error_code_603F_ = 0;
  bool fault_entered_ = false;
  std::string last_emcy_text_;
  int resetting_ = 0;  // cycles left of a fault reset (reset_fault)
  bool recovering_ = false;
};

}  // namespace torquelab::can::master
