#include "sim/can/object_dictionary.h"

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <stdexcept>
#include <string>

namespace torquelab::can::emulator {
namespace {

bool key_less(const OdEntry& e, uint32_t key) { return ((static_cast<uint32_t>(e.index) << 8) | e.sub) < key; }
uint32_t key_of(uint16_t index, uint8_t sub) { return (static_cast<uint32_t>(index) << 8) | sub; }

std::string name_of(uint16_t index, uint8_t sub) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "0x%04X:%02X", index, sub);
  return buf;
}

[[noreturn]] void missing(uint16_t index, uint8_t sub) {
  std::fprintf(stderr, "torquelab emulator: object %s not in the dictionary\n", name_of(index, sub).c_str());
  std::abort();
}

}  // namespace

int od_size(OdType t) {
  switch (t) {
    case OdType::U8:
    case OdType::I8: return 1;
    case OdType::U16:
    case OdType::I16: return 2;
    case OdType::U32:
    case OdType::I32: return 4;
  }
  return 4;
}

bool od_signed(OdType t) { return t == OdType::I8 || t == OdType::I16 || t == OdType::I32; }

uint32_t ObjectDictionary::to_raw(OdType t, int64_t value) {
  const int bits = 8 * od_size(t);
  const uint64_t mask = bits == 32 ? 0xFFFFFFFFull : ((1ull << bits) - 1);
  return static_cast<uint32_t>(static_cast<uint64_t>(value) & mask);
}

int64_t ObjectDictionary::from_raw(OdType t, uint32_t raw) {
  const int bits = 8 * od_size(t);
  const uint64_t mask = bits == 32 ? 0xFFFFFFFFull : ((1ull << bits) - 1);
  const uint64_t v = raw & mask;
  if (od_signed(t) && (v >> (bits - 1)) & 1) return static_cast<int64_t>(v) - (int64_t{1} << bits);
  return static_cast<int64_t>(v);
}

void ObjectDictionary::add(OdEntry e) {
  const std::string name = name_of(e.index, e.sub);
  if (e.min > e.max) throw std::invalid_argument("object " + name + ": empty value range");
  if (e.default_value < e.min || e.default_value > e.max)
    throw std::invalid_argument("object " + name + ": default " + std::to_string(e.default_value) + " outside [" +
                                std::to_string(e.min) + ", " + std::to_string(e.max) + "]");
  const uint32_t key = key_of(e.index, e.sub);
  auto it = std::lower_bound(entries_.begin(), entries_.end(), key, key_less);
  if (it != entries_.end() && it->index == e.index && it->sub == e.sub)
    throw std::invalid_argument("object " + name + " added twice");
  e.value = e.default_value;
  entries_.insert(it, e);
}

OdEntry* ObjectDictionary::find(uint16_t index, uint8_t sub) {
  auto it = std::lower_bound(entries_.begin(), entries_.end(), key_of(index, sub), key_less);
  return it != entries_.end() && it->index == index && it->sub == sub ? &*it : nullptr;
}

const OdEntry* ObjectDictionary::find(uint16_t index, uint8_t sub) const {
  return const_cast<ObjectDictionary*>(this)->find(index, sub);
}

bool ObjectDictionary::has_index(uint16_t index) const {
  auto it = std::lower_bound(entries_.begin(), entries_.end(), key_of(index, 0), key_less);
  return it != entries_.end() && it->index == index;
}

int64_t ObjectDictionary::get(uint16_t index, uint8_t sub) const {
  const OdEntry* e = find(index, sub);
  if (!e) missing(index, sub);
  return e->value;
}

void ObjectDictionary::set(uint16_t index, uint8_t sub, int64_t value) {
  OdEntry* e = find(index, sub);
  if (!e) missing(index, sub);
  e->value = value;
}

void ObjectDictionary::reset(uint16_t lo, uint16_t hi) {
  for (auto& e : entries_)
    if (e.index >= lo && e.index <= hi) e.value = e.default_value;
}

uint32_t ObjectDictionary::check_read(uint16_t index, uint8_t sub) const {
  const OdEntry* e = find(index, sub);
  if (!e) return has_index(index) ? abort_code::kNoSubindex : abort_code::kNoObject;
  if (e->access == OdAccess::WriteOnly) return abort_code::kReadOfWriteOnly;
  return 0;
}

uint32_t ObjectDictionary::check_write(uint16_t index, uint8_t sub, uint32_t raw, int size, int64_t& value) const {
  const OdEntry* e = find(index, sub);
  if (!e) return has_index(index) ? abort_code::kNoSubindex : abort_code::kNoObject;
  if (e->access == OdAccess::ReadOnly || e->access == OdAccess::Const) return abort_code::kWriteOfReadOnly;
  const int n = od_size(e->type);
  if (size != 0 && size > n) return abort_code::kLengthTooHigh;
  if (size != 0 && size < n) return abort_code::kLengthTooLow;
  const int64_t v = from_raw(e->type, raw);
  if (v > e->max) return abort_code::kValueTooHigh;
  if (v < e->min) return abort_code::kValueTooLow;
  value = v;
  return 0;
}

}  // namespace torquelab::can::emulator
