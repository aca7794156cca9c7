// The SocketCAN receive rule for one raw socket (docs/canopen.md §11), written once: the
// kernel applies it to PF_CAN sockets (net/can/af_can.c, net/can/raw.c), HubPort applies this
// function to reproduce it. Pure functions, no state, real-time safe.
//
// Data frames (CAN_ERR_FLAG clear), for one filter f:
//   match(f) = ((frame.can_id & m) == (f.can_id & m)) XOR (f.can_id has CAN_INV_FILTER)
//   where m = f.can_mask, except the kernel's "SFF only" adjustment: if m has CAN_EFF_FLAG
//   and f.can_id does not, m is reduced to CAN_SFF_MASK | CAN_EFF_FLAG | CAN_RTR_FLAG.
//   Put CAN_EFF_FLAG / CAN_RTR_FLAG into m to tell 11- from 29-bit and RTR from data frames;
//   without them in m, a filter matches either kind.
//   FilterMode::any  (default): accepted if any filter matches (OR).
//   FilterMode::join (CAN_RAW_JOIN_FILTERS): accepted if every filter matches (AND).
//   An empty list accepts nothing; the default list {{0, 0}} accepts every data frame.
//   A filter with CAN_ERR_FLAG in its mask is, in the kernel, an error-frame subscription:
//   it never matches a data frame (and so blocks a JOIN). Error-frame subscriptions through
//   CAN_RAW_FILTER are not reproduced; use the error mask.
//
// Error frames (CAN_ERR_FLAG set) never pass through the filters: they are delivered iff
//   (frame.can_id & err_mask & CAN_ERR_MASK) != 0, so the default mask 0 receives none.
#pragma once

#include <linux/can.h>
#include <linux/can/error.h>

#include <span>
#include <vector>

#include "hal/can/port/can_port.h"

namespace torquelab::can {

// The kernel's default filter list for a new CAN_RAW socket: accept every data frame.
inline std::vector<can_filter> default_filters() { return {can_filter{0, 0}}; }

// Does a data frame pass `filters` combined by `mode`? Error frames: always false.
bool accepts(std::span<const can_filter> filters, FilterMode mode, const can_frame& frame);

// Does an error frame pass the error mask? Data frames: always false.
bool accepts_error(can_err_mask_t err_mask, const can_frame& frame);

// The full per-socket decision: error frames by the mask, data frames by the filters.
inline bool delivers(std::span<const can_filter> filters, FilterMode mode, can_err_mask_t err_mask,
                     const can_frame& frame) {
  return (frame.can_id & CAN_ERR_FLAG) ? accepts_error(err_mask, frame) : accepts(filters, mode, frame);
}

}  // namespace torquelab::can
