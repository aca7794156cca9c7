// SYNC (CiA 301; docs/canopen.md §5): the cycle's time base. The master sends `080#` every
// period T (0x1006, µs); drives sample at SYNC k and latch RPDOs at SYNC k+1, so a command
// computed from feedback of cycle k acts one cycle later by design.
#pragma once

#include <cstdint>

#include "hal/can/canopen/cob_id.h"
#include "hal/can/canopen/frame.h"

namespace torquelab::canopen {

namespace od {
inline constexpr uint16_t kSyncCobId = 0x1005;                 // UNSIGNED32, bit 30 = producer
inline constexpr uint16_t kCommunicationCyclePeriod = 0x1006;  // UNSIGNED32, µs
inline constexpr uint16_t kSyncWindowLength = 0x1007;          // UNSIGNED32, µs
inline constexpr uint16_t kSyncCounterOverflow = 0x1019;       // UNSIGNED8: 0 → DLC 0, 2..240 → counter
}  // namespace od

/// SYNC without counter (0x1019 = 0): `080#`.
inline can_frame sync_frame() { return make_frame(cob::kSync, {}); }
/// SYNC with counter (0x1019 = 2..240): `080#cc`, counter 1..overflow.
inline can_frame sync_frame(uint8_t counter) { return make_frame(cob::kSync, {counter}); }

/// The SYNC counter of CiA 301: 1, 2, …, overflow, 1, … (overflow = 0x1019, 2..240).
class SyncCounter {
 public:
  explicit SyncCounter(uint8_t overflow) : overflow_(overflow < 2 ? 2 : overflow) {}
  /// Counter value for the next SYNC.
  uint8_t next() {
    counter_ = counter_ >= overflow_ ? 1 : static_cast<uint8_t>(counter_ + 1);
    return counter_;
  }

 private:
  uint8_t overflow_;
  uint8_t counter_ = 0;
};

}  // namespace torquelab::canopen
