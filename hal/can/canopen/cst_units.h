// SI conversion for cyclic synchronous torque (CST) drives (docs/canopen.md §8.5–8.6), done
// once in the driver. Every device parameter is an explicit argument, read from the drive's
// OD at bring-up:
//   rated_torque_mNm   0x6076 (UNSIGNED32, mNm; motor side)
//   inc_per_rev        0x608F:1 / 0x608F:2 (encoder increments per motor revolution)
//   gear_ratio         0x6091:1 / 0x6091:2 (N = motor revolutions per joint revolution)
//   max_torque_permille 0x6072 (UNSIGNED16, ‰ of 0x6076)
// Torque values are motor side (τ_joint ≈ τ_motor · N · η is left to the caller, η being the
// gearbox efficiency). Position assumes the factor group is identity (0x6064 = increments).
// Pure, real-time safe.
#pragma once

#include <cstdint>
#include <optional>

namespace torquelab::canopen {

/// τ_motor [N·m] = t‰ / 1000 · rated_torque_mNm / 1000 (0x6071 / 0x6077 / 0x6074 / 0x60B2).
double torque_permille_to_Nm(int32_t permille, double rated_torque_mNm);

/// t‰ = clamp(round(τ_motor / τ_rated · 1000), ±min(max_torque_permille, 32767)). A non-finite
/// τ or a non-positive rated torque gives 0 (no torque), never garbage.
int16_t torque_Nm_to_permille(double tau_motor_Nm, double rated_torque_mNm, uint16_t max_torque_permille = 32767);

/// q [rad] = (pos_inc − offset_inc) · 2π / (inc_per_rev · N): joint angle from 0x6064.
double position_inc_to_rad(int64_t pos_inc, double inc_per_rev, double gear_ratio, int64_t offset_inc = 0);

/// Inverse of position_inc_to_rad, rounded to the nearest increment (for CSP targets and
/// for the drive emulator).
int64_t position_rad_to_inc(double q_rad, double inc_per_rev, double gear_ratio, int64_t offset_inc = 0);

/// Unit of 0x606C velocity actual value, per 0x60A9.
enum class VelocityUnit : uint8_t {
  IncrementsPerSecond,  // encoder increments / s
  Rpm,                  // motor rev/min × 10^prefix (0x60A9 = 0x00B44700 → prefix 0, 0xFDB44700 → −3)
};
struct VelocityScale {
  VelocityUnit unit = VelocityUnit::IncrementsPerSecond;
  int prefix = 0;  // Rpm only: power of ten of the unit (scaled rpm)
};

/// The scale of a 0x60A9 value that is rev/min with any prefix (byte 2 = 0xB4 revolutions,
/// byte 1 = 0x47 per minute, byte 3 = signed power of ten); nullopt for other unit codes,
/// which are device-specific [EDS] and must be configured explicitly.
std::optional<VelocityScale> velocity_scale_from_si_unit(uint32_t si_unit_60A9);

/// q̇ [rad/s] at the joint: inc/s → v · 2π / (inc_per_rev · N); rpm → v · 10^prefix · (2π/60) / N.
double velocity_to_rad_s(int64_t v, VelocityScale scale, double inc_per_rev, double gear_ratio);

}  // namespace torquelab::canopen
