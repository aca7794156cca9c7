// Frame building blocks shared by the codecs: construction of a classical CAN frame
// (`struct can_frame`, <linux/can.h>), the 11-bit ID of a data frame, and byte-order helpers.
// CANopen payloads are little-endian (CiA 301); ATI Net CAN OEM payloads are big-endian.
#pragma once

#include <linux/can.h>

#include <cstdint>
#include <cstring>
#include <initializer_list>
#include <optional>
#include <span>
#include <string>

namespace torquelab::canopen {

/// A classical data frame with an 11-bit ID. Pre: id ≤ 0x7FF, data.size() ≤ 8.
inline can_frame make_frame(uint16_t id, std::span<const uint8_t> data) {
  can_frame f{};
  f.can_id = id & CAN_SFF_MASK;
  f.len = static_cast<uint8_t>(data.size() <= CAN_MAX_DLEN ? data.size() : CAN_MAX_DLEN);
  if (f.len > 0) std::memcpy(f.data, data.data(), f.len);
  return f;
}
inline can_frame make_frame(uint16_t id, std::initializer_list<uint8_t> data) {
  return make_frame(id, std::span<const uint8_t>(data.begin(), data.size()));
}

/// The 11-bit ID of a standard data frame; nullopt for 29-bit, RTR and error frames, which
/// no codec here accepts.
inline std::optional<uint16_t> standard_id(const can_frame& f) {
  if (f.can_id & (CAN_EFF_FLAG | CAN_RTR_FLAG | CAN_ERR_FLAG)) return std::nullopt;
  return static_cast<uint16_t>(f.can_id & CAN_SFF_MASK);
}

/// can-utils notation `ID#DATA` (3 hex digits for 11-bit IDs, 8 for 29-bit, `R` for RTR),
/// for log lines and error messages.
std::string to_string(const can_frame& f);

// Little-endian (CANopen) access. Pre: p points at enough bytes.
inline uint16_t get_le16(const uint8_t* p) { return static_cast<uint16_t>(p[0] | (p[1] << 8)); }
inline uint32_t get_le32(const uint8_t* p) {
  return static_cast<uint32_t>(p[0]) | (static_cast<uint32_t>(p[1]) << 8) | (static_cast<uint32_t>(p[2]) << 16) |
         (static_cast<uint32_t>(p[3]) << 24);
}
inline void put_le16(uint8_t* p, uint16_t v) {
  p[0] = static_cast<uint8_t>(v);
  p[1] = static_cast<uint8_t>(v >> 8);
}
inline void put_le32(uint8_t* p, uint32_t v) {
  for (int i = 0; i < 4; ++i) p[i] = static_cast<uint8_t>(v >> (8 * i));
}

// Big-endian (ATI Net CAN OEM) access.
inline uint16_t get_be16(const uint8_t* p) { return static_cast<uint16_t>((p[0] << 8) | p[1]); }
inline uint32_t get_be32(const uint8_t* p) {
  return (static_cast<uint32_t>(p[0]) << 24) | (static_cast<uint32_t>(p[1]) << 16) |
         (static_cast<uint32_t>(p[2]) << 8) | static_cast<uint32_t>(p[3]);
}
inline void put_be16(uint8_t* p, uint16_t v) {
  p[0] = static_cast<uint8_t>(v >> 8);
  p[1] = static_cast<uint8_t>(v);
}
inline void put_be32(uint8_t* p, uint32_t v) {
  for (int i = 0; i < 4; ++i) p[i] = static_cast<uint8_t>(v >> (24 - 8 * i));
}

}  // namespace torquelab::canopen
