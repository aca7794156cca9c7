#include "hal/can/master/bringup.h"

#include <algorithm>
#include <cstdio>
#include <utility>

#include "hal/can/canopen/cob_id.h"
#include "hal/can/canopen/nmt.h"
#include "hal/can/canopen/pdo.h"
#include "hal/can/master/cst_pdo.h"

namespace torquelab::can::master {

using namespace canopen;

namespace {
std::string hex(uint32_t v, int digits) {
  char buf[16];
  std::snprintf(buf, sizeof buf, "0x%0*X", digits, v);
  return buf;
}
std::string ms(int64_t ns) { return std::to_string(ns / 1'000'000) + " ms"; }
}  // namespace

std::optional<std::pair<uint8_t, int8_t>> interpolation_period(int64_t cycle_ns) {
  int64_t unit_ns = 1'000'000;  // 10^-3 s
  for (int8_t e = -3; e >= -6; --e, unit_ns /= 10) {
    if (cycle_ns % unit_ns == 0 && cycle_ns / unit_ns >= 1 && cycle_ns / unit_ns <= 255)
      return std::pair<uint8_t, int8_t>{static_cast<uint8_t>(cycle_ns / unit_ns), e};
  }
  return std::nullopt;
}

Bringup::Bringup(BringupConfig config)
    : config_(std::move(config)),
      sdo_(config_.sdo_timeout_ns),
      stepper_(static_cast<int>(std::max<int64_t>(
          1, (config_.fault_reset_hold_ns + config_.cycle_ns - 1) / std::max<int64_t>(1, config_.cycle_ns)))) {
  build_steps();
}

void Bringup::add_read(uint16_t index, uint8_t sub, uint8_t size, std::string purpose,
                       std::function<std::string(const SdoResult&)> on_result) {
  Step s;
  s.kind = Kind::Sdo;
  s.request = SdoRequest::upload(config_.node, index, sub, size);
  s.purpose = std::move(purpose);
  s.on_result = std::move(on_result);
  steps_.push_back(std::move(s));
}

void Bringup::add_write(uint16_t index, uint8_t sub, SdoData d, std::string purpose) {
  Step s;
  s.kind = Kind::Sdo;
  s.request = SdoRequest::download(config_.node, index, sub, d);
  s.purpose = std::move(purpose);
  steps_.push_back(std::move(s));
}

void Bringup::add_optional_read(uint16_t index, uint8_t sub, uint8_t size, std::string purpose,
                                std::function<std::string(const SdoResult&)> on_result,
                                std::function<std::string()> on_absent) {
  add_read(index, sub, size, std::move(purpose), std::move(on_result));
  steps_.back().optional = true;
  steps_.back().on_absent = std::move(on_absent);
}

void Bringup::add_disable_other_pdos() {
  // CiA 301 §7.5.2.35/§7.5.2.37: bit 31 of the COB-ID = PDO not valid. Read first, change only
  // bit 31 (some devices refuse a change of bit 30), as for the remap (docs/canopen.md §4.1).
  for (int k = 2; k <= 4; ++k) {
    for (const PdoKind kind : {PdoKind::Tpdo, PdoKind::Rpdo}) {
      const PdoId pdo{kind, k};
      const std::string name = std::string(kind == PdoKind::Tpdo ? "TPDO" : "RPDO") + std::to_string(k);
      const uint16_t index = pdo.communication_index();
      add_optional_read(index, 1, 4, name + " COB-ID", [this, index, name](const SdoResult& r) {
        if (r.value & kPdoInvalid) return std::string{};  // not valid: nothing to do
        Step s;
        s.kind = Kind::Sdo;
        s.request = SdoRequest::download(config_.node, index, 1, SdoData::u32(r.value | kPdoInvalid));
        s.purpose = "disable " + name + " (not mapped by the master)";
        steps_.insert(steps_.begin() + static_cast<std::ptrdiff_t>(current_ + 1), std::move(s));
        return std::string{};
      });
    }
  }
}

std::string Bringup::check_expected(const char* what, double expected, double got) const {
  if (expected == 0 || expected == got) return {};
  char buf[160];
  std::snprintf(buf, sizeof buf, "%s is %g on the drive but %g in the configuration", what, got, expected);
  return buf;
}

void Bringup::add_remap(PdoKind kind) {
  const PdoId pdo{kind, 1};
  const bool t = kind == PdoKind::Tpdo;
  std::string name = t ? "TPDO1" : "RPDO1";
  add_read(pdo.communication_index(), 1, 4, name + " COB-ID", [this, pdo, name, t](const SdoResult& r) {
    // The predefined connection set (CiA 301 §7.3.5): TPDO1 on 0x180 + n, RPDO1 on 0x200 + n,
    // 11-bit. Another CAN-ID would be answered or listened to where the master is not.
    const uint32_t want = t ? tpdo_id(1, config_.node) : rpdo_id(1, config_.node);
    if ((r.value & 0x1FFFFFFFu) != want && ((r.value & 0x20000000u) || (r.value & 0x7FFu) != want))
      return name + " COB-ID " + hex(pdo.communication_index(), 4) + ":01 = " + hex(r.value, 8) + " is not CAN-ID " +
             hex(want, 3) + " (" + (t ? "0x180" : "0x200") + " + node, 11-bit): set the drive's PDO COB-ID";
    const auto seq = pdo_remap_sequence(config_.node, pdo, t ? cst_tpdo1_layout() : cst_rpdo1_layout(),
                                        kCstPdoTransmissionType, r.value);
    std::vector<Step> extra;
    for (const SdoRequest& q : seq) {
      Step s;
      s.kind = Kind::Sdo;
      s.request = q;
      s.purpose = name + " remap";
      extra.push_back(std::move(s));
    }
    steps_.insert(steps_.begin() + static_cast<std::ptrdiff_t>(current_ + 1), extra.begin(), extra.end());
    return std::string{};
  });
}

void Bringup::build_steps() {
  DriveParameters& p = params_;
  steps_.push_back({Kind::WaitBoot, {}, "NMT reset communication, wait for boot-up", {}, {}, false, {}});
  add_read(0x1000, 0, 4, "device type", [&p](const SdoResult& r) {
    p.device_type = r.value;
    if ((r.value & 0xFFFF) != 0x0192)
      return "device type 0x1000 = " + hex(r.value, 8) + " is not a CiA 402 drive (low word must be 0x0192)";
    return std::string{};
  });
  // Identity (CiA 301 0x1018): only sub 1 is mandatory. Each value is compared with the
  // expected one when can.yaml gives it (ros2_canopen checks vendor/product at boot, so two
  // joints with swapped node-ids or a replaced drive are caught before any torque).
  const char* identity[4] = {"vendor-id", "product code", "revision", "serial number"};
  uint32_t* identity_dst[4] = {&p.vendor_id, &p.product_code, &p.revision, &p.serial};
  const std::optional<uint32_t>* expect[4] = {&config_.vendor_id, &config_.product_code, &config_.revision,
                                              &config_.serial};
  for (uint8_t k = 1; k <= 4; ++k) {
    uint32_t* dst = identity_dst[k - 1];
    const std::optional<uint32_t>* want = expect[k - 1];
    const std::string what = identity[k - 1];
    auto on_value = [dst, want, what, k](const SdoResult& r) {
      *dst = r.value;
      if (*want && **want != r.value)
        return "identity 0x1018:0" + std::to_string(k) + " " + what + " is " + hex(r.value, 8) + " on the drive but " +
               hex(**want, 8) + " in can.yaml (joints[].identity): another drive on this node-id (swapped node-ids?)";
      return std::string{};
    };
    if (k == 1) {
      add_read(0x1018, k, 4, what, on_value);
    } else {
      add_optional_read(0x1018, k, 4, what, on_value, [want, what, k] {
        if (!*want) return std::string{};
        return "identity 0x1018:0" + std::to_string(k) + " " + what + " is absent on the drive but can.yaml expects " +
               hex(**want, 8);
      });
    }
  }
  add_read(0x6502, 0, 4, "supported drive modes", [&p](const SdoResult& r) {
    p.supported_modes = r.value;
    if (!(r.value & (1u << 9))) return "supported drive modes 0x6502 = " + hex(r.value, 8) + " lack CST (bit 9)";
    return std::string{};
  });
  add_read(0x6076, 0, 4, "rated torque", [this, &p](const SdoResult& r) {
    p.rated_torque_mNm = r.value;
    if (r.value == 0) return std::string("rated torque 0x6076 is 0 mNm");
    return check_expected("rated torque 0x6076 [mNm]", config_.rated_torque_mNm, r.value);
  });
  // 0x608F and 0x6091 are optional in CiA 402: absent, the configured values stand for them.
  auto encoder_absent = [this, &p] {
    if (config_.inc_per_rev <= 0)
      return std::string(
          "encoder resolution 0x608F is absent on the drive and not configured (encoder_counts_per_rev)");
    p.encoder_increments = static_cast<uint32_t>(config_.inc_per_rev);
    p.encoder_revolutions = 1;
    p.encoder_from_config = true;
    return std::string{};
  };
  add_optional_read(
      0x608F, 1, 4, "encoder increments",
      [&p](const SdoResult& r) {
        p.encoder_increments = r.value;
        return std::string{};
      },
      encoder_absent);
  add_optional_read(
      0x608F, 2, 4, "encoder motor revolutions",
      [this, &p](const SdoResult& r) {
        if (p.encoder_from_config) return std::string{};
        p.encoder_revolutions = r.value;
        if (p.inc_per_rev() <= 0) return std::string("encoder resolution 0x608F is not positive");
        return check_expected("encoder resolution 0x608F [inc/rev]", config_.inc_per_rev, p.inc_per_rev());
      },
      [] { return std::string{}; });
  auto gear_absent = [this, &p] {
    if (config_.gear_ratio <= 0)
      return std::string("gear ratio 0x6091 is absent on the drive and not configured (gear_ratio)");
    p.gear_from_config = true;
    return std::string{};
  };
  add_optional_read(
      0x6091, 1, 4, "gear motor revolutions",
      [&p](const SdoResult& r) {
        p.gear_motor_revs = r.value;
        return std::string{};
      },
      gear_absent);
  add_optional_read(
      0x6091, 2, 4, "gear shaft revolutions",
      [this, &p](const SdoResult& r) {
        if (p.gear_from_config) return std::string{};
        p.gear_shaft_revs = r.value;
        if (p.gear_ratio() <= 0) return std::string("gear ratio 0x6091 is not positive");
        return check_expected("gear ratio 0x6091", config_.gear_ratio, p.gear_ratio());
      },
      [] { return std::string{}; });
  // The factor group (CiA 402 §6.3 / docs/canopen.md §8.6): the master converts raw increments, so the
  // drive must report 0x6064 unscaled. A feed constant 0x6092 ≠ 1 scales 0x6064 into user
  // units (0x6064 = 0x6063 · 0x6092 / (0x608F · 0x6091) on drives that scale): refuse, naming
  // the objects. And compare 0x6064 with 0x6063 (internal value, increments) where it exists.
  add_optional_read(0x6092, 1, 4, "feed constant feed", [&p](const SdoResult& r) {
    p.feed = r.value;
    return std::string{};
  });
  add_optional_read(0x6092, 2, 4, "feed constant shaft revolutions", [&p](const SdoResult& r) {
    if (p.feed != r.value)
      return "feed constant 0x6092 = " + std::to_string(p.feed) + "/" + std::to_string(r.value) +
             " is not 1: the drive scales position actual value 0x6064 into user units, while the master reads raw "
             "increments (0x608F, 0x6091); set 0x6092:1 = 0x6092:2 (factor group identity) on the drive";
    return std::string{};
  });
  add_read(0x6064, 0, 4, "position actual value", [&p](const SdoResult& r) {
    p.position_actual = r.as_signed();
    return std::string{};
  });
  add_optional_read(0x6063, 0, 4, "position actual internal value", [&p](const SdoResult& r) {
    if (r.as_signed() != p.position_actual)
      return "position actual value 0x6064 = " + std::to_string(p.position_actual) +
             " differs from its internal value 0x6063 = " + std::to_string(r.as_signed()) +
             ": the drive scales 0x6064 (factor group 0x608F/0x6091/0x6092 not identity); the master needs raw "
             "increments";
    return std::string{};
  });
  add_read(0x6072, 0, 2, "max torque", [&p](const SdoResult& r) {
    p.max_torque_permille = static_cast<uint16_t>(r.value);
    return std::string{};
  });
  add_write(0x6060, 0, SdoData::i8(kModeCst), "CST");
  const auto ip = interpolation_period(config_.cycle_ns);
  // An unrepresentable period is rejected by the master's configuration; {1, -3} keeps the
  // sequence well-formed if one slips through.
  add_write(0x60C2, 1, SdoData::u8(ip ? ip->first : 1), "interpolation period value");
  add_write(0x60C2, 2, SdoData::i8(ip ? ip->second : -3), "interpolation period exponent");
  // CiA 301: 0x1006 communication cycle period (the drive's SYNC-timeout reference) and
  // 0x1007 synchronous window length (0 = not used), both in µs.
  add_write(0x1006, 0, SdoData::u32(static_cast<uint32_t>(config_.cycle_ns / 1000)), "communication cycle period us");
  add_write(0x1007, 0, SdoData::u32(config_.sync_window_us), "synchronous window length us");
  steps_[steps_.size() - 2].optional = true;  // both optional in CiA 301: absent, not written
  steps_.back().optional = true;
  add_write(od::kHeartbeatProducer, 0, SdoData::u16(config_.heartbeat_producer_ms), "heartbeat producer ms");
  add_write(od::kHeartbeatConsumer, 1,
            SdoData::u32(heartbeat_consumer_entry(config_.master_node, config_.master_heartbeat_timeout_ms)),
            "watch the master's heartbeat");
  add_write(0x6007, 0, SdoData::i16(config_.abort_connection_option), "abort connection option");
  add_remap(PdoKind::Tpdo);
  add_remap(PdoKind::Rpdo);
  add_disable_other_pdos();
  steps_.push_back({Kind::NmtStart, {}, "NMT start", {}, {}, false, {}});
  steps_.push_back({Kind::Walk, {}, "controlword walk to Switched on", {}, DriveState::SwitchedOn, false, {}});
  add_read(0x6061, 0, 1, "mode display", [](const SdoResult& r) {
    if (r.as_signed() != kModeCst)
      return "modes of operation display 0x6061 = " + std::to_string(r.as_signed()) + ", expected 10 (CST)";
    return std::string{};
  });
  // Bring-up ends here, in Switched on: a drive with automatic brake control opens its brake on
  // Operation enabled, so entering it at 0 torque would let a loaded joint sag. Only the HAL's
  // enable sends 0x000F, with the holding torque in the same RPDO1 (Cia402Drive).
}

std::string Bringup::step_name() const {
  if (current_ >= steps_.size()) return "done";
  const Step& s = steps_[current_];
  if (s.kind == Kind::Sdo) return "SDO " + describe_sdo_request(s.request, s.purpose);
  return s.purpose;
}

void Bringup::fail(std::string why) {
  status_ = Status::Failed;
  error_ = std::move(why);
}

std::vector<can_frame> Bringup::start(int64_t now_ns) {
  status_ = Status::Running;
  current_ = 0;
  return enter_step(now_ns);
}

std::vector<can_frame> Bringup::enter_step(int64_t now_ns) {
  std::vector<can_frame> out;
  step_started_ns_ = now_ns;
  if (current_ >= steps_.size()) {
    status_ = Status::Done;
    return out;
  }
  Step& s = steps_[current_];
  switch (s.kind) {
    case Kind::WaitBoot: out.push_back(nmt_command(NmtCommand::ResetCommunication, config_.node)); break;
    case Kind::Sdo: out.push_back(sdo_.start(s.request, now_ns, s.purpose)); break;
    case Kind::NmtStart: {
      out.push_back(nmt_command(NmtCommand::Start, config_.node));
      started_operational_ = true;
      auto more = advance(now_ns);
      out.insert(out.end(), more.begin(), more.end());
      break;
    }
    case Kind::Walk:
      if (have_statusword_ && decode_statusword(statusword_) == s.walk_until) return advance(now_ns);
      break;
  }
  return out;
}

std::vector<can_frame> Bringup::advance(int64_t now_ns) {
  ++current_;
  return enter_step(now_ns);
}

std::vector<can_frame> Bringup::handle_sdo(SdoCompletion&& c, int64_t now_ns) {
  std::vector<can_frame> out;
  if (c.client_abort) out.push_back(*c.client_abort);
  const Step& step = steps_[current_];
  const bool absent = c.result.outcome == SdoOutcome::Aborted &&
                      (c.result.abort_code == sdo_abort::kNoObject || c.result.abort_code == sdo_abort::kNoSubindex);
  if (!c.ok() && step.optional && absent) {
    const auto on_absent = step.on_absent;  // a copy: it may insert steps
    if (on_absent) {
      if (std::string why = on_absent(); !why.empty()) {
        fail("node " + std::to_string(config_.node) + ": " + why + " [sent " + to_string(c.sent) + ", got " +
             to_string(*c.reply) + "]");
        return out;
      }
    }
    auto more = advance(now_ns);
    out.insert(out.end(), more.begin(), more.end());
    return out;
  }
  if (!c.ok()) {
    fail(c.error);
    return out;
  }
  auto on_result = steps_[current_].on_result;  // a copy: it may insert steps
  if (on_result) {
    std::string why = on_result(c.result);
    if (!why.empty()) {
      fail("node " + std::to_string(config_.node) + ": " + why + " [sent " + to_string(c.sent) + ", got " +
           to_string(*c.reply) + "]");
      return out;
    }
  }
  auto more = advance(now_ns);
  out.insert(out.end(), more.begin(), more.end());
  return out;
}

std::vector<can_frame> Bringup::on_frame(const can_frame& f, int64_t now_ns) {
  if (status_ != Status::Running) return {};
  const auto id = standard_id(f);
  if (!id) return {};
  // TPDO1: keep the statusword whatever the step (the walk decides on it).
  if (*id == tpdo_id(1, config_.node)) {
    int64_t v[3];
    const PdoStatus ps = unpack_pdo(cst_tpdo1_layout(), f, v);
    if (ps != PdoStatus::Ok && ps != PdoStatus::TooLong) return {};
    statusword_ = static_cast<uint16_t>(v[0]);
    have_statusword_ = true;
    tpdo_outstanding_ = false;
    const DriveState st = decode_statusword(statusword_);
    Step& s = steps_[current_];
    if (s.kind == Kind::Walk) {
      if (st != last_state_) step_started_ns_ = now_ns;  // each state change restarts the clock
      last_state_ = st;
      if (st == s.walk_until) return advance(now_ns);
    }
    last_state_ = st;
    return {};
  }
  Step& s = steps_[current_];
  if (s.kind == Kind::WaitBoot) {
    if (*id != heartbeat_id(config_.node)) return {};
    const auto hb = decode_heartbeat(f);
    if (hb && hb->boot_up()) return advance(now_ns);
    return {};
  }
  if (s.kind == Kind::Sdo) {
    if (auto c = sdo_.on_frame(f)) return handle_sdo(std::move(*c), now_ns);
  }
  return {};
}

bool Bringup::awaiting_frame() const {
  if (status_ != Status::Running) return false;
  switch (steps_[current_].kind) {
    case Kind::WaitBoot: return true;
    case Kind::Sdo: return sdo_.pending();
    case Kind::NmtStart:
    case Kind::Walk: break;
  }
  return started_operational_ && tpdo_outstanding_;
}

std::vector<can_frame> Bringup::on_cycle(int64_t now_ns) {
  std::vector<can_frame> out;
  if (status_ != Status::Running) return out;
  Step& s = steps_[current_];
  switch (s.kind) {
    case Kind::WaitBoot:
      if (now_ns - step_started_ns_ >= config_.boot_timeout_ns) {
        fail("node " + std::to_string(config_.node) + ": no boot-up " +
             to_string(heartbeat_frame(config_.node, NmtState::BootUp)) + " within " + ms(config_.boot_timeout_ns) +
             " after NMT reset communication " + to_string(nmt_command(NmtCommand::ResetCommunication, config_.node)));
        return out;
      }
      break;
    case Kind::Sdo:
      if (auto c = sdo_.check_timeout(now_ns)) {
        out = handle_sdo(std::move(*c), now_ns);
        if (failed()) return out;
      }
      break;
    case Kind::Walk: {
      if (now_ns - step_started_ns_ >= config_.state_timeout_ns) {
        const DriveState target = s.walk_until;
        fail("node " + std::to_string(config_.node) + ": " + s.purpose + ": stuck in " +
             to_string(have_statusword_ ? decode_statusword(statusword_) : DriveState::Unknown) + " for " +
             ms(config_.state_timeout_ns) + " (statusword " + hex(statusword_, 4) +
             (have_statusword_ ? "" : ", no TPDO1 received") + ", last controlword " + hex(last_cw_, 4) +
             "), waiting for " + to_string(target));
        return out;
      }
      last_cw_ = stepper_.step(have_statusword_ ? decode_statusword(statusword_) : DriveState::Unknown,
                               DriveTarget::SwitchedOn);
      break;
    }
    case Kind::NmtStart: break;
  }
  if (started_operational_ && status_ == Status::Running) {
    tpdo_outstanding_ = true;  // the caller sends SYNC after on_cycle()
    can_frame r{};
    r.can_id = rpdo_id(1, config_.node);
    const int64_t v[2] = {last_cw_, 0};
    pack_pdo(cst_rpdo1_layout(), v, r);
    out.push_back(r);
  }
  return out;
}

}  // namespace torquelab::can::master
