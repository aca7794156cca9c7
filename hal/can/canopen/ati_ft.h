// ATI Net CAN OEM force/torque board (9105-NETCANOEM, ATI manual 9610-05-1030; docs/canopen.md
// §10). 11-bit ID = (base_id << 4) | opcode, base 0x00..0x7F (use 0x68 → 0x680..0x68F, free
// in the CANopen predefined set, or a bus of its own). **Payloads are big-endian**: gauges
// INT16, matrix elements IEEE-754 float32, counts UINT32.
//
// One sample: request `ID(base,0)#` (DLC 0), replies opcode 0 (status u16, SG0, SG2, SG4;
// DLC 8) then opcode 1 (SG1, SG3, SG5; DLC 6).
// Wrench: w = M · (sg − bias); F_i = w_i / counts_per_force (i 0..2), T_i = w_i /
// counts_per_torque (i 3..5), in the units of opcode 0x8.
#pragma once

#include <array>
#include <cstdint>
#include <span>

#include "hal/can/canopen/decoded.h"
#include "hal/can/canopen/frame.h"

namespace torquelab::canopen {

inline constexpr uint8_t kAtiDefaultBase = 0x68;

namespace ati_op {
inline constexpr uint8_t kReadSg = 0x0, kSgSecond = 0x1, kMatrixRow = 0x2, kSerial = 0x5, kSetCalibration = 0x6,
                         kCountsPerUnit = 0x7, kUnitCodes = 0x8, kDiagnosticAdc = 0x9, kReset = 0xC, kSetBaseId = 0xD,
                         kSetBitRate = 0xE, kFirmware = 0xF;
}  // namespace ati_op

/// (base << 4) | opcode. Pre: base ≤ 0x7F, opcode ≤ 0xF (extra bits are masked off).
inline constexpr uint16_t ati_id(uint8_t base, uint8_t opcode) {
  return static_cast<uint16_t>(((base & 0x7F) << 4) | (opcode & 0xF));
}

/// `ID(base,0)#`: read strain-gauge data (DLC 0).
can_frame ati_sg_request(uint8_t base);
/// `ID(base,2)#aa`: read calibration-matrix row `axis` (0 Fx, 1 Fy, 2 Fz, 3 Tx, 4 Ty, 5 Tz).
can_frame ati_matrix_row_request(uint8_t base, uint8_t axis);
/// `ID(base,7)#`: read counts per force / torque.
can_frame ati_counts_request(uint8_t base);
/// `ID(base,8)#`: read force / torque unit codes.
can_frame ati_units_request(uint8_t base);
/// `ID(base,6)#ii`: set the active calibration 0..15.
can_frame ati_set_calibration_request(uint8_t base, uint8_t index);

/// First SG reply (opcode 0, DLC 8): status, SG0, SG2, SG4.
struct AtiSgFirst {
  uint16_t status = 0;
  int16_t sg0 = 0, sg2 = 0, sg4 = 0;
};
/// Second SG reply (opcode 1, DLC 6): SG1, SG3, SG5.
struct AtiSgSecond {
  int16_t sg1 = 0, sg3 = 0, sg5 = 0;
};
Decoded<AtiSgFirst> decode_ati_sg_first(uint8_t base, const can_frame& f);
Decoded<AtiSgSecond> decode_ati_sg_second(uint8_t base, const can_frame& f);

/// Status bits that make the data unusable: 1–7 (ADC/DAC, ground, supply, calibration,
/// EEPROM) and 11–12 (temperature). Bit 15 = any error, 0 watchdog reset, 14 CAN bus error.
inline constexpr uint16_t kAtiStatusCritical = 0x18FE;
inline constexpr bool ati_status_critical(uint16_t status) { return status & kAtiStatusCritical; }

struct AtiCounts {
  uint32_t counts_per_force = 0;
  uint32_t counts_per_torque = 0;
};
Decoded<AtiCounts> decode_ati_counts(uint8_t base, const can_frame& f);

struct AtiUnits {
  uint8_t force = 0;   // 1 lbf, 2 N, 3 klbf, 4 kN, 5 kgf, 6 gf
  uint8_t torque = 0;  // 1 lbf·in, 2 lbf·ft, 3 N·m, 4 N·mm, 5 kgf·cm, 6 kN·m
};
Decoded<AtiUnits> decode_ati_units(uint8_t base, const can_frame& f);
const char* ati_force_unit_name(uint8_t code);   // "?" when unknown
const char* ati_torque_unit_name(uint8_t code);  // "?" when unknown

/// Row of the calibration matrix from the three replies (opcodes 2, 3, 4, each two float32),
/// given in that order.
Decoded<std::array<float, 6>> decode_ati_matrix_row(uint8_t base, std::span<const can_frame, 3> f);

/// Six gauges in index order SG0..SG5 and the status of the first frame.
struct AtiSample {
  uint16_t status = 0;
  std::array<int16_t, 6> sg{};
};

struct AtiCalibration {
  std::array<std::array<float, 6>, 6> matrix{};  // rows Fx, Fy, Fz, Tx, Ty, Tz
  uint32_t counts_per_force = 1;
  uint32_t counts_per_torque = 1;
};
/// [Fx Fy Fz Tx Ty Tz] = M · (sg − bias) / counts, in the sensor's configured units.
std::array<double, 6> ati_wrench(const AtiCalibration& cal, const AtiSample& s, const std::array<double, 6>& bias);

/// Pairs the two SG replies of one request into a sample and reports a lost or reordered
/// frame. Call on_request() when a request is sent and on_frame() for every received frame.
/// Real-time safe (allocates only for the message of a malformed frame).
class AtiSampleAssembler {
 public:
  explicit AtiSampleAssembler(uint8_t base = kAtiDefaultBase) : base_(base) {}

  enum class Event : uint8_t {
    None,           // not an SG frame of this sensor, or the first half is now waiting
    Sample,         // a complete sample: sample()
    MissingSecond,  // a new first frame (or a new request) while the previous waited for its
                    // second: the previous sample is dropped
    OutOfOrder,     // a second frame without a first before it: dropped
    Malformed,      // an SG frame with the wrong DLC: dropped, the pending half too
  };
  Event on_frame(const can_frame& f);
  /// A new request goes out: a half sample still waiting means its second frame was lost.
  Event on_request();
  const AtiSample& sample() const { return sample_; }

 private:
  uint8_t base_;
  bool have_first_ = false;
  AtiSgFirst first_{};
  AtiSample sample_{};
};
const char* to_string(AtiSampleAssembler::Event e);

}  // namespace torquelab::canopen
