// Expedited SDO server of an emulated slave (CiA 301; docs/canopen.md §3): answers one
// request frame on 0x600 + node with one response on 0x580 + node, against an
// ObjectDictionary. The device adds its own rules (PDO mapping state, supported modes, …)
// through SdoWriteHooks; refusals are SDO aborts `80 ii ii ss cc cc cc cc`.
//
// Handled: initiate upload (0x40) → 0x4F / 0x4B / 0x43 by the object's size; expedited
// initiate download with size (0x2F / 0x2B / 0x27 / 0x23) or without (0x22) → 0x60; client
// abort (0x80) → no response. Everything else gets an abort: a segmented download initiate
// with size > 4 → 0x06070012 (no object here is longer than 4 bytes), other command
// specifiers (segment requests without a transfer, block transfers) → 0x05040001. Requests
// with DLC ≠ 8 are ignored, as CiA 301 servers do.
#pragma once

#include <linux/can.h>

#include <cstdint>
#include <optional>

#include "sim/can/object_dictionary.h"

namespace torquelab::can::emulator {

class SdoWriteHooks {
 public:
  virtual ~SdoWriteHooks() = default;
  /// 0 to accept `value` for `e` (already checked for access, length and range), or the
  /// abort code that refuses it.
  virtual uint32_t validate_write(const OdEntry& e, int64_t value) = 0;
  /// Called after the value was stored.
  virtual void after_write(const OdEntry& e) = 0;
};

/// The response to `request` (an SDO request of server `node`, ID already matched), or
/// nullopt when none is due (client abort, DLC ≠ 8). `hooks` may be null. With
/// `u32_replies`, an upload of a 1- or 2-byte object is answered as 4 bytes (0x43, the value
/// zero-extended), as some devices do (python-canopen accepts such a reply and truncates it).
std::optional<can_frame> sdo_serve(int node, ObjectDictionary& od, SdoWriteHooks* hooks, const can_frame& request,
                                   bool u32_replies = false);

/// The server's abort frame for (index, sub).
can_frame sdo_server_abort(int node, uint16_t index, uint8_t sub, uint32_t code);

}  // namespace torquelab::can::emulator
