// Test support: frames in the can-utils `ID#DATA` notation of docs/canopen.md, so expected
// frames are copied as text from the reference. Parser and printer are written here, apart
// from the library's own formatter, so a bug there cannot hide one in the codecs.
#pragma once

#include <gtest/gtest.h>
#include <linux/can.h>

#include <cstdio>
#include <stdexcept>
#include <string>
#include <string_view>

namespace torquelab::canopen::test {

inline int hex_digit(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  throw std::invalid_argument(std::string("not a hex digit: '") + c + "'");
}

/// "605#2F6060000A000000" → frame; 3 ID digits = 11-bit, 8 = 29-bit; "#R" = RTR; "080#" = DLC 0.
inline can_frame parse_frame(std::string_view text) {
  const size_t hash = text.find('#');
  if (hash == std::string_view::npos || (hash != 3 && hash != 8))
    throw std::invalid_argument("frame text needs 3 or 8 ID digits then '#': " + std::string(text));
  can_frame f{};
  for (size_t i = 0; i < hash; ++i) f.can_id = (f.can_id << 4) | hex_digit(text[i]);
  if (hash == 8) f.can_id |= CAN_EFF_FLAG;
  std::string_view data = text.substr(hash + 1);
  if (data == "R") {
    f.can_id |= CAN_RTR_FLAG;
    return f;
  }
  if (data.size() % 2 != 0 || data.size() > 16)
    throw std::invalid_argument("frame data must be 0..8 whole bytes: " + std::string(text));
  f.len = static_cast<uint8_t>(data.size() / 2);
  for (size_t i = 0; i < f.len; ++i)
    f.data[i] = static_cast<uint8_t>(hex_digit(data[2 * i]) * 16 + hex_digit(data[2 * i + 1]));
  return f;
}

inline std::string frame_text(const can_frame& f) {
  char buf[64];
  int n = (f.can_id & CAN_EFF_FLAG) ? std::snprintf(buf, sizeof buf, "%08X#", f.can_id & CAN_EFF_MASK)
                                    : std::snprintf(buf, sizeof buf, "%03X#", f.can_id & CAN_SFF_MASK);
  if (f.can_id & CAN_RTR_FLAG) return std::string(buf) + "R";
  for (int i = 0; i < f.len && i < 8; ++i) n += std::snprintf(buf + n, sizeof buf - n, "%02X", f.data[i]);
  return buf;
}

/// Same ID and flags, same DLC, same data bytes (bytes beyond the DLC are not compared).
inline ::testing::AssertionResult FrameIs(const char* actual_expr, const char*, const can_frame& actual,
                                          std::string_view expected_text) {
  const can_frame e = parse_frame(expected_text);
  bool same = actual.can_id == e.can_id && actual.len == e.len;
  for (int i = 0; same && i < e.len; ++i) same = actual.data[i] == e.data[i];
  if (same) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure() << actual_expr << " is " << frame_text(actual) << ", expected " << expected_text;
}

}  // namespace torquelab::canopen::test

#define EXPECT_FRAME(actual, text) EXPECT_PRED_FORMAT2(::torquelab::canopen::test::FrameIs, actual, text)
