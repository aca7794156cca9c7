// Object dictionary of an emulated CANopen slave (CiA 301; docs/canopen.md §3, §4): typed
// entries with access rights, value ranges and PDO mappability, and the checks an SDO server
// or a PDO mapping makes against them, each refusal as its CiA 301 abort code.
//
// Values are held as int64_t in their natural sign (INTEGERn sign-extended, UNSIGNEDn
// zero-extended). Only the fixed-size types a drive's process and configuration objects use
// are supported (no strings, no domains): every value travels in one expedited SDO.
#pragma once

#include <cstdint>
#include <vector>

namespace torquelab::can::emulator {

enum class OdType : uint8_t { U8, I8, U16, I16, U32, I32 };
/// Size in bytes (1, 2 or 4).
int od_size(OdType t);
bool od_signed(OdType t);

enum class OdAccess : uint8_t {
  ReadOnly,   // the device updates it; SDO write → 0x06010002
  WriteOnly,  // SDO read → 0x06010001
  ReadWrite,
  Const,  // never changes; SDO write → 0x06010002
};

/// Whether an object may be mapped into a PDO, and into which direction.
enum class OdPdo : uint8_t { None, Rx, Tx };  // Rx: into an RPDO (master writes it), Tx: into a TPDO

struct OdEntry {
  uint16_t index = 0;
  uint8_t sub = 0;
  OdType type = OdType::U32;
  OdAccess access = OdAccess::ReadOnly;
  OdPdo pdo = OdPdo::None;
  int64_t min = 0;  // inclusive value range checked on every write (SDO or RPDO)
  int64_t max = 0;
  int64_t default_value = 0;
  int64_t value = 0;
};

namespace abort_code {
inline constexpr uint32_t kCommandSpecifier = 0x05040001;
inline constexpr uint32_t kReadOfWriteOnly = 0x06010001;
inline constexpr uint32_t kWriteOfReadOnly = 0x06010002;
inline constexpr uint32_t kNoObject = 0x06020000;
inline constexpr uint32_t kNotMappable = 0x06040041;
inline constexpr uint32_t kPdoTooLong = 0x06040042;
inline constexpr uint32_t kLengthMismatch = 0x06070010;
inline constexpr uint32_t kLengthTooHigh = 0x06070012;
inline constexpr uint32_t kLengthTooLow = 0x06070013;
inline constexpr uint32_t kNoSubindex = 0x06090011;
inline constexpr uint32_t kInvalidValue = 0x06090030;
inline constexpr uint32_t kValueTooHigh = 0x06090031;
inline constexpr uint32_t kValueTooLow = 0x06090032;
inline constexpr uint32_t kDeviceState = 0x08000022;
}  // namespace abort_code

class ObjectDictionary {
 public:
  /// Adds an entry with value = default_value. Throws std::invalid_argument naming the
  /// object on a duplicate (index, sub), an empty range, or a default outside its range.
  /// Configuration time only (allocates).
  void add(OdEntry e);

  OdEntry* find(uint16_t index, uint8_t sub);
  const OdEntry* find(uint16_t index, uint8_t sub) const;
  bool has_index(uint16_t index) const;

  /// Value of an existing entry; aborts (programmer error) when it does not exist.
  int64_t get(uint16_t index, uint8_t sub) const;
  /// Device-side update of an existing entry, bypassing access and range (the device owns
  /// its read-only objects). Aborts when the entry does not exist.
  void set(uint16_t index, uint8_t sub, int64_t value);
  /// value = default_value for every entry with lo ≤ index ≤ hi (NMT resets).
  void reset(uint16_t lo, uint16_t hi);

  /// 0, or why an SDO read of (index, sub) is refused (0x06020000, 0x06090011, 0x06010001).
  uint32_t check_read(uint16_t index, uint8_t sub) const;
  /// 0, or why an SDO write is refused, checked in the order existence, access, length
  /// (`size` = bytes the client indicated, 0 = not indicated), range. On success `value`
  /// holds the decoded value (sign-extended for INTEGERn). Does not store it.
  uint32_t check_write(uint16_t index, uint8_t sub, uint32_t raw, int size, int64_t& value) const;

  /// Raw little-endian bits of a value of type t (two's complement, masked to its size).
  static uint32_t to_raw(OdType t, int64_t value);
  /// Value from the raw bits of a t (sign-extended for INTEGERn).
  static int64_t from_raw(OdType t, uint32_t raw);

 private:
  std::vector<OdEntry> entries_;  // sorted by (index, sub)
};

}  // namespace torquelab::can::emulator
