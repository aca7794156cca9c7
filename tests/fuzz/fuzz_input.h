// The fuzz targets' input, read front to back: each target decodes the fuzzer's bytes with this
// (a selector byte, then fields, then the rest), and seeds.cpp writes the seed corpora in the
// same layout. Past the end every read returns zeros, so any byte string is a valid input.
#pragma once

#include <linux/can.h>

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <algorithm>
#include <span>
#include <string>
#include <vector>

namespace torquelab::fuzz {

class Input {
 public:
  Input(const uint8_t* data, size_t size) : p_(data), n_(size) {}

  size_t left() const { return n_ - i_; }
  uint8_t u8() { return i_ < n_ ? p_[i_++] : 0; }
  uint16_t u16() { return static_cast<uint16_t>(u8() | (u8() << 8)); }
  uint32_t u32() { return u16() | (static_cast<uint32_t>(u16()) << 16); }
  uint64_t u64() { return u32() | (static_cast<uint64_t>(u32()) << 32); }
  int64_t i64() { return static_cast<int64_t>(u64()); }
  double f64() {
    const uint64_t bits = u64();
    double d;
    std::memcpy(&d, &bits, sizeof d);
    return d;
  }
  /// A received classical frame: can_id (4 bytes, flags included), len (≤ 8, as every port
  /// delivers: CanPort contract), 8 data bytes.
  can_frame frame() {
    can_frame f{};
    f.can_id = u32();
    f.len = static_cast<uint8_t>(u8() % (CAN_MAX_DLEN + 1));
    for (auto& b : f.data) b = u8();
    return f;
  }
  /// The next `count` bytes (fewer at the end).
  std::span<const uint8_t> take(size_t count) {
    count = std::min(count, left());
    const std::span<const uint8_t> s(p_ + i_, count);
    i_ += count;
    return s;
  }
  std::span<const uint8_t> rest() { return take(left()); }
  std::string text(size_t count) {
    const auto s = take(count);
    return std::string(s.begin(), s.end());
  }

 private:
  const uint8_t* p_;
  size_t n_;
  size_t i_ = 0;
};

/// The writer of the same layout (seeds.cpp).
class Output {
 public:
  Output& u8(uint8_t v) { return bytes_.push_back(v), *this; }
  Output& u16(uint16_t v) { return u8(static_cast<uint8_t>(v)).u8(static_cast<uint8_t>(v >> 8)); }
  Output& u32(uint32_t v) { return u16(static_cast<uint16_t>(v)).u16(static_cast<uint16_t>(v >> 16)); }
  Output& u64(uint64_t v) { return u32(static_cast<uint32_t>(v)).u32(static_cast<uint32_t>(v >> 32)); }
  Output& f64(double d) {
    uint64_t bits;
    std::memcpy(&bits, &d, sizeof d);
    return u64(bits);
  }
  Output& frame(const can_frame& f) {
    u32(f.can_id).u8(f.len);
    for (uint8_t b : f.data) u8(b);
    return *this;
  }
  Output& raw(std::span<const uint8_t> b) { return bytes_.insert(bytes_.end(), b.begin(), b.end()), *this; }
  const std::vector<uint8_t>& bytes() const { return bytes_; }

 private:
  std::vector<uint8_t> bytes_;
};

/// A fuzz target's own oracle failed: print and abort (libFuzzer records the input as a crash).
[[noreturn]] inline void fail(const char* target, const std::string& what) {
  std::fprintf(stderr, "%s: %s\n", target, what.c_str());
  std::abort();
}

}  // namespace torquelab::fuzz
