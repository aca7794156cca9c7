// NMT module control and NMT error control (heartbeat / boot-up) — docs/canopen.md §2, §6.
//
// Command frame `000#<cs><node>` (node 0 = all). Heartbeat frame `7nn#<state>`, DLC 1,
// state in bits 0–6 (bit 7 is the node-guarding toggle and is ignored); boot-up = `7nn#00`.
#pragma once

#include <cstdint>

#include "hal/can/canopen/decoded.h"
#include "hal/can/canopen/frame.h"

namespace torquelab::canopen {

enum class NmtCommand : uint8_t {
  Start = 0x01,                // → Operational (PDO + SDO)
  Stop = 0x02,                 // → Stopped (NMT + heartbeat only)
  EnterPreOperational = 0x80,  // → Pre-operational (SDO, no PDO)
  ResetNode = 0x81,            // → Initialising → boot-up → Pre-operational
  ResetCommunication = 0x82,   // → Initialising → boot-up → Pre-operational
};
const char* to_string(NmtCommand c);

/// State byte of heartbeat replies.
enum class NmtState : uint8_t { BootUp = 0x00, Stopped = 0x04, Operational = 0x05, PreOperational = 0x7F };
const char* to_string(NmtState s);

/// NMT command to `node` (1..127) or to all nodes (node = 0).
can_frame nmt_command(NmtCommand command, int node);

/// Heartbeat (or, with NmtState::BootUp, the boot-up message) produced by `node` (1..127).
can_frame heartbeat_frame(int node, NmtState state);

struct Heartbeat {
  int node = 0;  // 1..127
  NmtState state = NmtState::BootUp;
  bool boot_up() const { return state == NmtState::BootUp; }
};
/// Decodes a heartbeat / boot-up frame: ID 0x701..0x77F, DLC 1, state 00/04/05/7F.
Decoded<Heartbeat> decode_heartbeat(const can_frame& f);

/// One heartbeat-consumer entry (0x1016:k, UNSIGNED32): (node << 16) | timeout_ms, bits
/// 31–24 zero. Pre: node 1..127. Rule of thumb: timeout ≥ 1.5–2 × the producer period.
inline constexpr uint32_t heartbeat_consumer_entry(int node, uint16_t timeout_ms) {
  return (static_cast<uint32_t>(node & 0x7F) << 16) | timeout_ms;
}

namespace od {
inline constexpr uint16_t kHeartbeatConsumer = 0x1016;  // sub 1..m UNSIGNED32
inline constexpr uint16_t kHeartbeatProducer = 0x1017;  // UNSIGNED16, ms (0 = off)
}  // namespace od

}  // namespace torquelab::canopen
