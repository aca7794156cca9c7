// CANopen COB-IDs of the CiA 301 predefined connection set (11-bit; docs/canopen.md §1):
// COB-ID = function code + node-id, node-id 1..127. A lower ID wins arbitration:
// NMT > SYNC > EMCY > PDOs > SDO > heartbeat.
//
// Pre-conditions (node-id 1..127, PDO number 1..4) are programmer errors once the
// configuration was validated with valid_node_id(): they abort with a message.
#pragma once

#include <cstdint>
#include <cstdio>
#include <cstdlib>

namespace torquelab::canopen {

namespace cob {
inline constexpr uint16_t kNmt = 0x000;       // master → nodes, DLC 2
inline constexpr uint16_t kSync = 0x080;      // master → all, DLC 0 (1 with counter)
inline constexpr uint16_t kEmcyBase = 0x080;  // + node, DLC 8
inline constexpr uint16_t kTime = 0x100;
inline constexpr uint16_t kTpdoBase[4] = {0x180, 0x280, 0x380, 0x480};  // + node, drive → master
inline constexpr uint16_t kRpdoBase[4] = {0x200, 0x300, 0x400, 0x500};  // + node, master → drive
inline constexpr uint16_t kSdoResponseBase = 0x580;                     // + node, server → client
inline constexpr uint16_t kSdoRequestBase = 0x600;                      // + node, client → server
inline constexpr uint16_t kHeartbeatBase = 0x700;                       // + node, NMT error control, DLC 1
inline constexpr uint16_t kLssMasterToSlave = 0x7E5;
inline constexpr uint16_t kLssSlaveToMaster = 0x7E4;
}  // namespace cob

inline constexpr bool valid_node_id(int node) { return node >= 1 && node <= 127; }

namespace detail {
[[noreturn]] inline void contract_violation(const char* what, int value) {
  std::fprintf(stderr, "torquelab canopen: %s (got %d)\n", what, value);
  std::abort();
}
inline constexpr uint16_t node_offset(int node) {
  if (!valid_node_id(node)) contract_violation("node-id must be 1..127", node);
  return static_cast<uint16_t>(node);
}
inline constexpr int pdo_slot(int number) {
  if (number < 1 || number > 4) contract_violation("PDO number must be 1..4", number);
  return number - 1;
}
}  // namespace detail

/// EMCY of `node`: 0x080 + node.
inline constexpr uint16_t emcy_id(int node) { return cob::kEmcyBase + detail::node_offset(node); }
/// SDO request (client → server) to `node`: 0x600 + node.
inline constexpr uint16_t sdo_request_id(int node) { return cob::kSdoRequestBase + detail::node_offset(node); }
/// SDO response (server → client) from `node`: 0x580 + node.
inline constexpr uint16_t sdo_response_id(int node) { return cob::kSdoResponseBase + detail::node_offset(node); }
/// Heartbeat / boot-up of `node`: 0x700 + node.
inline constexpr uint16_t heartbeat_id(int node) { return cob::kHeartbeatBase + detail::node_offset(node); }
/// TPDO`number` (1..4, sent by the drive) of `node`.
inline constexpr uint16_t tpdo_id(int number, int node) {
  return cob::kTpdoBase[detail::pdo_slot(number)] + detail::node_offset(node);
}
/// RPDO`number` (1..4, received by the drive) of `node`.
inline constexpr uint16_t rpdo_id(int number, int node) {
  return cob::kRpdoBase[detail::pdo_slot(number)] + detail::node_offset(node);
}

/// What a received 11-bit ID is in the predefined connection set.
enum class CobService : uint8_t { Nmt, Sync, Emcy, Time, Tpdo, Rpdo, SdoResponse, SdoRequest, Heartbeat, Lss, Other };
struct CobInfo {
  CobService service = CobService::Other;
  int node = 0;        // 1..127 for per-node services, else 0
  int pdo_number = 0;  // 1..4 for Tpdo / Rpdo, else 0
};

/// Classifies an 11-bit ID (bits above 0x7FF are ignored).
inline constexpr CobInfo classify_cob_id(uint32_t id) {
  id &= 0x7FF;
  const int fc = static_cast<int>(id & 0x780);
  const int node = static_cast<int>(id & 0x07F);
  if (id == cob::kNmt) return {CobService::Nmt, 0, 0};
  if (id == cob::kSync) return {CobService::Sync, 0, 0};
  if (id == cob::kTime) return {CobService::Time, 0, 0};
  if (id == cob::kLssMasterToSlave || id == cob::kLssSlaveToMaster) return {CobService::Lss, 0, 0};
  if (node == 0) return {};
  if (fc == cob::kEmcyBase) return {CobService::Emcy, node, 0};
  for (int k = 0; k < 4; ++k) {
    if (fc == cob::kTpdoBase[k]) return {CobService::Tpdo, node, k + 1};
    if (fc == cob::kRpdoBase[k]) return {CobService::Rpdo, node, k + 1};
  }
  if (fc == cob::kSdoResponseBase) return {CobService::SdoResponse, node, 0};
  if (fc == cob::kSdoRequestBase) return {CobService::SdoRequest, node, 0};
  if (fc == cob::kHeartbeatBase) return {CobService::Heartbeat, node, 0};
  return {};
}

}  // namespace torquelab::canopen
