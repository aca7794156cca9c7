#include "hal/can/canopen/emcy.h"

#include <cstdio>

#include "hal/can/canopen/cob_id.h"

namespace torquelab::canopen {

Decoded<Emcy> decode_emcy(const can_frame& f) {
  char msg[160];
  const auto id = standard_id(f);
  const CobInfo info = classify_cob_id(id.value_or(0));
  if (!id || info.service != CobService::Emcy) {
    std::snprintf(msg, sizeof msg, "EMCY: frame %s is not on 0x081..0x0FF", to_string(f).c_str());
    return Decoded<Emcy>::failure(msg);
  }
  if (f.len < 3) {
    std::snprintf(msg, sizeof msg, "EMCY of node %d: DLC %d, expected 8 (at least 3)", info.node, f.len);
    return Decoded<Emcy>::failure(msg);
  }
  Emcy e;
  e.node = info.node;
  e.error_code = get_le16(f.data);
  e.error_register = f.data[2];
  for (int i = 3; i < f.len && i < 8; ++i) e.manufacturer[i - 3] = f.data[i];
  return e;
}

can_frame encode_emcy(const Emcy& e) {
  can_frame f = make_frame(emcy_id(e.node), {0, 0, e.error_register, e.manufacturer[0], e.manufacturer[1],
                                             e.manufacturer[2], e.manufacturer[3], e.manufacturer[4]});
  put_le16(f.data, e.error_code);
  return f;
}

const char* emcy_code_text(uint16_t code) {
  switch (code) {  // specific codes first
    case 0x0000: return "error reset / no error";
    case 0x2310: return "current: continuous over-current";
    case 0x3210: return "voltage: DC-link over-voltage";
    case 0x3220: return "voltage: DC-link under-voltage";
    case 0x4210: return "temperature: device over-temperature";
    case 0x7121: return "drive: motor blocked";
    case 0x7305: return "sensor: incremental sensor 1 fault";
    case 0x8110: return "monitoring: CAN overrun (objects lost)";
    case 0x8120: return "monitoring: CAN in error passive mode";
    case 0x8130: return "monitoring: heartbeat / life guard error";
    case 0x8140: return "monitoring: recovered from bus-off";
    case 0x8150: return "monitoring: CAN-ID collision";
    case 0x8210: return "monitoring: PDO not processed due to length error";
    case 0x8220: return "monitoring: PDO length exceeded";
    case 0x8230: return "monitoring: DAM MPDO not processed, destination object not available";
    case 0x8240: return "monitoring: unexpected SYNC data length";
    case 0x8250: return "monitoring: RPDO timeout";
    case 0x8611: return "monitoring: following error";
  }
  const unsigned hi = code >> 8;
  switch (hi) {  // two-digit classes
    case 0x00: return "no error";
    case 0x10: return "generic error";
    case 0x21: return "current, device input side";
    case 0x22: return "current inside the device";
    case 0x23: return "current, device output side";
    case 0x31: return "voltage: mains";
    case 0x32: return "voltage inside the device";
    case 0x33: return "voltage: output";
    case 0x41: return "temperature: ambient";
    case 0x42: return "temperature: device";
    case 0x50: return "device hardware";
    case 0x61: return "software: internal";
    case 0x62: return "software: user";
    case 0x63: return "software: data set";
    case 0x70: return "additional modules";
    case 0x81: return "monitoring: communication";
    case 0x82: return "monitoring: protocol error";
    case 0x90: return "external error";
    case 0xF0: return "additional functions";
    case 0xFF: return "device specific";
  }
  switch (code >> 12) {  // one-digit classes
    case 0x2: return "current";
    case 0x3: return "voltage";
    case 0x4: return "temperature";
    case 0x6: return "software";
    case 0x7: return "additional modules / drive";
    case 0x8: return "monitoring";
  }
  return "unknown error code class";
}

std::string error_register_text(uint8_t reg) {
  static constexpr const char* kBits[8] = {"generic",       "current",        "voltage",  "temperature",
                                           "communication", "device profile", "reserved", "manufacturer"};
  std::string s;
  for (int b = 0; b < 8; ++b) {
    if (!(reg & (1u << b))) continue;
    if (!s.empty()) s += ", ";
    s += kBits[b];
  }
  return s.empty() ? "none" : s;
}

}  // namespace torquelab::canopen
