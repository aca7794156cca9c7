#include "hal/can/canopen/ati_ft.h"

#include <bit>
#include <cstdio>

namespace torquelab::canopen {
namespace {

template <class T>
Decoded<T> check(uint8_t base, const can_frame& f, uint8_t opcode, int dlc, const char* what) {
  const auto id = standard_id(f);
  char msg[192];
  if (!id || *id != ati_id(base, opcode)) {
    std::snprintf(msg, sizeof msg, "ATI %s: frame %s, expected ID 0x%03X", what, to_string(f).c_str(),
                  ati_id(base, opcode));
    return Decoded<T>::failure(msg);
  }
  if (f.len != dlc) {
    std::snprintf(msg, sizeof msg, "ATI %s: frame %s has DLC %d, expected %d", what, to_string(f).c_str(), f.len, dlc);
    return Decoded<T>::failure(msg);
  }
  return T{};
}

int16_t be_i16(const uint8_t* p) { return static_cast<int16_t>(get_be16(p)); }
float be_f32(const uint8_t* p) { return std::bit_cast<float>(get_be32(p)); }

}  // namespace

can_frame ati_sg_request(uint8_t base) { return make_frame(ati_id(base, ati_op::kReadSg), {}); }
can_frame ati_matrix_row_request(uint8_t base, uint8_t axis) {
  return make_frame(ati_id(base, ati_op::kMatrixRow), {axis});
}
can_frame ati_counts_request(uint8_t base) { return make_frame(ati_id(base, ati_op::kCountsPerUnit), {}); }
can_frame ati_units_request(uint8_t base) { return make_frame(ati_id(base, ati_op::kUnitCodes), {}); }
can_frame ati_set_calibration_request(uint8_t base, uint8_t index) {
  return make_frame(ati_id(base, ati_op::kSetCalibration), {index});
}

Decoded<AtiSgFirst> decode_ati_sg_first(uint8_t base, const can_frame& f) {
  auto d = check<AtiSgFirst>(base, f, ati_op::kReadSg, 8, "SG reply 1 (status, SG0, SG2, SG4)");
  if (!d) return d;
  return AtiSgFirst{get_be16(f.data), be_i16(f.data + 2), be_i16(f.data + 4), be_i16(f.data + 6)};
}

Decoded<AtiSgSecond> decode_ati_sg_second(uint8_t base, const can_frame& f) {
  auto d = check<AtiSgSecond>(base, f, ati_op::kSgSecond, 6, "SG reply 2 (SG1, SG3, SG5)");
  if (!d) return d;
  return AtiSgSecond{be_i16(f.data), be_i16(f.data + 2), be_i16(f.data + 4)};
}

Decoded<AtiCounts> decode_ati_counts(uint8_t base, const can_frame& f) {
  auto d = check<AtiCounts>(base, f, ati_op::kCountsPerUnit, 8, "counts per unit");
  if (!d) return d;
  return AtiCounts{get_be32(f.data), get_be32(f.data + 4)};
}

Decoded<AtiUnits> decode_ati_units(uint8_t base, const can_frame& f) {
  auto d = check<AtiUnits>(base, f, ati_op::kUnitCodes, 2, "unit codes");
  if (!d) return d;
  return AtiUnits{f.data[0], f.data[1]};
}

const char* ati_force_unit_name(uint8_t code) {
  static constexpr const char* kNames[] = {"?", "lbf", "N", "klbf", "kN", "kgf", "gf"};
  return code < 7 ? kNames[code] : "?";
}
const char* ati_torque_unit_name(uint8_t code) {
  static constexpr const char* kNames[] = {"?", "lbf·in", "lbf·ft", "N·m", "N·mm", "kgf·cm", "kN·m"};
  return code < 7 ? kNames[code] : "?";
}

Decoded<std::array<float, 6>> decode_ati_matrix_row(uint8_t base, std::span<const can_frame, 3> f) {
  std::array<float, 6> row{};
  for (int k = 0; k < 3; ++k) {
    auto d = check<int>(base, f[k], static_cast<uint8_t>(ati_op::kMatrixRow + k), 8, "matrix row part");
    if (!d) return Decoded<std::array<float, 6>>::failure(d.error());
    row[2 * k] = be_f32(f[k].data);
    row[2 * k + 1] = be_f32(f[k].data + 4);
  }
  return row;
}

std::array<double, 6> ati_wrench(const AtiCalibration& cal, const AtiSample& s, const std::array<double, 6>& bias) {
  std::array<double, 6> w{};
  for (int i = 0; i < 6; ++i) {
    double acc = 0;
    for (int j = 0; j < 6; ++j) acc += static_cast<double>(cal.matrix[i][j]) * (s.sg[j] - bias[j]);
    w[i] = acc / static_cast<double>(i < 3 ? cal.counts_per_force : cal.counts_per_torque);
  }
  return w;
}

AtiSampleAssembler::Event AtiSampleAssembler::on_frame(const can_frame& f) {
  const auto id = standard_id(f);
  if (!id) return Event::None;
  if (*id == ati_id(base_, ati_op::kReadSg)) {
    if (f.len == 0) return Event::None;  // our own request seen on the bus
    const auto d = decode_ati_sg_first(base_, f);
    const bool lost = have_first_;
    have_first_ = d.ok();
    if (!d) return Event::Malformed;
    first_ = *d;
    return lost ? Event::MissingSecond : Event::None;
  }
  if (*id == ati_id(base_, ati_op::kSgSecond)) {
    const auto d = decode_ati_sg_second(base_, f);
    const bool had_first = have_first_;
    have_first_ = false;
    if (!d) return Event::Malformed;
    if (!had_first) return Event::OutOfOrder;
    sample_.status = first_.status;
    sample_.sg = {first_.sg0, d->sg1, first_.sg2, d->sg3, first_.sg4, d->sg5};
    return Event::Sample;
  }
  return Event::None;
}

AtiSampleAssembler::Event AtiSampleAssembler::on_request() {
  const bool lost = have_first_;
  have_first_ = false;
  return lost ? Event::MissingSecond : Event::None;
}

const char* to_string(AtiSampleAssembler::Event e) {
  using E = AtiSampleAssembler::Event;
  switch (e) {
    case E::None: return "none";
    case E::Sample: return "sample";
    case E::MissingSecond: return "second SG frame missing";
    case E::OutOfOrder: return "second SG frame without a first";
    case E::Malformed: return "malformed SG frame";
  }
  return "?";
}

}  // namespace torquelab::canopen
