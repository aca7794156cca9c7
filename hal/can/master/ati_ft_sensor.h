// AtiFtSensor: the ATI Net CAN OEM board behind hal::ForceTorqueSensor (docs/canopen.md §10).
// Holds no port: CanMaster sends request_frame() after each SYNC on the sensor's bus and feeds
// every received frame to on_frame(); the two SG replies are paired by AtiSampleAssembler.
//
//   read()  w = M · (sg − bias) / counts (canopen::ati_wrench) of the last complete sample.
//           The calibration is read from the board at bring-up (docs/canopen.md §10):
//           calibration_requests() asks for the counts per force / torque (0x7), the unit
//           codes (0x8, must be N and N·m: 2 / 3) and the six matrix rows (0x2 → replies 0x2,
//           0x3, 0x4); on_frame() takes the replies until calibrated(), or sets
//           calibration_error() naming what was wrong. Until then the configured calibration
//           (default identity, 1 count per unit) is used. Status: Absent before the first
//           sample, Fault when the board's status has a critical bit (1–7, 11, 12), the
//           last sample is older than `max_missing_cycles` (a late or missing answer before
//           that is counted, not a fault), or the master latched a fault (its bus failed),
//           else Ok. fault_message() says which.
//   tare()  bias := the gauges of the last sample (software tare).
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "hal/can/canopen/ati_ft.h"
#include "hal/devices.h"

namespace torquelab::can::master {

struct AtiFtConfig {
  std::string frame = "ft_sensor";
  uint8_t base_id = canopen::kAtiDefaultBase;  // IDs base<<4 .. base<<4 | 0xF
  canopen::AtiCalibration calibration = identity_calibration();
  int max_missing_cycles = 10;  // ≈ 10 ms at 1 kHz, as the drives' TPDO silence

  static canopen::AtiCalibration identity_calibration() {
    canopen::AtiCalibration c;
    for (int i = 0; i < 6; ++i) c.matrix[i][i] = 1.0f;
    return c;
  }
};

class AtiFtSensor final : public hal::ForceTorqueSensor {
 public:
  explicit AtiFtSensor(AtiFtConfig config) : config_(std::move(config)), assembler_(config_.base_id) {}

  const std::string& frame() const override { return config_.frame; }
  hal::WrenchSample read() const override;
  void tare() override;

  /// The SG request to send this cycle (DLC 0).
  can_frame request_frame();
  /// Bring-up: the requests that read the board's calibration (starts reading it).
  std::vector<can_frame> calibration_requests();
  bool calibrating() const { return calibrating_; }
  bool calibrated() const { return calibrated_; }
  const std::string& calibration_error() const { return calibration_error_; }
  const canopen::AtiCalibration& calibration() const { return config_.calibration; }
  /// Any received frame; true when it completed a sample.
  bool on_frame(const can_frame& f);
  /// Whether a sample arrived since the last request.
  bool sample_this_cycle() const { return fresh_; }
  uint64_t samples() const { return samples_; }
  uint64_t lost_samples() const { return lost_; }
  const canopen::AtiSample& last_sample() const { return assembler_.sample(); }
  std::string fault_message() const override;
  void latch_fault(std::string why) {
    if (!latched_) latched_message_ = std::move(why);
    latched_ = true;
  }
  bool fault_latched() const { return latched_; }
  /// HAL RESET: clears the latch and the staleness count (the board's status still counts).
  void reset_fault() {
    latched_ = false;
    cycles_without_sample_ = 0;
  }

 private:
  AtiFtConfig config_;
  canopen::AtiSampleAssembler assembler_;
  std::array<double, 6> bias_{};
  bool have_sample_ = false;
  bool fresh_ = false;
  int cycles_without_sample_ = 0;
  uint64_t samples_ = 0;
  uint64_t lost_ = 0;
  bool latched_ = false;
  std::string latched_message_;
  // Calibration read at bring-up.
  bool on_calibration_frame(const can_frame& f);
  bool calibrating_ = false, calibrated_ = false;
  std::string calibration_error_;
  canopen::AtiCalibration reading_{};
  bool have_counts_ = false, have_units_ = false;
  int rows_ = 0;
  std::array<can_frame, 3> row_parts_{};
  int row_part_ = 0;
};

}  // namespace torquelab::can::master
