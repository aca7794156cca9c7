#include "hal/can/canopen/frame.h"

#include <cstdio>

namespace torquelab::canopen {

std::string to_string(const can_frame& f) {
  char buf[64];
  int n = (f.can_id & CAN_EFF_FLAG) ? std::snprintf(buf, sizeof buf, "%08X#", f.can_id & CAN_EFF_MASK)
                                    : std::snprintf(buf, sizeof buf, "%03X#", f.can_id & CAN_SFF_MASK);
  if (f.can_id & CAN_RTR_FLAG) {
    std::snprintf(buf + n, sizeof buf - n, "R");
    return buf;
  }
  const int len = f.len <= CAN_MAX_DLEN ? f.len : CAN_MAX_DLEN;
  for (int i = 0; i < len; ++i) n += std::snprintf(buf + n, sizeof buf - n, "%02X", f.data[i]);
  return buf;
}

}  // namespace torquelab::canopen
