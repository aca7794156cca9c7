// EMCY (CiA 301; docs/canopen.md §7): frame 0x080 + node, DLC 8 — bytes 0–1 error code
// UNSIGNED16 little-endian, byte 2 error register (copy of 0x1001), bytes 3–7
// manufacturer-specific. Code 0x0000 = error reset / no error (sent when the last error
// clears). CiA 402 drives mirror the last code in 0x603F.
#pragma once

#include <array>
#include <cstdint>
#include <string>

#include "hal/can/canopen/decoded.h"
#include "hal/can/canopen/frame.h"

namespace torquelab::canopen {

struct Emcy {
  int node = 0;  // 1..127
  uint16_t error_code = 0;
  uint8_t error_register = 0;
  std::array<uint8_t, 5> manufacturer{};

  bool is_reset() const { return error_code == 0x0000; }
};

/// Decodes an EMCY frame: ID 0x081..0x0FF (0x080 is SYNC). DLC 8 per CiA 301; shorter
/// frames with at least code + register (DLC ≥ 3) are accepted with missing manufacturer
/// bytes as 0, since some devices send them.
Decoded<Emcy> decode_emcy(const can_frame& f);

/// The EMCY frame of `e` (for the drive emulator). Pre: e.node 1..127.
can_frame encode_emcy(const Emcy& e);

/// Text of an EMCY error code: the specific CiA 301 / CiA 402 code when known (0x8130
/// heartbeat, 0x2310 over-current, …), else its class (0x2xxx current, 0x3xxx voltage, …).
/// Never null.
const char* emcy_code_text(uint16_t code);

/// Error register (0x1001) bits as a comma-separated list, e.g. "generic, current"; "none"
/// for 0.
std::string error_register_text(uint8_t reg);

namespace error_register {
inline constexpr uint8_t kGeneric = 0x01, kCurrent = 0x02, kVoltage = 0x04, kTemperature = 0x08, kCommunication = 0x10,
                         kDeviceProfile = 0x20, kManufacturer = 0x80;
}

}  // namespace torquelab::canopen
