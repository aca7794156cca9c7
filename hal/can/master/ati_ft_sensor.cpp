#include "hal/can/master/ati_ft_sensor.h"

#include <cstdio>

namespace torquelab::can::master {

hal::WrenchSample AtiFtSensor::read() const {
  hal::WrenchSample w;
  if (!have_sample_) {
    w.status = hal::FtStatus::Absent;
    return w;
  }
  const canopen::AtiSample& s = assembler_.sample();
  const auto v = canopen::ati_wrench(config_.calibration, s, bias_);
  for (int i = 0; i < 3; ++i) {
    w.force[i] = v[i];
    w.torque[i] = v[3 + i];
  }
  const bool stale = cycles_without_sample_ > config_.max_missing_cycles;
  w.status = latched_ || canopen::ati_status_critical(s.status) || stale ? hal::FtStatus::Fault : hal::FtStatus::Ok;
  return w;
}

std::string AtiFtSensor::fault_message() const {
  char buf[200];
  if (latched_) {
    std::snprintf(buf, sizeof buf, "F/T sensor (base 0x%02X): ", config_.base_id);
    return buf + latched_message_;
  }
  if (!have_sample_) return {};
  const canopen::AtiSample& s = assembler_.sample();
  if (canopen::ati_status_critical(s.status)) {
    std::snprintf(buf, sizeof buf, "F/T sensor (base 0x%02X): the board reports status 0x%08X (critical bits set)",
                  config_.base_id, static_cast<unsigned>(s.status));
    return buf;
  }
  if (cycles_without_sample_ > config_.max_missing_cycles) {
    std::snprintf(buf, sizeof buf, "F/T sensor (base 0x%02X): no sample for %d cycles (limit %d)", config_.base_id,
                  cycles_without_sample_, config_.max_missing_cycles);
    return buf;
  }
  return {};
}

void AtiFtSensor::tare() {
  if (!have_sample_) return;
  for (int i = 0; i < 6; ++i) bias_[i] = assembler_.sample().sg[i];
}

can_frame AtiFtSensor::request_frame() {
  if (assembler_.on_request() == canopen::AtiSampleAssembler::Event::MissingSecond) ++lost_;
  if (!fresh_) ++cycles_without_sample_;
  fresh_ = false;
  return canopen::ati_sg_request(config_.base_id);
}

std::vector<can_frame> AtiFtSensor::calibration_requests() {
  calibrating_ = true;
  calibrated_ = false;
  calibration_error_.clear();
  have_counts_ = have_units_ = false;
  rows_ = row_part_ = 0;
  std::vector<can_frame> out = {canopen::ati_counts_request(config_.base_id),
                                canopen::ati_units_request(config_.base_id)};
  for (uint8_t axis = 0; axis < 6; ++axis) out.push_back(canopen::ati_matrix_row_request(config_.base_id, axis));
  return out;
}

bool AtiFtSensor::on_calibration_frame(const can_frame& f) {
  namespace op = canopen::ati_op;
  const auto id = canopen::standard_id(f);
  if (!id) return false;
  const uint8_t opcode = *id & 0xF;
  const uint8_t base = config_.base_id;
  auto fail = [&](const std::string& why) {
    char where[48];
    std::snprintf(where, sizeof where, "F/T sensor (ATI base 0x%02X): ", base);
    calibration_error_ = where + why;
    calibrating_ = false;
    return true;
  };
  if (opcode == op::kCountsPerUnit && f.len == 8) {
    const auto c = canopen::decode_ati_counts(base, f);
    if (!c) return fail(c.error());
    if (c->counts_per_force == 0 || c->counts_per_torque == 0)
      return fail("counts per force / torque " + std::to_string(c->counts_per_force) + " / " +
                  std::to_string(c->counts_per_torque) + " (expected > 0)");
    reading_.counts_per_force = c->counts_per_force;
    reading_.counts_per_torque = c->counts_per_torque;
    have_counts_ = true;
  } else if (opcode == op::kUnitCodes && f.len == 2) {
    const auto u = canopen::decode_ati_units(base, f);
    if (!u) return fail(u.error());
    if (u->force != 2 || u->torque != 3)
      return fail(std::string("units ") + canopen::ati_force_unit_name(u->force) + " / " +
                  canopen::ati_torque_unit_name(u->torque) + " (codes " + std::to_string(u->force) + "/" +
                  std::to_string(u->torque) + "; expected N and N·m, codes 2/3: set the board's units)");
    have_units_ = true;
  } else if (opcode >= op::kMatrixRow && opcode <= op::kMatrixRow + 2 && f.len == 8) {
    if (rows_ >= 6) return true;
    if (opcode != op::kMatrixRow + row_part_)
      return fail("matrix row " + std::to_string(rows_) + ": reply " + canopen::to_string(f) + " out of order");
    row_parts_[row_part_++] = f;
    if (row_part_ == 3) {
      const auto row = canopen::decode_ati_matrix_row(base, std::span<const can_frame, 3>(row_parts_));
      if (!row) return fail(row.error());
      reading_.matrix[rows_++] = *row;
      row_part_ = 0;
    }
  } else {
    return false;
  }
  if (have_counts_ && have_units_ && rows_ == 6) {
    config_.calibration = reading_;
    calibrating_ = false;
    calibrated_ = true;
  }
  return true;
}

bool AtiFtSensor::on_frame(const can_frame& f) {
  if (calibrating_ && on_calibration_frame(f)) return false;
  using Event = canopen::AtiSampleAssembler::Event;
  switch (assembler_.on_frame(f)) {
    case Event::Sample:
      have_sample_ = true;
      fresh_ = true;
      cycles_without_sample_ = 0;
      ++samples_;
      return true;
    case Event::MissingSecond:
    case Event::OutOfOrder:
    case Event::Malformed: ++lost_; return false;
    case Event::None: return false;
  }
  return false;
}

}  // namespace torquelab::can::master
