#include "hal/can/canopen/nmt.h"

#include <cstdio>

#include "hal/can/canopen/cob_id.h"

namespace torquelab::canopen {

const char* to_string(NmtCommand c) {
  switch (c) {
    case NmtCommand::Start: return "start remote node";
    case NmtCommand::Stop: return "stop remote node";
    case NmtCommand::EnterPreOperational: return "enter pre-operational";
    case NmtCommand::ResetNode: return "reset node";
    case NmtCommand::ResetCommunication: return "reset communication";
  }
  return "unknown NMT command";
}

const char* to_string(NmtState s) {
  switch (s) {
    case NmtState::BootUp: return "boot-up";
    case NmtState::Stopped: return "stopped";
    case NmtState::Operational: return "operational";
    case NmtState::PreOperational: return "pre-operational";
  }
  return "unknown NMT state";
}

can_frame nmt_command(NmtCommand command, int node) {
  const uint8_t target = node == 0 ? 0 : static_cast<uint8_t>(detail::node_offset(node));
  return make_frame(cob::kNmt, {static_cast<uint8_t>(command), target});
}

can_frame heartbeat_frame(int node, NmtState state) {
  return make_frame(heartbeat_id(node), {static_cast<uint8_t>(state)});
}

Decoded<Heartbeat> decode_heartbeat(const can_frame& f) {
  char msg[160];
  const auto id = standard_id(f);
  const CobInfo info = classify_cob_id(id.value_or(0));
  if (!id || info.service != CobService::Heartbeat) {
    std::snprintf(msg, sizeof msg, "heartbeat: frame %s is not on 0x701..0x77F", to_string(f).c_str());
    return Decoded<Heartbeat>::failure(msg);
  }
  if (f.len != 1) {
    std::snprintf(msg, sizeof msg, "heartbeat of node %d: DLC %d, expected 1", info.node, f.len);
    return Decoded<Heartbeat>::failure(msg);
  }
  const uint8_t s = f.data[0] & 0x7F;
  if (s != 0x00 && s != 0x04 && s != 0x05 && s != 0x7F) {
    std::snprintf(msg, sizeof msg, "heartbeat of node %d: state 0x%02X is not an NMT state (expected 00, 04, 05 or 7F)",
                  info.node, s);
    return Decoded<Heartbeat>::failure(msg);
  }
  return Heartbeat{info.node, static_cast<NmtState>(s)};
}

}  // namespace torquelab::canopen
