#include "sim/can/drive_node.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <numbers>
#include <stdexcept>
#include <string>

#include "hal/can/canopen/cob_id.h"
#include "hal/can/canopen/cst_units.h"
#include "hal/can/canopen/emcy.h"

namespace torquelab::can::emulator {
namespace {

using canopen::NmtState;

constexpr uint32_t kInvalid = canopen::kPdoInvalid;
constexpr int64_t kU32Max = 0xFFFFFFFFll;

bool is_comm(uint16_t i) { return (i >= 0x1400 && i <= 0x1403) || (i >= 0x1800 && i <= 0x1803); }
bool is_map(uint16_t i) { return (i >= 0x1600 && i <= 0x1603) || (i >= 0x1A00 && i <= 0x1A03); }
bool is_rpdo_object(uint16_t i) { return i < 0x1800; }
int pdo_slot(uint16_t i) { return i & 0x3; }

uint8_t error_register_for(uint16_t code) {
  uint8_t reg = canopen::error_register::kGeneric;
  switch (code >> 12) {
    case 0x2: reg |= canopen::error_register::kCurrent; break;
    case 0x3: reg |= canopen::error_register::kVoltage; break;
    case 0x4: reg |= canopen::error_register::kTemperature; break;
    case 0x8:
      if ((code & 0xFF00) == 0x8100 || (code & 0xFF00) == 0x8200) reg |= canopen::error_register::kCommunication;
      break;
    default: break;
  }
  return reg;
}

}  // namespace

DriveNode::DriveNode(const DriveConfig& config, JointPlant& joint, FrameSink& sink)
    : config_(config), joint_(joint), sink_(sink) {
  if (!canopen::valid_node_id(config.node))
    throw std::invalid_argument("DriveNode: node-id must be 1..127, got " + std::to_string(config.node));
  if (config.encoder_increments == 0 || config.gear_motor_revs == 0 || config.gear_shaft_revs == 0)
    throw std::invalid_argument("DriveNode: encoder increments and gear ratio must be non-zero");
  if (config.rated_torque_mNm == 0) throw std::invalid_argument("DriveNode: rated torque must be > 0 mNm");
  build_dictionary();
  rebuild_all_pdos();
}

void DriveNode::build_dictionary() {
  const int n = config_.node;
  auto add = [this](uint16_t index, uint8_t sub, OdType type, OdAccess access, int64_t def, OdPdo pdo = OdPdo::None,
                    std::optional<int64_t> lo = {}, std::optional<int64_t> hi = {}) {
    int64_t tmin = 0, tmax = 0;
    switch (type) {
      case OdType::U8: tmax = 0xFF; break;
      case OdType::I8:
        tmin = -128;
        tmax = 127;
        break;
      case OdType::U16: tmax = 0xFFFF; break;
      case OdType::I16:
        tmin = -32768;
        tmax = 32767;
        break;
      case OdType::U32: tmax = kU32Max; break;
      case OdType::I32:
        tmin = std::numeric_limits<int32_t>::min();
        tmax = std::numeric_limits<int32_t>::max();
        break;
    }
    od_.add({index, sub, type, access, pdo, lo.value_or(tmin), hi.value_or(tmax), def, def});
  };
  using T = OdType;
  using A = OdAccess;
  // Communication profile (CiA 301)
  add(0x1000, 0, T::U32, A::Const, 0x00020192);  // CiA 402 servo drive
  add(0x1001, 0, T::U8, A::ReadOnly, 0);
  add(0x1005, 0, T::U32, A::ReadWrite, 0x80);
  const DriveProfile& pr = config_.profile;
  if (!pr.optional_absent) {
    add(0x1006, 0, T::U32, A::ReadWrite, 0);  // communication cycle period µs (SYNC timeout 1.5×)
    add(0x1007, 0, T::U32, A::ReadWrite, 0);  // synchronous window length µs, 0 = not used
  }
  add(0x1014, 0, T::U32, A::ReadOnly, canopen::emcy_id(n));
  add(0x1016, 0, T::U8, A::Const, 1);
  add(0x1016, 1, T::U32, A::ReadWrite, 0);
  add(0x1017, 0, T::U16, A::ReadWrite, 0);
  add(0x1018, 0, T::U8, A::Const, pr.optional_absent ? 1 : 4);
  add(0x1018, 1, T::U32, A::Const, config_.vendor_id);
  if (!pr.optional_absent) {
    add(0x1018, 2, T::U32, A::Const, config_.product_code);
    add(0x1018, 3, T::U32, A::Const, config_.revision);
    add(0x1018, 4, T::U32, A::Const, config_.serial);
  }
  for (int k = 0; k < 4; ++k) {
    const uint16_t rc = static_cast<uint16_t>(0x1400 + k), rm = static_cast<uint16_t>(0x1600 + k);
    const uint16_t tc = static_cast<uint16_t>(0x1800 + k), tm = static_cast<uint16_t>(0x1A00 + k);
    const uint32_t rid = canopen::rpdo_id(k + 1, n) | (k == 0 ? 0u : kInvalid);
    const bool tpdo_on = k == 0 || (k == 1 && pr.tpdo2_valid);
    const uint32_t tid = canopen::tpdo_id(k + 1, n) | (tpdo_on ? 0u : kInvalid);
    add(rc, 0, T::U8, A::Const, 5);
    add(rc, 1, T::U32, A::ReadWrite, rid);
    add(rc, 2, T::U8, A::ReadWrite, 255);
    add(rc, 5, T::U16, A::ReadWrite, 0);
    add(tc, 0, T::U8, A::Const, 6);
    add(tc, 1, T::U32, A::ReadWrite, tid);
    add(tc, 2, T::U8, A::ReadWrite, k == 1 && pr.tpdo2_valid ? 254 : 255);
    add(tc, 3, T::U16, A::ReadWrite, 0);
    add(tc, 5, T::U16, A::ReadWrite, 0);
    add(tc, 6, T::U8, A::ReadWrite, 0);
    add(rm, 0, T::U8, A::ReadWrite, k == 0 ? 1 : 0, OdPdo::None, 0, 8);
    add(tm, 0, T::U8, A::ReadWrite, tpdo_on ? 1 : 0, OdPdo::None, 0, 8);
    for (uint8_t s = 1; s <= 8; ++s) {
      add(rm, s, T::U32, A::ReadWrite, (k == 0 && s == 1) ? canopen::map402::kControlword.value() : 0);
      uint32_t tdef = 0;
      if (s == 1 && k == 0) tdef = canopen::map402::kStatusword.value();
      if (s == 1 && k == 1 && pr.tpdo2_valid) tdef = canopen::map402::kVelocityActual.value();
      add(tm, s, T::U32, A::ReadWrite, tdef);
    }
  }
  // Device profile (CiA 402)
  add(0x603F, 0, T::U16, A::ReadOnly, 0, OdPdo::Tx);
  add(0x6007, 0, T::I16, A::ReadWrite, 1, OdPdo::None, 0, 3);
  add(0x6040, 0, T::U16, A::ReadWrite, 0, OdPdo::Rx);
  add(0x6041, 0, T::U16, A::ReadOnly, 0, OdPdo::Tx);
  add(0x605A, 0, T::I16, A::ReadWrite, 2, OdPdo::None, 0, 8);
  add(0x6060, 0, T::I8, A::ReadWrite, 0, OdPdo::Rx);
  add(0x6061, 0, T::I8, A::ReadOnly, 0, OdPdo::Tx);
  add(0x6063, 0, T::I32, A::ReadOnly, 0, OdPdo::Tx);
  add(0x6064, 0, T::I32, A::ReadOnly, 0, OdPdo::Tx);
  add(0x606C, 0, T::I32, A::ReadOnly, 0, OdPdo::Tx);
  add(0x6071, 0, T::I16, A::ReadWrite, 0, OdPdo::Rx);
  add(0x6072, 0, T::U16, A::ReadWrite, config_.max_torque_permille);
  add(0x6076, 0, T::U32, A::Const, config_.rated_torque_mNm);
  add(0x6077, 0, T::I16, A::ReadOnly, 0, OdPdo::Tx);
  if (!pr.optional_absent) {
    add(0x608F, 0, T::U8, A::Const, 2);  // position encoder resolution [EDS]
    add(0x608F, 1, T::U32, A::Const, config_.encoder_increments);
    add(0x608F, 2, T::U32, A::Const, 1);
    add(0x6091, 0, T::U8, A::Const, 2);
    add(0x6091, 1, T::U32, A::Const, config_.gear_motor_revs);
    add(0x6091, 2, T::U32, A::Const, config_.gear_shaft_revs);
    add(0x6092, 0, T::U8, A::Const, 2);  // feed constant
    add(0x6092, 1, T::U32, A::Const, pr.feed_num);
    add(0x6092, 2, T::U32, A::Const, pr.feed_den);
  }
  add(0x60A8, 0, T::U32, A::Const, 0);           // [EDS] position in raw increments
  add(0x60A9, 0, T::U32, A::Const, 0xFDB44700);  // 0.001 rev/min
  add(0x60B2, 0, T::I16, A::ReadWrite, 0, OdPdo::Rx);
  add(0x60C2, 0, T::U8, A::Const, 2);
  add(0x60C2, 1, T::U8, A::ReadWrite, 1, OdPdo::None, 1, 255);
  add(0x60C2, 2, T::I8, A::ReadWrite, -3, OdPdo::None, -6, -1);
  add(0x6502, 0, T::U32, A::Const, 1u << 9);  // CST only
}

double DriveNode::cycle_period_s() const {
  return static_cast<double>(od_.get(0x60C2, 1)) * std::pow(10.0, static_cast<double>(od_.get(0x60C2, 2)));
}
double DriveNode::gear_ratio() const {
  return static_cast<double>(config_.gear_motor_revs) / static_cast<double>(config_.gear_shaft_revs);
}
double DriveNode::inc_per_rev() const { return static_cast<double>(config_.encoder_increments); }
int64_t DriveNode::od_or(uint16_t index, uint8_t sub, int64_t absent) const {
  const OdEntry* e = od_.find(index, sub);
  return e ? e->value : absent;
}

uint32_t DriveNode::check_mapping_entry(bool rpdo, uint32_t entry) const {
  if (entry == 0) return 0;  // empty entry
  const auto m = canopen::PdoMapEntry::from_value(entry);
  const OdEntry* e = od_.find(m.index, m.subindex);
  if (!e) return od_.has_index(m.index) ? abort_code::kNoSubindex : abort_code::kNoObject;
  const bool direction_ok = rpdo ? e->pdo == OdPdo::Rx : e->pdo != OdPdo::None;  // TPDO: any process object
  if (!direction_ok || m.bits != 8 * od_size(e->type)) return abort_code::kNotMappable;
  return 0;
}

uint32_t DriveNode::validate_write(const OdEntry& e, int64_t v) {
  const uint16_t i = e.index;
  if (refused_abort_ != 0 && i == refused_index_ && e.sub == refused_sub_) return refused_abort_;
  if (i == 0x1005) return (v & 0x60000000) ? abort_code::kInvalidValue : 0;  // no SYNC producer, 11-bit only
  if (i == 0x1016) return (v >> 24) != 0 ? abort_code::kInvalidValue : 0;
  if (is_comm(i)) {
    if (e.sub == 1) {
      if (v & 0x20000000) return abort_code::kInvalidValue;  // 29-bit IDs not supported
      const bool was_valid = !(e.value & kInvalid), stays_valid = !(v & kInvalid);
      if (was_valid && stays_valid && (e.value & 0x7FF) != (v & 0x7FF)) return abort_code::kInvalidValue;
    }
    if (e.sub == 2 && v > 240 && v < 254) return abort_code::kInvalidValue;
    return 0;
  }
  if (is_map(i)) {
    const uint16_t comm = static_cast<uint16_t>(i - 0x200);
    if (!(od_.get(comm, 1) & kInvalid)) return abort_code::kDeviceState;  // disable the PDO first
    const bool rpdo = is_rpdo_object(i);
    if (e.sub == 0) {
      int bits = 0;
      for (int s = 1; s <= v; ++s) {
        const auto entry = static_cast<uint32_t>(od_.get(i, static_cast<uint8_t>(s)));
        if (const uint32_t code = check_mapping_entry(rpdo, entry)) return code;
        bits += entry & 0xFF;
      }
      return bits > 64 ? abort_code::kPdoTooLong : 0;
    }
    if (od_.get(i, 0) != 0) return abort_code::kDeviceState;  // set sub0 = 0 first
    return check_mapping_entry(rpdo, static_cast<uint32_t>(v));
  }
  if (i == 0x6060) return (v == 0 || v == canopen::kModeCst) ? 0 : abort_code::kInvalidValue;
  if (i == 0x605A) {
    const auto s = slave_.state();
    return (s == canopen::DriveState::SwitchOnDisabled || s == canopen::DriveState::NotReadyToSwitchOn)
               ? 0
               : abort_code::kDeviceState;
  }
  return 0;
}

void DriveNode::after_write(const OdEntry& e) {
  const uint16_t i = e.index;
  if (i == 0x1017)
    next_heartbeat_ns_ = now_ns_ + e.value * 1'000'000;
  else if (i == 0x1016)
    consumer_armed_ = false;
  else if (is_comm(i))
    rebuild_pdo(is_rpdo_object(i), pdo_slot(i));
  else if (is_map(i))
    rebuild_pdo(is_rpdo_object(i), pdo_slot(i));
  else if (i == 0x6060)
    od_.set(0x6061, 0, e.value);
  else if (i == 0x605A)
    fresh_slave();
}

void DriveNode::rebuild_pdo(bool rpdo, int k) {
  const uint16_t comm = static_cast<uint16_t>((rpdo ? 0x1400 : 0x1800) + k);
  const uint16_t map = static_cast<uint16_t>(comm + 0x200);
  Pdo& p = rpdo ? rpdo_[k] : tpdo_[k];
  const auto cob = static_cast<uint32_t>(od_.get(comm, 1));
  std::array<canopen::PdoField, 8> fields{};
  size_t count = 0;
  for (int s = 1; s <= od_.get(map, 0); ++s) {
    const auto entry = static_cast<uint32_t>(od_.get(map, static_cast<uint8_t>(s)));
    if (entry == 0) continue;
    const auto m = canopen::PdoMapEntry::from_value(entry);
    const OdEntry* e = od_.find(m.index, m.subindex);
    fields[count++] = {m, e && od_signed(e->type) ? canopen::Signedness::Signed : canopen::Signedness::Unsigned};
  }
  // Entries were validated on write (validate_write), so the layout is well formed.
  p.layout = canopen::PdoLayout(std::span<const canopen::PdoField>(fields.data(), count));
  p.valid = !(cob & kInvalid);
  p.can_id = static_cast<uint16_t>(cob & CAN_SFF_MASK);
  p.type = static_cast<uint8_t>(od_.get(comm, 2));
  p.pending = false;
  p.deadline_armed = false;
  p.sync_count = 0;
  p.sent_once = false;
}

void DriveNode::rebuild_all_pdos() {
  for (int k = 0; k < 4; ++k) {
    rebuild_pdo(true, k);
    rebuild_pdo(false, k);
  }
}

void DriveNode::fresh_slave() {
  canopen::Cia402Slave::Options o;
  o.quick_stop_option = static_cast<int>(od_.get(0x605A, 0));
  const double period_ns = cycle_period_s() * 1e9;
  o.fault_reset_hold_steps =
      std::max(1, static_cast<int>(std::ceil(static_cast<double>(config_.profile.fault_reset_hold_ns) / period_ns)));
  slave_ = canopen::Cia402Slave(o);
  slave_.step(0);  // transition 1: self-test done → Switch on disabled
}

void DriveNode::boot() {
  nmt_ = NmtState::BootUp;
  sink_.send(canopen::heartbeat_frame(config_.node, NmtState::BootUp));
  nmt_ = NmtState::PreOperational;
  next_heartbeat_ns_ = now_ns_ + od_.get(0x1017, 0) * 1'000'000;
  consumer_armed_ = false;
  rpdo_length_error_ = false;
  answer_pending_ = false;
  sync_seen_ = false;
  sync_timeout_sent_ = false;
}

void DriveNode::power_on() {
  powered_ = true;
  od_.reset(0x0000, 0xFFFF);
  rebuild_all_pdos();
  fresh_slave();
  joint_.set_torque(0.0);  // a (re)booting drive applies no torque
  sample();
  boot();
}

void DriveNode::on_nmt(const can_frame& f) {
  if (f.len != 2 || (f.data[1] != 0 && f.data[1] != config_.node)) return;
  switch (f.data[0]) {
    case 0x01:
      nmt_ = NmtState::Operational;
      for (auto& p : tpdo_) p.sent_once = false, p.sync_count = 0;
      break;
    case 0x02: nmt_ = NmtState::Stopped; break;
    case 0x80: nmt_ = NmtState::PreOperational; break;
    case 0x81:  // reset application: the whole dictionary and the 402 state machine
      od_.reset(0x0000, 0xFFFF);
      rebuild_all_pdos();
      fresh_slave();
      joint_.set_torque(0.0);
      sample();
      boot();
      break;
    case 0x82:  // reset communication: 0x1000–0x1FFF
      od_.reset(0x1000, 0x1FFF);
      rebuild_all_pdos();
      boot();
      break;
    default: break;
  }
}

void DriveNode::on_frame(const can_frame& f) {
  if (!powered_) return;
  const auto id = canopen::standard_id(f);
  if (!id) return;
  if (*id == canopen::cob::kNmt) return on_nmt(f);
  if (*id > canopen::cob::kHeartbeatBase && *id <= canopen::cob::kHeartbeatBase + 127) {
    const auto entry = static_cast<uint32_t>(od_.get(0x1016, 1));
    const int watched = static_cast<int>((entry >> 16) & 0x7F);
    if (watched != 0 && *id == canopen::cob::kHeartbeatBase + watched && f.len >= 1) {
      consumer_last_ns_ = now_ns_;
      consumer_armed_ = (entry & 0xFFFF) != 0;
    }
    return;
  }
  if (nmt_ == NmtState::Stopped) return;
  if (*id == (od_.get(0x1005, 0) & CAN_SFF_MASK) && f.len <= 1) return on_sync();
  if (*id == canopen::sdo_request_id(config_.node)) {
    if (auto reply = sdo_serve(config_.node, od_, this, f, config_.profile.u32_replies)) sink_.send(*reply);
    return;
  }
  if (nmt_ != NmtState::Operational) return;
  for (int k = 0; k < 4; ++k)
    if (rpdo_[k].valid && rpdo_[k].layout.size() > 0 && rpdo_[k].can_id == *id) return on_rpdo(k, f);
}

void DriveNode::on_rpdo(int k, const can_frame& f) {
  Pdo& p = rpdo_[k];
  p.deadline_armed = true;
  p.last_rx_ns = now_ns_;
  const uint8_t comm_error = canopen::error_register::kGeneric | canopen::error_register::kCommunication;
  if (f.len < p.layout.byte_length()) {
    if (!rpdo_length_error_) send_emcy(0x8210, comm_error);
    rpdo_length_error_ = true;
    return;
  }
  if (f.len > p.layout.byte_length()) {
    if (!rpdo_length_error_) send_emcy(0x8220, comm_error);
    rpdo_length_error_ = true;
  } else {
    rpdo_length_error_ = false;
  }
  if (p.type <= 240) {
    // CiA 301 §7.5.2.9: once the synchronous window after a SYNC has closed, synchronous
    // RPDOs are discarded until the next SYNC (the last target stays).
    const int64_t window_ns = od_or(0x1007, 0, 0) * 1000;
    if (window_ns > 0 && sync_seen_ && now_ns_ - last_sync_ns_ > window_ns) {
      ++outside_window_;
      return;
    }
    p.pending = true;
    p.last = f;
  } else {
    apply_rpdo(k, f);
  }
}

void DriveNode::apply_rpdo(int k, const can_frame& f) {
  const Pdo& p = rpdo_[k];
  std::array<int64_t, 8> values{};
  const auto status = canopen::unpack_pdo(p.layout, f, std::span<int64_t>(values.data(), p.layout.size()));
  if (status != canopen::PdoStatus::Ok && status != canopen::PdoStatus::TooLong) return;
  for (size_t i = 0; i < p.layout.size(); ++i) {
    const auto& m = p.layout.fields()[i].entry;
    OdEntry* e = od_.find(m.index, m.subindex);
    if (!e || values[i] < e->min || values[i] > e->max) continue;  // out of range: not applied
    if (validate_write(*e, values[i]) != 0) continue;
    e->value = values[i];
    after_write(*e);
  }
}

void DriveNode::on_sync() {
  if (!powered_ || nmt_ == NmtState::Stopped) return;
  // The joint moves one interpolation period (0x60C2) per SYNC, or — real_time_motion, the arm
  // emulator in real time — for the time since the previous SYNC (the bus's stamps: when the
  // master sent them), at most 20 periods; no time known between them: one period.
  const double period = cycle_period_s();
  const double since = real_time_motion_ && sync_seen_ && now_ns_ > last_sync_ns_
                           ? std::min(static_cast<double>(now_ns_ - last_sync_ns_) * 1e-9, 20 * period)
                           : period;
  last_sync_ns_ = now_ns_;
  sync_seen_ = true;
  sync_timeout_sent_ = false;
  if (lockstep_) {
    if (answer_pending_) answer_sync();  // a SYNC before the last one's answer (bring-up): answer it as it is
  } else {
    joint_.advance(since);
  }
  if (nmt_ == NmtState::Operational)
    for (int k = 0; k < 4; ++k)
      if (rpdo_[k].pending) {
        rpdo_[k].pending = false;
        apply_rpdo(k, rpdo_[k].last);
      }
  slave_.step(static_cast<uint16_t>(od_.get(0x6040, 0)));
  for (int t : slave_.last_transitions())
    if (t == 15 && od_.get(0x1001, 0) != 0) {  // fault reset: the error is gone
      od_.set(0x1001, 0, 0);
      send_emcy(0x0000, 0);
    }
  double tau_joint = 0.0;
  if (slave_.torque_enabled() && od_.get(0x6061, 0) == canopen::kModeCst) {
    const int64_t limit = std::min<int64_t>(od_.get(0x6072, 0), 32767);
    const int64_t t = std::clamp<int64_t>(od_.get(0x6071, 0) + od_.get(0x60B2, 0), -limit, limit);
    tau_joint = canopen::torque_permille_to_Nm(static_cast<int32_t>(t), static_cast<double>(config_.rated_torque_mNm)) *
                gear_ratio();
  }
  joint_.set_torque(tau_joint);
  if (lockstep_) {
    answer_pending_ = true;
    return;
  }
  sample();
  if (nmt_ == NmtState::Operational) send_tpdos();
}

void DriveNode::answer_sync() {
  if (!answer_pending_) return;
  answer_pending_ = false;
  sample();
  if (nmt_ == NmtState::Operational) send_tpdos();
}

void DriveNode::sample() {
  uint16_t sw = slave_.statusword();
  if (od_.get(0x6061, 0) != canopen::kModeCst) sw &= static_cast<uint16_t>(~canopen::statusword::kFollowsCommand);
  od_.set(0x6041, 0, sw);
  const int64_t pos = canopen::position_rad_to_inc(joint_.position(), inc_per_rev(), gear_ratio());
  const auto pos32 =
      static_cast<int32_t>(static_cast<uint32_t>(static_cast<uint64_t>(pos)));  // wraps like a 32-bit counter
  od_.set(0x6063, 0, pos32);
  const DriveProfile& pr = config_.profile;
  od_.set(0x6064, 0,
          pr.feed_num == pr.feed_den
              ? pos32
              : static_cast<int32_t>(static_cast<int64_t>(pos32) * pr.feed_num / std::max<uint32_t>(pr.feed_den, 1)));
  const double milli_rpm = joint_.velocity() * gear_ratio() * 60.0 / (2.0 * std::numbers::pi) * 1000.0;
  const double lim = static_cast<double>(std::numeric_limits<int32_t>::max());
  od_.set(0x606C, 0, std::isfinite(milli_rpm) ? std::llround(std::clamp(milli_rpm, -lim, lim)) : 0);
  od_.set(
      0x6077, 0,
      canopen::torque_Nm_to_permille(joint_.torque() / gear_ratio(), static_cast<double>(config_.rated_torque_mNm)));
}

void DriveNode::send_tpdos() {
  // A synchronous TPDO that cannot go out within the window after its SYNC is not sent.
  const int64_t window_ns = od_or(0x1007, 0, 0) * 1000;
  if (window_ns > 0 && now_ns_ - last_sync_ns_ > window_ns) {
    ++outside_window_;
    return;
  }
  for (auto& p : tpdo_) {
    if (!p.valid || p.layout.size() == 0) continue;
    std::array<int64_t, 8> values{};
    for (size_t i = 0; i < p.layout.size(); ++i) {
      const auto& m = p.layout.fields()[i].entry;
      values[i] = od_.get(m.index, m.subindex);
    }
    can_frame f{};
    if (canopen::pack_pdo(p.layout, std::span<const int64_t>(values.data(), p.layout.size()), f) !=
        canopen::PdoStatus::Ok)
      continue;
    f.can_id = p.can_id;
    bool due;
    if (p.type >= 1 && p.type <= 240) {
      due = ++p.sync_count >= p.type;
      if (due) p.sync_count = 0;
    } else {  // 0, 254, 255: when the data changed (evaluated at SYNC)
      due = !p.sent_once || f.len != p.last.len || std::memcmp(f.data, p.last.data, f.len) != 0;
    }
    if (!due) continue;
    p.last = f;
    p.sent_once = true;
    sink_.send(f);
  }
}

void DriveNode::send_emcy(uint16_t code, uint8_t error_register) {
  if (nmt_ != NmtState::PreOperational && nmt_ != NmtState::Operational) return;
  canopen::Emcy e;
  e.node = config_.node;
  e.error_code = code;
  e.error_register = error_register;
  sink_.send(canopen::encode_emcy(e));
}

void DriveNode::inject_fault(uint16_t code, bool persists) {
  slave_.inject_fault(code, persists);
  const uint8_t reg = error_register_for(code);
  od_.set(0x1001, 0, reg);
  od_.set(0x603F, 0, code);
  joint_.set_torque(0.0);
  sample();
  send_emcy(code, reg);
}

// The deadlines on_time() checks, each the first instant its test (a strict `>` for the
// timeouts) is true: the heartbeat producer's next beat, the heartbeat consumer's silence
// limit, the SYNC consumer's 1.5 cycles, the RPDO event timers.
int64_t DriveNode::next_deadline_ns() const {
  if (!powered_) return INT64_MAX;
  int64_t next = INT64_MAX;
  if (od_.get(0x1017, 0) > 0) next = std::min(next, next_heartbeat_ns_);
  const auto entry = static_cast<uint32_t>(od_.get(0x1016, 1));
  const int64_t timeout_ns = static_cast<int64_t>(entry & 0xFFFF) * 1'000'000;
  if (consumer_armed_ && timeout_ns > 0) next = std::min(next, consumer_last_ns_ + timeout_ns + 1);
  const int64_t cycle_ns = od_or(0x1006, 0, 0) * 1000;
  if (sync_seen_ && !sync_timeout_sent_ && cycle_ns > 0) next = std::min(next, last_sync_ns_ + cycle_ns * 3 / 2 + 1);
  if (nmt_ == NmtState::Operational)
    for (int k = 0; k < 4; ++k) {
      const Pdo& p = rpdo_[k];
      const int64_t deadline_ns = od_.get(static_cast<uint16_t>(0x1400 + k), 5) * 1'000'000;
      if (p.valid && p.deadline_armed && deadline_ns > 0) next = std::min(next, p.last_rx_ns + deadline_ns + 1);
    }
  return next;
}

void DriveNode::on_time(int64_t now_ns) {
  now_ns_ = now_ns;
  if (!powered_) return;
  const int64_t period_ns = od_.get(0x1017, 0) * 1'000'000;
  if (period_ns > 0 && now_ns >= next_heartbeat_ns_) {
    if (!heartbeat_muted_) sink_.send(canopen::heartbeat_frame(config_.node, nmt_));
    next_heartbeat_ns_ += period_ns;
    if (next_heartbeat_ns_ <= now_ns) next_heartbeat_ns_ = now_ns + period_ns;  // no burst after a stall
  }
  const auto entry = static_cast<uint32_t>(od_.get(0x1016, 1));
  const int64_t timeout_ns = static_cast<int64_t>(entry & 0xFFFF) * 1'000'000;
  const uint8_t comm_error = canopen::error_register::kGeneric | canopen::error_register::kCommunication;
  if (consumer_armed_ && timeout_ns > 0 && now_ns - consumer_last_ns_ > timeout_ns) {
    consumer_armed_ = false;  // re-armed by the next heartbeat
    // EMCY 0x8130, then the abort connection option 0x6007: 1 fault, 2 disable voltage, 3 quick stop.
    switch (od_.get(0x6007, 0)) {
      case 1: inject_fault(0x8130); break;  // sends the EMCY itself
      case 2:
        send_emcy(0x8130, comm_error);
        slave_.local_disable_voltage();
        joint_.set_torque(0.0);
        sample();
        break;
      case 3:
        send_emcy(0x8130, comm_error);
        slave_.local_quick_stop();
        joint_.set_torque(0.0);  // quick stop removes the torque (no ramp) [EDS]
        sample();
        break;
      default: send_emcy(0x8130, comm_error); break;
    }
  }
  // SYNC consumer: no SYNC for 1.5 × 0x1006 → EMCY 0x8100 (once; the next SYNC re-arms it).
  const int64_t cycle_ns = od_or(0x1006, 0, 0) * 1000;
  if (sync_seen_ && !sync_timeout_sent_ && cycle_ns > 0 && (now_ns - last_sync_ns_) * 2 > cycle_ns * 3) {
    sync_timeout_sent_ = true;
    send_emcy(0x8100, comm_error);
  }
  if (nmt_ != NmtState::Operational) return;
  for (int k = 0; k < 4; ++k) {
    Pdo& p = rpdo_[k];
    const int64_t deadline_ns = od_.get(static_cast<uint16_t>(0x1400 + k), 5) * 1'000'000;
    if (p.valid && p.deadline_armed && deadline_ns > 0 && now_ns - p.last_rx_ns > deadline_ns) {
      p.deadline_armed = false;
      send_emcy(0x8250, comm_error);  // RPDO timeout: reported only; the last target stays
    }
  }
}

}  // namespace torquelab::can::emulator
