#include "hal/can/port/filter.h"

namespace torquelab::can {
namespace {

constexpr canid_t kEffRtrFlags = CAN_EFF_FLAG | CAN_RTR_FLAG;

bool matches(const can_filter& f, canid_t id) {
  canid_t mask = f.can_mask;
  if (mask & CAN_ERR_FLAG) return false;  // an error-frame subscription in the kernel
  const bool inverted = (f.can_id & CAN_INV_FILTER) != 0;
  // af_can.c: a mask that tests the EFF flag on an SFF filter only looks at the 11 ID bits.
  if ((mask & CAN_EFF_FLAG) && !(f.can_id & CAN_EFF_FLAG)) mask &= (CAN_SFF_MASK | kEffRtrFlags);
  const bool equal = (id & mask) == (f.can_id & mask);
  return equal != inverted;
}

}  // namespace

bool accepts(std::span<const can_filter> filters, FilterMode mode, const can_frame& frame) {
  if (frame.can_id & CAN_ERR_FLAG) return false;
  if (filters.empty()) return false;
  if (mode == FilterMode::join) {
    for (const can_filter& f : filters)
      if (!matches(f, frame.can_id)) return false;
    return true;
  }
  for (const can_filter& f : filters)
    if (matches(f, frame.can_id)) return true;
  return false;
}

bool accepts_error(can_err_mask_t err_mask, const can_frame& frame) {
  if (!(frame.can_id & CAN_ERR_FLAG)) return false;
  return (frame.can_id & err_mask & CAN_ERR_MASK) != 0;
}

}  // namespace torquelab::can
