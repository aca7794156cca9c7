// Expedited SDO client (CiA 301; docs/canopen.md §3): encode download (write, 1–4 bytes)
// and upload (read) requests, decode the server's response against the request it answers,
// and track one pending transfer with a timeout (time is an argument; no clock inside).
//
// Frame layout, always DLC 8 from the client: byte 0 command specifier, bytes 1–2 index
// (little-endian), byte 3 sub-index, bytes 4–7 data (little-endian, unused bytes 0) or abort
// code (UNSIGNED32 little-endian). Initiate byte 0: bits 7–5 ccs/scs, bits 3–2 n = unused
// data bytes, bit 1 e = expedited, bit 0 s = size indicated.
//   download request  0x23 / 0x27 / 0x2B / 0x2F  (4 / 3 / 2 / 1 bytes)
//   download response 0x60
//   upload request    0x40;  upload response 0x43 / 0x47 / 0x4B / 0x4F, 0x42 (size not indicated)
//   abort             0x80 (either side)
// Segmented and block transfers are not supported: a segmented upload response (0x41) is
// reported as Malformed and the client aborts it.
#pragma once

#include <cstdint>
#include <optional>
#include <string>

#include "hal/can/canopen/frame.h"

namespace torquelab::canopen {

/// Value of an expedited download: the raw bits (two's complement for signed types) and the
/// OD type's size in bytes (1..4). Build it with the typed makers so the size follows the
/// OD type, not the C++ literal: SdoData::i8(10) for 0x6060, SdoData::u16(100) for 0x1017.
struct SdoData {
  uint32_t bits = 0;
  uint8_t size = 4;  // 1..4

  static constexpr SdoData u8(uint8_t v) { return {v, 1}; }
  static constexpr SdoData i8(int8_t v) { return {static_cast<uint8_t>(v), 1}; }
  static constexpr SdoData u16(uint16_t v) { return {v, 2}; }
  static constexpr SdoData i16(int16_t v) { return {static_cast<uint16_t>(v), 2}; }
  static constexpr SdoData u32(uint32_t v) { return {v, 4}; }
  static constexpr SdoData i32(int32_t v) { return {static_cast<uint32_t>(v), 4}; }
};

/// One client request to the SDO server of `node`.
struct SdoRequest {
  int node = 0;  // 1..127
  uint16_t index = 0;
  uint8_t subindex = 0;
  bool is_upload = false;     // true: read; false: write `data`
  SdoData data{};             // download only
  uint8_t expected_size = 0;  // upload only: the OD type's size in bytes (1..4), 0 = accept any

  static constexpr SdoRequest download(int node, uint16_t index, uint8_t sub, SdoData d) {
    return {node, index, sub, false, d, 0};
  }
  static constexpr SdoRequest upload(int node, uint16_t index, uint8_t sub, uint8_t expected = 0) {
    return {node, index, sub, true, {}, expected};
  }
};

/// The request frame on 0x600 + node. Pre: valid node, data.size 1..4 (aborts otherwise).
can_frame encode(const SdoRequest& r);
/// Client abort of the transfer `r` with `code` (e.g. 0x05040000 after a timeout).
can_frame sdo_abort_frame(const SdoRequest& r, uint32_t code);

enum class SdoOutcome : uint8_t {
  Uploaded,    // upload response: value/size valid
  Downloaded,  // download confirmed (0x60)
  Aborted,     // the server aborted: abort_code
  Malformed,   // reply does not answer the request: error names what and what was expected
  TimedOut,    // no reply within the timeout (SdoTransfer only); abort_code = 0x05040000
};
const char* to_string(SdoOutcome o);

struct SdoResult {
  SdoOutcome outcome = SdoOutcome::Malformed;
  uint16_t index = 0;  // as echoed by the reply
  uint8_t subindex = 0;
  uint32_t value = 0;  // Uploaded: raw bits, zero-extended
  uint8_t size = 0;    // Uploaded: data length in bytes
  /// Aborted: the server's code. Malformed / TimedOut: the code the client sends in its own
  /// abort (0 = send nothing: the frame was not a reply of this server at all).
  uint32_t abort_code = 0;
  std::string error;  // Aborted / Malformed / TimedOut: human-readable reason

  bool ok() const { return outcome == SdoOutcome::Uploaded || outcome == SdoOutcome::Downloaded; }
  /// Uploaded value sign-extended from `size` bytes (for INTEGER8/16/32 objects).
  int32_t as_signed() const;
};

/// Decodes `reply` as the answer to `request`. Checks, in order: standard data frame on
/// 0x580 + node; DLC ≥ 4; command specifier valid for the request (upload ↔ 0x4x,
/// download ↔ 0x60, 0x80 abort for either); echoed index/sub-index (not checked on an abort:
/// with one transfer per server an abort always ends the pending one); data length
/// (expedited upload accepts DLC ≥ 4 + length; an abort needs DLC 8); size against
/// request.expected_size. Pure; allocates only for the error text.
SdoResult decode_sdo_response(const SdoRequest& request, const can_frame& reply);

/// CiA 301 text of an SDO abort code; nullptr when the code is not a standard one.
const char* sdo_abort_text(uint32_t code);

namespace sdo_abort {
inline constexpr uint32_t kToggleBit = 0x05030000;
inline constexpr uint32_t kTimeout = 0x05040000;
inline constexpr uint32_t kCommandSpecifier = 0x05040001;
inline constexpr uint32_t kParameterIncompatible = 0x06040043;
inline constexpr uint32_t kLengthMismatch = 0x06070010;
inline constexpr uint32_t kDeviceState = 0x08000022;
inline constexpr uint32_t kNoObject = 0x06020000;    // object does not exist in the OD
inline constexpr uint32_t kNoSubindex = 0x06090011;  // sub-index does not exist
}  // namespace sdo_abort

/// One outstanding expedited transfer to one server (CiA 301 allows only one per server).
/// Times are monotonic nanoseconds from any fixed origin, passed in by the caller.
class SdoTransfer {
 public:
  /// 100–500 ms is usual; 300 ms is the common default.
  explicit SdoTransfer(int64_t timeout_ns = 300'000'000) : timeout_ns_(timeout_ns) {}

  /// Starts `r`, returns the frame to send. Pre: !pending() (aborts otherwise).
  can_frame start(const SdoRequest& r, int64_t now_ns);
  bool pending() const { return pending_; }
  const SdoRequest& request() const { return request_; }

  struct Event {
    SdoResult result;
    std::optional<can_frame> send;  // the client's abort frame, when the protocol needs one
  };
  /// Offers a received frame. nullopt when nothing is pending or the frame is not an SDO
  /// response of this server (ID ≠ 0x580 + node); otherwise the transfer ends with the
  /// decoded result (Malformed replies come with the abort frame to send).
  std::optional<Event> on_frame(const can_frame& f);
  /// nullopt while within the timeout; at now − start ≥ timeout the transfer ends TimedOut
  /// with the abort frame 0x05040000 to send.
  std::optional<Event> check_timeout(int64_t now_ns);

 private:
  int64_t timeout_ns_;
  int64_t started_ns_ = 0;
  bool pending_ = false;
  SdoRequest request_{};
};

}  // namespace torquelab::canopen
