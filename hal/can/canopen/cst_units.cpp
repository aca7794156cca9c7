#include "hal/can/canopen/cst_units.h"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace torquelab::canopen {

double torque_permille_to_Nm(int32_t permille, double rated_torque_mNm) {
  return static_cast<double>(permille) * rated_torque_mNm * 1e-6;
}

int16_t torque_Nm_to_permille(double tau, double rated_torque_mNm, uint16_t max_torque_permille) {
  if (!std::isfinite(tau) || !(rated_torque_mNm > 0)) return 0;
  const double limit = std::min<double>(max_torque_permille, 32767);
  // τ / (rated · 1e-3 N·m) · 1000 ‰, divided once: rated · 1e-3 underflows to 0 for a denormal
  // rated torque, and 0 / 0 would be NaN (its cast to int16 undefined).
  const double t = std::round(tau / rated_torque_mNm * 1e6);
  return static_cast<int16_t>(std::clamp(t, -limit, limit));
}

double position_inc_to_rad(int64_t pos, double inc_per_rev, double gear, int64_t offset) {
  return static_cast<double>(pos - offset) * (2 * std::numbers::pi) / (inc_per_rev * gear);
}

int64_t position_rad_to_inc(double q, double inc_per_rev, double gear, int64_t offset) {
  return static_cast<int64_t>(std::llround(q * inc_per_rev * gear / (2 * std::numbers::pi))) + offset;
}

std::optional<VelocityScale> velocity_scale_from_si_unit(uint32_t si) {
  if (((si >> 16) & 0xFF) != 0xB4 || ((si >> 8) & 0xFF) != 0x47) return std::nullopt;
  return VelocityScale{VelocityUnit::Rpm, static_cast<int8_t>(si >> 24)};
}

double velocity_to_rad_s(int64_t v, VelocityScale s, double inc_per_rev, double gear) {
  const double x = static_cast<double>(v);
  if (s.unit == VelocityUnit::IncrementsPerSecond) return x * (2 * std::numbers::pi) / (inc_per_rev * gear);
  return x * std::pow(10.0, s.prefix) * (2 * std::numbers::pi / 60.0) / gear;
}

}  // namespace torquelab::canopen
