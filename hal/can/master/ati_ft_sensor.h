// AtiFtSensor: the ATI Net CAN OEM board behind hal::ForceTorqueSensor (reference/can.md §10).
// Holds no port: CanMaster sends request_frame() after each SYNC on the sensor's bus and feeds
// every received frame to on_frame(); the two SG replies are paired by AtiSampleAssembler.
//
//   read()  w = M · (sg − bias) / counts (canopen::ati_wrench) of the last complete sample.
//           The calibration is configured, not read from the board at start-up, and must be
//           in N and N·m (unit codes 2 / 3 of opcode 0x8). Status: Absent before the first
//           sample, Fault when the board's status has a critical bit (1–7, 11, 12) or the
//           last sample is older than `max_missing_cycles`, else Ok.
//   tare()  bias := the gauges of the last sample (software tare).
#pragma once

#include <array>
#include <cstdint>
#include <string>

#include "hal/can/canopen/ati_ft.h"
#include "hal/devices.h"

namespace torquelab::can::master {

struct AtiFtConfig {
  std::string frame = "ft_sensor";
  uint8_t base_id = canopen::kAtiDefaultBase;  // IDs base<<4 .. base<<4 | 0xF
  canopen::AtiCalibration calibration = identity_calibration();
  int max_missing_cycles = 2;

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
  /// Any received frame; true when it completed a sample.
  bool on_frame(const can_frame& f);
  /// Whether a sample arrived since the last request.
  bool sample_this_cycle() const { return fresh_; }
  uint64_t samples() const { return samples_; }
  uint64_t lost_samples() const { return lost_; }
  const canopen::AtiSample& last_sample() const { return assembler_.sample(); }

 private:
  AtiFtConfig config_;
  canopen::AtiSampleAssembler assembler_;
  std::array<double, 6> bias_{};
  bool have_sample_ = false;
  bool fresh_ = false;
  int cycles_without_sample_ = 0;
  uint64_t samples_ = 0;
  uint64_t lost_ = 0;
};

}  // namespace torquelab::can::master
