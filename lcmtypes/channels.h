// Channel names and safe decoding for the torquelab LCM types (docs/channels.md).
#pragma once

#include <cstdint>
#include <optional>
#include <string>

namespace torquelab::channels {

/// <prefix>_<name>, prefix default "ARM" (several arms share a network by prefix).
inline std::string joint_state(const std::string& p) { return p + "_JOINT_STATE"; }
inline std::string ft(const std::string& p) { return p + "_FT"; }
inline std::string joint_command(const std::string& p) { return p + "_JOINT_COMMAND"; }
inline std::string hal_status(const std::string& p) { return p + "_HAL_STATUS"; }
inline std::string hal_request(const std::string& p) { return p + "_HAL_REQUEST"; }
inline std::string supervisor_status(const std::string& p) { return p + "_SUPERVISOR_STATUS"; }
inline std::string supervisor_request(const std::string& p) { return p + "_SUPERVISOR_REQUEST"; }
inline std::string setpoint(const std::string& p) { return p + "_SETPOINT"; }

/// Decodes an LCM buffer into T. Returns nullopt when the buffer is short, truncated,
/// has another type's fingerprint, claims an array or string longer than the bytes left, or
/// does not consume exactly `size` bytes. Never reads past the end, never throws, and allocates
/// no more than the buffer's contents need: the generated decoders are hardened at build time
/// (harden_decoders.cmake; lcm-gen's own trusted the lengths).
template <typename T>
std::optional<T> decode(const void* data, int64_t size) {
  if (!data || size <= 0 || size > INT32_MAX) return std::nullopt;
  T msg{};  // value-initialised: a failed decode leaves no indeterminate field behind
  const int n = msg.decode(data, 0, static_cast<int>(size));
  if (n < 0 || n != size) return std::nullopt;
  return msg;
}

}  // namespace torquelab::channels
