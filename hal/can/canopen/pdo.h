// PDOs (CiA 301; docs/canopen.md §4): mapping entries, the SDO sequence that (re)maps a
// PDO, and packing / unpacking of a mapped PDO's data bytes.
//
// Objects: 0x1400+k / 0x1600+k RPDO(k+1) communication / mapping, 0x1800+k / 0x1A00+k TPDO(k+1).
// Mapping entry (UNSIGNED32) = (index << 16) | (subindex << 8) | bit_length; sub0 = count,
// total ≤ 64 bit. Data bytes are the mapped objects back to back, little-endian, in mapping
// order. Only byte-aligned objects (8, 16, 24, 32, … 64 bit) are supported: every CiA 402
// process object is one.
#pragma once

#include <array>
#include <cstdint>
#include <initializer_list>
#include <span>
#include <vector>

#include "hal/can/canopen/frame.h"
#include "hal/can/canopen/sdo.h"

namespace torquelab::canopen {

struct PdoMapEntry {
  uint16_t index = 0;
  uint8_t subindex = 0;
  uint8_t bits = 0;  // bit length of the object

  constexpr uint32_t value() const {
    return (static_cast<uint32_t>(index) << 16) | (static_cast<uint32_t>(subindex) << 8) | bits;
  }
  static constexpr PdoMapEntry from_value(uint32_t v) {
    return {static_cast<uint16_t>(v >> 16), static_cast<uint8_t>(v >> 8), static_cast<uint8_t>(v)};
  }
  friend constexpr bool operator==(const PdoMapEntry&, const PdoMapEntry&) = default;
};

enum class PdoKind : uint8_t { Rpdo, Tpdo };  // R = received by the drive, T = sent by it

struct PdoId {
  PdoKind kind = PdoKind::Tpdo;
  int number = 1;  // 1..4

  /// 0x1400 + number − 1 (RPDO) / 0x1800 + number − 1 (TPDO).
  constexpr uint16_t communication_index() const {
    return static_cast<uint16_t>((kind == PdoKind::Rpdo ? 0x1400 : 0x1800) + number - 1);
  }
  /// 0x1600 + number − 1 (RPDO) / 0x1A00 + number − 1 (TPDO).
  constexpr uint16_t mapping_index() const {
    return static_cast<uint16_t>((kind == PdoKind::Rpdo ? 0x1600 : 0x1A00) + number - 1);
  }
};

/// The predefined-connection-set COB-ID of `pdo` of `node` (what 0x14xx/0x18xx:1 holds after
/// reset, without flags).
uint16_t default_pdo_cob_id(PdoId pdo, int node);

/// COB-ID flags of 0x14xx/0x18xx:1.
inline constexpr uint32_t kPdoInvalid = 0x80000000u;  // bit 31: PDO disabled
inline constexpr uint32_t kPdoNoRtr = 0x40000000u;    // bit 30: no RTR (TPDO)

enum class Signedness : uint8_t { Unsigned, Signed };

/// A mapped object and how to interpret its bits (INTEGERn → Signed, UNSIGNEDn → Unsigned).
struct PdoField {
  PdoMapEntry entry;
  Signedness sign = Signedness::Unsigned;
};

/// The layout of one mapped PDO: up to 8 byte-aligned fields, ≤ 64 bit in total. Fixed
/// capacity, so packing and unpacking never allocate.
class PdoLayout {
 public:
  PdoLayout() = default;
  /// Throws std::invalid_argument naming the bad entry: more than 8 fields, a bit length that
  /// is 0, above 64 or not a multiple of 8, or more than 64 bit in total.
  explicit PdoLayout(std::span<const PdoField> fields);
  PdoLayout(std::initializer_list<PdoField> fields)
      : PdoLayout(std::span<const PdoField>(fields.begin(), fields.size())) {}

  std::span<const PdoField> fields() const { return {fields_.data(), count_}; }
  size_t size() const { return count_; }
  /// Data bytes of the PDO (sum of bit lengths / 8).
  int byte_length() const { return bytes_; }

 private:
  std::array<PdoField, 8> fields_{};
  size_t count_ = 0;
  int bytes_ = 0;
};

/// SDO downloads that (re)map `pdo` of `node` to `layout` with `transmission_type`, in the
/// order of docs/canopen.md §4.1: (1) COB-ID with bit 31 set, (2) mapping count 0, (3…) one entry per
/// field, (then) count = number of fields, transmission type, (last) COB-ID with bit 31
/// clear. `current_cob_id` is the value read from 0x14xx/0x18xx:1 beforehand: only bit 31 is
/// changed (some devices reject a write that changes bit 30). Send them one at a time, in
/// NMT pre-operational, and check every response.
std::vector<SdoRequest> pdo_remap_sequence(int node, PdoId pdo, const PdoLayout& layout, uint8_t transmission_type,
                                           uint32_t current_cob_id);

enum class PdoStatus : uint8_t {
  Ok,
  WrongCount,  // values.size() differs from the layout's field count
  OutOfRange,  // a value does not fit its field (pack)
  TooShort,    // DLC < mapped length: not processed (a drive reports EMCY 0x8210)
  TooLong,     // DLC > mapped length: values decoded from the leading bytes (EMCY 0x8220 class)
};
const char* to_string(PdoStatus s);

/// Writes `values` (one per field, in mapping order) into out.data, little-endian, and sets
/// out.len = layout.byte_length(); out.can_id is left alone. A value must fit its field
/// (Signed: −2^(b−1) … 2^(b−1)−1, Unsigned: 0 … 2^b−1; 64-bit unsigned fields take the raw
/// two's-complement bits). On failure `out` is unchanged. Real-time safe.
PdoStatus pack_pdo(const PdoLayout& layout, std::span<const int64_t> values, can_frame& out);

/// Reads the fields of `f` into `values` (Signed fields sign-extended). Real-time safe.
PdoStatus unpack_pdo(const PdoLayout& layout, const can_frame& f, std::span<int64_t> values);

}  // namespace torquelab::canopen
