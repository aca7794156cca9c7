#include "hal/can/canopen/sdo.h"

#include <cstdio>

#include "hal/can/canopen/cob_id.h"

namespace torquelab::canopen {
namespace {

can_frame sdo_frame(int node, uint8_t cs, uint16_t index, uint8_t sub, uint32_t data) {
  can_frame f = make_frame(sdo_request_id(node), {cs, 0, 0, sub, 0, 0, 0, 0});
  put_le16(f.data + 1, index);
  put_le32(f.data + 4, data);
  return f;
}

SdoResult malformed(const SdoRequest& r, const can_frame& reply, uint32_t client_abort, const char* fmt_what,
                    const std::string& detail) {
  SdoResult res;
  res.outcome = SdoOutcome::Malformed;
  res.abort_code = client_abort;
  char buf[256];
  std::snprintf(buf, sizeof buf, "SDO %s 0x%04X:%02X of node %d: reply %s %s%s", r.is_upload ? "upload" : "download",
                r.index, r.subindex, r.node, to_string(reply).c_str(), fmt_what, detail.c_str());
  res.error = buf;
  return res;
}

std::string fmt(const char* f, unsigned a, unsigned b = 0, unsigned c = 0, unsigned d = 0) {
  char buf[160];
  std::snprintf(buf, sizeof buf, f, a, b, c, d);
  return buf;
}

}  // namespace

const char* to_string(SdoOutcome o) {
  switch (o) {
    case SdoOutcome::Uploaded: return "uploaded";
    case SdoOutcome::Downloaded: return "download confirmed";
    case SdoOutcome::Aborted: return "aborted";
    case SdoOutcome::Malformed: return "malformed reply";
    case SdoOutcome::TimedOut: return "timed out";
  }
  return "?";
}

can_frame encode(const SdoRequest& r) {
  if (r.is_upload) return sdo_frame(r.node, 0x40, r.index, r.subindex, 0);
  const int size = r.data.size;
  if (size < 1 || size > 4) detail::contract_violation("SDO expedited download size must be 1..4", size);
  // ccs = 1 (0x20), e = s = 1, n = unused bytes of the four.
  const auto cs = static_cast<uint8_t>(0x23 | ((4 - size) << 2));
  const uint32_t mask = size == 4 ? 0xFFFFFFFFu : ((1u << (8 * size)) - 1);
  return sdo_frame(r.node, cs, r.index, r.subindex, r.data.bits & mask);
}

can_frame sdo_abort_frame(const SdoRequest& r, uint32_t code) {
  return sdo_frame(r.node, 0x80, r.index, r.subindex, code);
}

int32_t SdoResult::as_signed() const {
  switch (size) {
    case 1: return static_cast<int8_t>(value);
    case 2: return static_cast<int16_t>(value);
    case 3: return (value & 0x800000u) ? static_cast<int32_t>(value | 0xFF000000u) : static_cast<int32_t>(value);
    default: return static_cast<int32_t>(value);
  }
}

SdoResult decode_sdo_response(const SdoRequest& r, const can_frame& reply) {
  const auto id = standard_id(reply);
  const uint16_t expected_id = sdo_response_id(r.node);
  if (!id || *id != expected_id)
    return malformed(r, reply, 0, "is not an SDO response of that node",
                     fmt(" (expected a standard data frame on 0x%03X)", expected_id));
  if (reply.len < 4)
    return malformed(r, reply, sdo_abort::kCommandSpecifier, "is too short",
                     fmt(": DLC %u, expected at least 4", reply.len));

  const uint8_t cs = reply.data[0];
  const uint16_t index = get_le16(reply.data + 1);
  const uint8_t sub = reply.data[3];
  SdoResult res;
  res.index = index;
  res.subindex = sub;

  if (cs == 0x80) {
    if (reply.len < 8) return malformed(r, reply, 0, "is a truncated abort", fmt(": DLC %u, expected 8", reply.len));
    res.outcome = SdoOutcome::Aborted;
    res.abort_code = get_le32(reply.data + 4);
    const char* text = sdo_abort_text(res.abort_code);
    char buf[256];
    std::snprintf(buf, sizeof buf, "SDO %s 0x%04X:%02X of node %d aborted by the server: 0x%08X %s",
                  r.is_upload ? "upload" : "download", r.index, r.subindex, r.node, res.abort_code,
                  text ? text : "(not a CiA 301 abort code)");
    res.error = buf;
    return res;
  }

  const bool is_upload_response = (cs & 0xE0) == 0x40;
  const bool is_download_response = cs == 0x60;
  if (!is_upload_response && !is_download_response)
    return malformed(r, reply, sdo_abort::kCommandSpecifier, "has an invalid command specifier",
                     fmt(" 0x%02X (expected 0x%02X or 0x80 abort)", cs, r.is_upload ? 0x43 : 0x60));
  if (r.is_upload != is_upload_response)
    return malformed(r, reply, sdo_abort::kCommandSpecifier,
                     r.is_upload ? "is a download response" : "is an upload response",
                     fmt(r.is_upload ? " (command specifier 0x%02X, expected an upload response 0x4x)"
                                     : " (command specifier 0x%02X, expected 0x60)",
                         cs));
  if (index != r.index || sub != r.subindex)
    return malformed(r, reply, sdo_abort::kParameterIncompatible, "echoes the wrong object",
                     fmt(" 0x%04X:%02X (expected 0x%04X:%02X)", index, sub, r.index, r.subindex));

  if (is_download_response) {
    res.outcome = SdoOutcome::Downloaded;
    return res;
  }
  // Upload initiate response.
  if (!(cs & 0x02))
    return malformed(r, reply, sdo_abort::kCommandSpecifier, "starts a segmented upload",
                     fmt(" (command specifier 0x%02X, size %u): only expedited transfers are supported", cs,
                         reply.len >= 8 ? get_le32(reply.data + 4) : 0));
  int size = (cs & 0x01) ? 4 - ((cs >> 2) & 0x03) : (r.expected_size ? r.expected_size : 4);
  if ((cs & 0x01) && r.expected_size && size < r.expected_size)
    return malformed(r, reply, sdo_abort::kLengthMismatch, "has the wrong size",
                     fmt(": %u data bytes, expected %u", size, r.expected_size));
  if (reply.len < 4 + size)
    return malformed(r, reply, sdo_abort::kLengthMismatch, "is too short for its data",
                     fmt(": DLC %u, expected at least %u for %u data bytes", reply.len, 4 + size, size));
  // Longer than the object (some devices answer every upload as UNSIGNED32, 0x43): the value is
  // the low bytes, as python-canopen takes it, provided the bytes beyond carry nothing — all
  // zero (zero-extended) or all 0xFF with the kept part negative (sign-extended).
  const int keep = (cs & 0x01) && r.expected_size ? r.expected_size : size;
  if (keep < size) {
    const bool negative = reply.data[4 + keep - 1] & 0x80;
    bool zero = true, ones = true;
    for (int i = keep; i < size; ++i) {
      zero = zero && reply.data[4 + i] == 0x00;
      ones = ones && reply.data[4 + i] == 0xFF;
    }
    if (!zero && !(ones && negative))
      return malformed(r, reply, sdo_abort::kLengthMismatch, "has the wrong size",
                       fmt(": %u data bytes, expected %u (the bytes beyond are not a zero or sign extension)", size,
                           r.expected_size));
  }
  res.outcome = SdoOutcome::Uploaded;
  res.size = static_cast<uint8_t>(keep);
  res.value = 0;
  for (int i = 0; i < keep; ++i) res.value |= static_cast<uint32_t>(reply.data[4 + i]) << (8 * i);
  return res;
}

const char* sdo_abort_text(uint32_t code) {
  switch (code) {
    case 0x05030000: return "toggle bit not alternated";
    case 0x05040000: return "SDO protocol timed out";
    case 0x05040001: return "client/server command specifier invalid or unknown";
    case 0x05040002: return "invalid block size (block mode)";
    case 0x05040003: return "invalid sequence number (block mode)";
    case 0x05040004: return "CRC error (block mode)";
    case 0x05040005: return "out of memory";
    case 0x06010000: return "unsupported access to an object";
    case 0x06010001: return "read of a write-only object";
    case 0x06010002: return "write of a read-only object";
    case 0x06020000: return "object does not exist in the object dictionary";
    case 0x06040041: return "object cannot be mapped into a PDO";
    case 0x06040042: return "mapped objects would exceed the PDO length (64 bit)";
    case 0x06040043: return "general parameter incompatibility";
    case 0x06040047: return "general internal incompatibility in the device";
    case 0x06060000: return "access failed: hardware error";
    case 0x06070010: return "data type / length mismatch";
    case 0x06070012: return "data type / length mismatch: too long";
    case 0x06070013: return "data type / length mismatch: too short";
    case 0x06090011: return "sub-index does not exist";
    case 0x06090030: return "invalid value for the parameter";
    case 0x06090031: return "invalid value: too high";
    case 0x06090032: return "invalid value: too low";
    case 0x06090036: return "invalid value: maximum less than minimum";
    case 0x060A0023: return "resource not available: SDO connection";
    case 0x08000000: return "general error";
    case 0x08000020: return "data cannot be transferred or stored to the application";
    case 0x08000021: return "data cannot be transferred or stored because of local control";
    case 0x08000022: return "data cannot be transferred or stored because of the present device state";
    case 0x08000023: return "object dictionary not present or its dynamic generation failed";
    case 0x08000024: return "no data available";
  }
  return nullptr;
}

can_frame SdoTransfer::start(const SdoRequest& r, int64_t now_ns) {
  if (pending_) detail::contract_violation("SDO transfer already pending for node", request_.node);
  request_ = r;
  started_ns_ = now_ns;
  pending_ = true;
  return encode(r);
}

std::optional<SdoTransfer::Event> SdoTransfer::on_frame(const can_frame& f) {
  if (!pending_) return std::nullopt;
  const auto id = standard_id(f);
  if (!id || *id != sdo_response_id(request_.node)) return std::nullopt;
  pending_ = false;
  Event e{decode_sdo_response(request_, f), std::nullopt};
  if (e.result.outcome == SdoOutcome::Malformed && e.result.abort_code != 0)
    e.send = sdo_abort_frame(request_, e.result.abort_code);
  return e;
}

std::optional<SdoTransfer::Event> SdoTransfer::check_timeout(int64_t now_ns) {
  if (!pending_ || now_ns - started_ns_ < timeout_ns_) return std::nullopt;
  pending_ = false;
  Event e;
  e.result.outcome = SdoOutcome::TimedOut;
  e.result.index = request_.index;
  e.result.subindex = request_.subindex;
  e.result.abort_code = sdo_abort::kTimeout;
  char buf[160];
  std::snprintf(buf, sizeof buf, "SDO %s 0x%04X:%02X of node %d: no reply within %lld ms",
                request_.is_upload ? "upload" : "download", request_.index, request_.subindex, request_.node,
                static_cast<long long>(timeout_ns_ / 1'000'000));
  e.result.error = buf;
  e.send = sdo_abort_frame(request_, sdo_abort::kTimeout);
  return e;
}

}  // namespace torquelab::canopen
