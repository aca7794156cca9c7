#include "hal/can/master/ati_ft_sensor.h"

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
  w.status = canopen::ati_status_critical(s.status) || stale ? hal::FtStatus::Fault : hal::FtStatus::Ok;
  return w;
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

bool AtiFtSensor::on_frame(const can_frame& f) {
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
