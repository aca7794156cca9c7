#include "sim/can/ati_node.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <stdexcept>
#include <string>

namespace torquelab::can::emulator {

using canopen::put_be16;
using canopen::put_be32;
namespace op = canopen::ati_op;

AtiNode::AtiNode(const AtiConfig& config, FrameSink& sink) : config_(config), sink_(sink) {
  if (config.base > 0x7F)
    throw std::invalid_argument("AtiNode: base id must be 0x00..0x7F, got " + std::to_string(config.base));
  if (config.counts_per_force == 0 || config.counts_per_torque == 0)
    throw std::invalid_argument("AtiNode: counts per force / torque must be > 0");
  if (!(config.force_per_gauge > 0) || !(config.torque_per_gauge > 0))
    throw std::invalid_argument("AtiNode: force / torque per gauge count must be > 0");
  for (int i = 0; i < 6; ++i)
    matrix_[i][i] = static_cast<float>(i < 3 ? config.counts_per_force * config.force_per_gauge
                                             : config.counts_per_torque * config.torque_per_gauge);
}

void AtiNode::set_wrench(const Wrench& w) {
  source_ = nullptr;
  wrench_ = w;
}

void AtiNode::send(uint8_t opcode, const uint8_t* data, uint8_t len) {
  sink_.send(canopen::make_frame(canopen::ati_id(config_.base, opcode), std::span<const uint8_t>(data, len)));
}

void AtiNode::answer_request() {
  if (!request_pending_) return;
  request_pending_ = false;
  send_sample();
}

void AtiNode::send_sample() {
  uint8_t d[8] = {};
  const Wrench w = source_ ? source_() : wrench_;
  std::array<int16_t, 6> sg{};
  for (int i = 0; i < 6; ++i) {
    const double per = i < 3 ? config_.force_per_gauge : config_.torque_per_gauge;
    const double g = std::isfinite(w[i]) ? std::round(w[i] / per) + offset_[i] : 0.0;
    sg[i] = static_cast<int16_t>(std::clamp(g, -32768.0, 32767.0));
  }
  put_be16(d, status_);
  put_be16(d + 2, static_cast<uint16_t>(sg[0]));
  put_be16(d + 4, static_cast<uint16_t>(sg[2]));
  put_be16(d + 6, static_cast<uint16_t>(sg[4]));
  send(op::kReadSg, d, 8);
  put_be16(d, static_cast<uint16_t>(sg[1]));
  put_be16(d + 2, static_cast<uint16_t>(sg[3]));
  put_be16(d + 4, static_cast<uint16_t>(sg[5]));
  send(op::kSgSecond, d, 6);
}

void AtiNode::on_frame(const can_frame& f) {
  const auto id = canopen::standard_id(f);
  if (!id || (*id >> 4) != config_.base) return;
  const uint8_t opcode = *id & 0xF;
  uint8_t d[8] = {};
  switch (opcode) {
    case op::kReadSg:
      if (f.len != 0) return;  // a reply (ours or another board's), not a request
      if (defer_) {
        request_pending_ = true;
        return;
      }
      return send_sample();
    case op::kMatrixRow: {
      if (f.len != 1 || f.data[0] > 5) return;
      const auto& row = matrix_[f.data[0]];
      for (int part = 0; part < 3; ++part) {
        for (int j = 0; j < 2; ++j) {
          uint32_t bits;
          std::memcpy(&bits, &row[2 * part + j], 4);
          put_be32(d + 4 * j, bits);
        }
        send(static_cast<uint8_t>(op::kMatrixRow + part), d, 8);
      }
      return;
    }
    case op::kSerial:
      if (f.len != 0) return;
      std::memcpy(d, config_.serial.data(), 8);
      send(op::kSerial, d, 8);
      return;
    case op::kSetCalibration:
      if (f.len != 1 || f.data[0] > 15) return;
      calibration_ = f.data[0];
      d[0] = calibration_;
      send(op::kSetCalibration, d, 1);
      return;
    case op::kCountsPerUnit:
      if (f.len != 0) return;
      put_be32(d, config_.counts_per_force);
      put_be32(d + 4, config_.counts_per_torque);
      send(op::kCountsPerUnit, d, 8);
      return;
    case op::kUnitCodes:
      if (f.len != 0) return;
      d[0] = config_.force_unit;
      d[1] = config_.torque_unit;
      send(op::kUnitCodes, d, 2);
      return;
    case op::kDiagnosticAdc:
      if (f.len != 1) return;
      put_be16(d, 0x0800);  // mid-scale: a healthy reading for every channel
      send(op::kDiagnosticAdc, d, 2);
      return;
    case op::kSetBaseId:
    case op::kSetBitRate:
      if (f.len != 1) return;
      d[0] = f.data[0];
      send(opcode, d, 1);
      return;
    case op::kFirmware:
      if (f.len != 0) return;
      d[0] = config_.firmware_major;
      d[1] = config_.firmware_minor;
      put_be16(d + 2, config_.firmware_build);
      send(op::kFirmware, d, 4);
      return;
    default: return;  // 0xC reset: no reply; response-only opcodes
  }
}

}  // namespace torquelab::can::emulator
