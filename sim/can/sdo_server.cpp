#include "sim/can/sdo_server.h"

#include "hal/can/canopen/cob_id.h"
#include "hal/can/canopen/frame.h"

namespace torquelab::can::emulator {

using canopen::get_le16;
using canopen::get_le32;
using canopen::put_le16;
using canopen::put_le32;

can_frame sdo_server_abort(int node, uint16_t index, uint8_t sub, uint32_t code) {
  can_frame f{};
  f.can_id = canopen::sdo_response_id(node);
  f.len = 8;
  f.data[0] = 0x80;
  put_le16(f.data + 1, index);
  f.data[3] = sub;
  put_le32(f.data + 4, code);
  return f;
}

std::optional<can_frame> sdo_serve(int node, ObjectDictionary& od, SdoWriteHooks* hooks, const can_frame& rq,
                                   bool u32_replies) {
  if (rq.len != 8) return std::nullopt;
  const uint8_t b0 = rq.data[0];
  const uint16_t index = get_le16(rq.data + 1);
  const uint8_t sub = rq.data[3];
  const int ccs = b0 >> 5;

  can_frame rs{};
  rs.can_id = canopen::sdo_response_id(node);
  rs.len = 8;
  put_le16(rs.data + 1, index);
  rs.data[3] = sub;

  if (ccs == 4) return std::nullopt;  // client abort: the transfer simply ends
  if (ccs == 2) {                     // initiate upload
    if (const uint32_t code = od.check_read(index, sub)) return sdo_server_abort(node, index, sub, code);
    const OdEntry* e = od.find(index, sub);
    const int n = u32_replies ? 4 : od_size(e->type);
    rs.data[0] = static_cast<uint8_t>(0x43 | ((4 - n) << 2));
    uint32_t raw = ObjectDictionary::to_raw(e->type, e->value);
    if (u32_replies && od_size(e->type) < 4) raw &= od_size(e->type) == 1 ? 0xFFu : 0xFFFFu;  // zero-extended
    put_le32(rs.data + 4, raw);
    return rs;
  }
  if (ccs == 1) {  // initiate download
    const bool expedited = b0 & 0x02, size_indicated = b0 & 0x01;
    if (!expedited) {
      if (size_indicated && get_le32(rq.data + 4) > 4)
        return sdo_server_abort(node, index, sub, abort_code::kLengthTooHigh);
      return sdo_server_abort(node, index, sub, abort_code::kCommandSpecifier);
    }
    const int size = size_indicated ? 4 - ((b0 >> 2) & 3) : 0;
    int64_t value = 0;
    if (const uint32_t code = od.check_write(index, sub, get_le32(rq.data + 4), size, value))
      return sdo_server_abort(node, index, sub, code);
    OdEntry* e = od.find(index, sub);
    if (hooks)
      if (const uint32_t code = hooks->validate_write(*e, value)) return sdo_server_abort(node, index, sub, code);
    e->value = value;
    if (hooks) hooks->after_write(*e);
    rs.data[0] = 0x60;
    return rs;
  }
  return sdo_server_abort(node, index, sub, abort_code::kCommandSpecifier);
}

}  // namespace torquelab::can::emulator
