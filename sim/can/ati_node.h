// AtiNode: an emulated ATI Net CAN OEM force/torque board (9105-NETCANOEM; docs/canopen.md
// §10). IDs (base << 4) | opcode, payloads big-endian.
//
// Answers: 0x0 (DLC 0) read SG data → opcode 0 `status, SG0, SG2, SG4` then opcode 1
// `SG1, SG3, SG5`; 0x2 matrix row → opcodes 2, 3, 4; 0x5 serial; 0x6 set calibration (echo);
// 0x7 counts per unit; 0x8 unit codes; 0x9 diagnostic ADC; 0xF firmware; 0xD / 0xE ack
// (base id and bit rate are not changed: the emulated bus has no bit rate) ; 0xC reset: no reply.
// Frames with a response opcode or a DLC the request does not have are ignored.
//
// Gauges: the board's calibration matrix is diagonal, M[i][i] = counts_per_unit ·
// unit_per_gauge_i, so the host's w = M·sg / counts gives back sg_i · unit_per_gauge_i; the
// emulator sends sg_i = round(wrench_i / unit_per_gauge_i) (+ a settable raw offset, what a
// software tare removes), saturated at the INT16 range. The wrench comes from a settable
// source, sampled at each request; the status word is settable (fault injection).
//
// Deferred answers (set_defer_answers(true), the arm emulator's lockstep mode): an SG request
// is only noted; the owner calls answer_request() once the plant has stepped for the SYNC the
// request follows, so the sample is the plant's state after that step.
#pragma once

#include <array>
#include <cstdint>
#include <functional>

#include "hal/can/canopen/ati_ft.h"
#include "sim/can/emulated_node.h"

namespace torquelab::can::emulator {

/// [Fx Fy Fz Tx Ty Tz] in the configured units (default N, N·m), sensor frame.
using Wrench = std::array<double, 6>;

struct AtiConfig {
  uint8_t base = canopen::kAtiDefaultBase;  // 0x68 → IDs 0x680–0x68F
  uint32_t counts_per_force = 1'000'000;
  uint32_t counts_per_torque = 1'000'000;
  double force_per_gauge = 1.0 / 32.0;     // N per gauge count (±1024 N full scale)
  double torque_per_gauge = 1.0 / 1000.0;  // N·m per gauge count (±32.7 N·m full scale)
  uint8_t force_unit = 2;                  // N
  uint8_t torque_unit = 3;                 // N·m
  std::array<char, 8> serial{'F', 'T', '0', '0', '0', '0', '0', '1'};
  uint8_t firmware_major = 1, firmware_minor = 0;
  uint16_t firmware_build = 1;
};

class AtiNode final : public EmulatedNode {
 public:
  /// Throws std::invalid_argument for base > 0x7F, zero counts or non-positive resolutions.
  AtiNode(const AtiConfig& config, FrameSink& sink);

  void power_on() override {}
  void on_frame(const can_frame& f) override;
  void on_time(int64_t) override {}

  void set_wrench(const Wrench& w);
  /// Sampled at every SG request (replaces set_wrench). Configuration time: allocates.
  void set_wrench_source(std::function<Wrench()> source) { source_ = std::move(source); }
  void set_status(uint16_t status) { status_ = status; }
  /// Deferred answers (see above). Configuration time.
  void set_defer_answers(bool on) { defer_ = on; }
  bool request_pending() const { return request_pending_; }
  /// Answers a noted SG request (no-op without one).
  void answer_request();
  /// Raw gauge offset added to every sample (a bias for the host's tare to remove).
  void set_gauge_offset(const std::array<int16_t, 6>& offset) { offset_ = offset; }
  /// The calibration matrix the board reports (opcode 0x2).
  const std::array<std::array<float, 6>, 6>& matrix() const { return matrix_; }
  uint8_t active_calibration() const { return calibration_; }

 private:
  void send(uint8_t opcode, const uint8_t* data, uint8_t len);
  void send_sample();

  AtiConfig config_;
  FrameSink& sink_;
  std::array<std::array<float, 6>, 6> matrix_{};
  Wrench wrench_{};
  std::function<Wrench()> source_;
  uint16_t status_ = 0;
  std::array<int16_t, 6> offset_{};
  uint8_t calibration_ = 0;
  bool defer_ = false;
  bool request_pending_ = false;
};

}  // namespace torquelab::can::emulator
