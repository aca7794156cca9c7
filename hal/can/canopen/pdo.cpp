#include "hal/can/canopen/pdo.h"

#include <cstdio>
#include <stdexcept>
#include <string>

#include "hal/can/canopen/cob_id.h"

namespace torquelab::canopen {
namespace {

std::string hex32(uint32_t v) {
  char buf[16];
  std::snprintf(buf, sizeof buf, "0x%08X", v);
  return buf;
}

}  // namespace

uint16_t default_pdo_cob_id(PdoId pdo, int node) {
  return pdo.kind == PdoKind::Rpdo ? rpdo_id(pdo.number, node) : tpdo_id(pdo.number, node);
}

PdoLayout::PdoLayout(std::span<const PdoField> fields) {
  if (fields.size() > fields_.size())
    throw std::invalid_argument("PDO mapping: " + std::to_string(fields.size()) + " objects, at most 8 can be mapped");
  int bits = 0;
  for (const PdoField& f : fields) {
    const int b = f.entry.bits;
    if (b == 0 || b > 64 || b % 8 != 0)
      throw std::invalid_argument("PDO mapping entry " + hex32(f.entry.value()) + ": bit length " + std::to_string(b) +
                                  ", expected a multiple of 8 in 8..64");
    bits += b;
    if (bits > 64)
      throw std::invalid_argument("PDO mapping: " + std::to_string(bits) + " bit up to entry " +
                                  hex32(f.entry.value()) + ", a PDO holds at most 64 bit");
    fields_[count_++] = f;
  }
  bytes_ = bits / 8;
}

std::vector<SdoRequest> pdo_remap_sequence(int node, PdoId pdo, const PdoLayout& layout, uint8_t transmission_type,
                                           uint32_t current_cob_id) {
  const uint16_t comm = pdo.communication_index();
  const uint16_t map = pdo.mapping_index();
  std::vector<SdoRequest> seq;
  seq.reserve(layout.size() + 5);
  seq.push_back(SdoRequest::download(node, comm, 1, SdoData::u32(current_cob_id | kPdoInvalid)));
  seq.push_back(SdoRequest::download(node, map, 0, SdoData::u8(0)));
  uint8_t sub = 1;
  for (const PdoField& f : layout.fields())
    seq.push_back(SdoRequest::download(node, map, sub++, SdoData::u32(f.entry.value())));
  seq.push_back(SdoRequest::download(node, map, 0, SdoData::u8(static_cast<uint8_t>(layout.size()))));
  seq.push_back(SdoRequest::download(node, comm, 2, SdoData::u8(transmission_type)));
  seq.push_back(SdoRequest::download(node, comm, 1, SdoData::u32(current_cob_id & ~kPdoInvalid)));
  return seq;
}

const char* to_string(PdoStatus s) {
  switch (s) {
    case PdoStatus::Ok: return "ok";
    case PdoStatus::WrongCount: return "value count differs from the mapping";
    case PdoStatus::OutOfRange: return "value out of range of its mapped object";
    case PdoStatus::TooShort: return "PDO shorter than its mapping";
    case PdoStatus::TooLong: return "PDO longer than its mapping";
  }
  return "?";
}

PdoStatus pack_pdo(const PdoLayout& layout, std::span<const int64_t> values, can_frame& out) {
  if (values.size() != layout.size()) return PdoStatus::WrongCount;
  for (size_t i = 0; i < values.size(); ++i) {
    const PdoField& f = layout.fields()[i];
    const int b = f.entry.bits;
    if (b == 64) continue;
    const int64_t v = values[i];
    const bool fits = f.sign == Signedness::Signed ? v >= -(int64_t{1} << (b - 1)) && v < (int64_t{1} << (b - 1))
                                                   : v >= 0 && v < (int64_t{1} << b);
    if (!fits) return PdoStatus::OutOfRange;
  }
  int pos = 0;
  for (size_t i = 0; i < values.size(); ++i) {
    const auto raw = static_cast<uint64_t>(values[i]);
    for (int k = 0; k < layout.fields()[i].entry.bits / 8 && pos < CAN_MAX_DLEN; ++k)
      out.data[pos++] = static_cast<uint8_t>(raw >> (8 * k));
  }
  for (int k = pos; k < CAN_MAX_DLEN; ++k) out.data[k] = 0;
  out.len = static_cast<uint8_t>(layout.byte_length());
  return PdoStatus::Ok;
}

PdoStatus unpack_pdo(const PdoLayout& layout, const can_frame& f, std::span<int64_t> values) {
  if (values.size() != layout.size()) return PdoStatus::WrongCount;
  if (f.len < layout.byte_length()) return PdoStatus::TooShort;
  int pos = 0;
  for (size_t i = 0; i < values.size(); ++i) {
    const PdoField& field = layout.fields()[i];
    const int b = field.entry.bits;
    uint64_t raw = 0;
    for (int k = 0; k < b / 8 && pos < CAN_MAX_DLEN; ++k) raw |= static_cast<uint64_t>(f.data[pos++]) << (8 * k);
    if (field.sign == Signedness::Signed && b < 64 && (raw >> (b - 1)) & 1) raw |= ~uint64_t{0} << b;  // sign-extend
    values[i] = static_cast<int64_t>(raw);
  }
  return f.len > layout.byte_length() ? PdoStatus::TooLong : PdoStatus::Ok;
}

}  // namespace torquelab::canopen
