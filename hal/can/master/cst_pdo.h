// The PDO set the master configures on every CST drive (docs/canopen.md §4.1, §9 step 3),
// chosen to fit 3 drives per 1 Mbit/s bus at 1 kHz in the worst case (§13):
//   RPDO1 (master → drive, 4 bytes): controlword 0x6040, target torque 0x6071      type 1
//   TPDO1 (drive → master, 8 bytes): statusword 0x6041, position 0x6064, torque 0x6077  type 1
// Velocity is not mapped: the driver differentiates position (§13).
#pragma once

#include "hal/can/canopen/bus_budget.h"
#include "hal/can/canopen/cia402.h"
#include "hal/can/canopen/pdo.h"

namespace torquelab::can::master {

inline const canopen::PdoLayout& cst_rpdo1_layout() {
  using namespace canopen;
  static const PdoLayout l{{map402::kControlword, Signedness::Unsigned}, {map402::kTargetTorque, Signedness::Signed}};
  return l;
}
inline const canopen::PdoLayout& cst_tpdo1_layout() {
  using namespace canopen;
  static const PdoLayout l{{map402::kStatusword, Signedness::Unsigned},
                           {map402::kPositionActual, Signedness::Signed},
                           {map402::kTorqueActual, Signedness::Signed}};
  return l;
}
inline constexpr uint8_t kCstPdoTransmissionType = 1;  // every SYNC

/// The per-cycle frames of one CST drive, for the bus budget.
inline canopen::DrivePdoSet cst_pdo_set() { return {{4}, {8}}; }

}  // namespace torquelab::can::master
