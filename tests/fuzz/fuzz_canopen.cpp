// libFuzzer target: the CANopen / CiA 402 / ATI codecs of hal/can/canopen on received frames.
// Byte 0 picks the codec; the rest are its parameters and frames (fuzz_input.h). Beyond the
// sanitizers, each codec's own promises are checked: what decodes re-encodes to the same frame,
// a PDO unpacked and packed again gives its bytes back, a state machine's statusword decodes to
// its state, conversions stay in their documented ranges.
#include <cmath>
#include <stdexcept>
#include <string>
#include <vector>

#include "fuzz_input.h"
#include "hal/can/canopen/ati_ft.h"
#include "hal/can/canopen/bus_budget.h"
#include "hal/can/canopen/cia402.h"
#include "hal/can/canopen/cia402_slave.h"
#include "hal/can/canopen/cob_id.h"
#include "hal/can/canopen/cst_units.h"
#include "hal/can/canopen/emcy.h"
#include "hal/can/canopen/nmt.h"
#include "hal/can/canopen/pdo.h"
#include "hal/can/canopen/sdo.h"

namespace {
using namespace torquelab::canopen;
using torquelab::fuzz::fail;
using torquelab::fuzz::Input;
constexpr const char* kTarget = "fuzz_canopen";

/// Same 11-bit data frame, DLC and data bytes (a received id may carry bits above the 11 the
/// codecs read; frame.h standard_id() ignores them).
bool same_frame(const can_frame& a, const can_frame& b) {
  if (standard_id(a) != standard_id(b) || a.len != b.len) return false;
  for (int i = 0; i < a.len; ++i)
    if (a.data[i] != b.data[i]) return false;
  return true;
}

void heartbeat(Input& in) {
  const can_frame f = in.frame();
  const auto h = decode_heartbeat(f);
  if (!h) return;
  if (!valid_node_id(h->node)) fail(kTarget, "heartbeat decoded with node " + std::to_string(h->node));
  can_frame back = heartbeat_frame(h->node, h->state);
  back.data[0] |= f.data[0] & 0x80;  // the toggle bit is ignored by the decoder
  if (!same_frame(back, f)) fail(kTarget, "heartbeat " + to_string(f) + " re-encodes as " + to_string(back));
  (void)to_string(h->state);
}

void nmt(Input& in) {
  static const NmtCommand kCommands[] = {NmtCommand::Start, NmtCommand::Stop, NmtCommand::EnterPreOperational,
                                         NmtCommand::ResetNode, NmtCommand::ResetCommunication};
  const NmtCommand c = kCommands[in.u8() % 5];
  const int node = in.u8() % 128;  // 0 = all
  const can_frame f = nmt_command(c, node);
  if (f.can_id != 0 || f.len != 2 || f.data[0] != static_cast<uint8_t>(c) || f.data[1] != node)
    fail(kTarget, "NMT command frame " + to_string(f));
  (void)to_string(c);
  (void)classify_cob_id(in.u32());
}

SdoRequest sdo_request(Input& in) {
  const int node = 1 + in.u8() % 127;
  const uint16_t index = in.u16();
  const uint8_t sub = in.u8();
  const uint8_t mode = in.u8();
  if (mode & 1) return SdoRequest::upload(node, index, sub, static_cast<uint8_t>((mode >> 1) % 5));
  SdoData d;
  d.bits = in.u32();
  d.size = static_cast<uint8_t>(1 + (mode >> 1) % 4);
  return SdoRequest::download(node, index, sub, d);
}

void sdo(Input& in) {
  const SdoRequest r = sdo_request(in);
  const can_frame reply = in.frame();
  const SdoResult res = decode_sdo_response(r, reply);
  if (res.outcome == SdoOutcome::Uploaded) {
    if (res.size < 1 || res.size > 4) fail(kTarget, "SDO upload of " + std::to_string(res.size) + " bytes");
    if (r.expected_size && res.size != r.expected_size) fail(kTarget, "SDO upload size differs from the expected");
    (void)res.as_signed();
  }
  if (!res.ok() && res.error.empty()) fail(kTarget, "SDO failure without a message: " + to_string(reply));
  (void)sdo_abort_text(res.abort_code);
  (void)encode(r);
  (void)sdo_abort_frame(r, in.u32());
  // The transfer: a pending request offered frames and a clock.
  SdoTransfer t(static_cast<int64_t>(in.u32()));
  (void)t.start(r, 0);
  int64_t now = 0;
  while (t.pending() && in.left() > 0) {
    if (in.u8() & 1) {
      now += in.u32();
      (void)t.check_timeout(now);
    } else {
      (void)t.on_frame(in.frame());
    }
  }
}

void pdo(Input& in) {
  std::vector<PdoField> fields(in.u8() % 10);
  for (PdoField& f : fields) {
    f.entry = PdoMapEntry::from_value(in.u32());
    f.sign = in.u8() & 1 ? Signedness::Signed : Signedness::Unsigned;
  }
  PdoLayout layout;
  try {
    layout = PdoLayout(fields);
  } catch (const std::invalid_argument&) {
    return;  // documented refusal of a bad mapping
  }
  if (layout.byte_length() > CAN_MAX_DLEN) fail(kTarget, "PDO layout longer than 8 bytes");
  const can_frame f = in.frame();
  int64_t values[8] = {};
  const std::span<int64_t> v(values, layout.size());
  const PdoStatus s = unpack_pdo(layout, f, v);
  if (s == PdoStatus::Ok || s == PdoStatus::TooLong) {
    can_frame back{};
    if (pack_pdo(layout, v, back) != PdoStatus::Ok) fail(kTarget, "unpacked PDO values do not pack: " + to_string(f));
    for (int i = 0; i < layout.byte_length(); ++i)
      if (back.data[i] != f.data[i]) fail(kTarget, "PDO " + to_string(f) + " packs back as " + to_string(back));
  }
  // Packing arbitrary values: in range or refused.
  for (auto& x : values) x = in.i64();
  can_frame out{};
  (void)pack_pdo(layout, v, out);
  (void)to_string(s);
  (void)pdo_remap_sequence(1 + in.u8() % 127, PdoId{in.u8() & 1 ? PdoKind::Rpdo : PdoKind::Tpdo, 1 + in.u8() % 4},
                           layout, in.u8(), in.u32());
}

void emcy(Input& in) {
  const can_frame f = in.frame();
  const auto e = decode_emcy(f);
  (void)emcy_code_text(in.u16());
  (void)error_register_text(in.u8());
  if (!e) return;
  if (!valid_node_id(e->node)) fail(kTarget, "EMCY decoded with node " + std::to_string(e->node));
  (void)emcy_code_text(e->error_code);
  (void)error_register_text(e->error_register);
  if (f.len == 8 && !same_frame(encode_emcy(*e), f)) fail(kTarget, "EMCY " + to_string(f) + " does not re-encode");
}

void cia402(Input& in) {
  (void)to_string(decode_statusword(in.u16()));
  (void)controlword_for_transition(static_cast<int8_t>(in.u8()));
  Cia402Slave::Options o;
  o.quick_stop_option = in.u8() % 9;
  o.quick_stop_steps = 1 + in.u8() % 4;
  Cia402Slave slave(o);
  uint16_t last = 0;
  while (in.left() > 0) {
    const uint8_t op = in.u8();
    if (op < 16) {
      slave.inject_fault(in.u16(), op & 1);
    } else if (op < 24) {
      slave.clear_fault_condition();
    } else {
      // The master's walk toward a target (next_controlword) or a raw controlword.
      const DriveTarget target = static_cast<DriveTarget>(op % 4);
      const uint16_t cw = op < 128 ? next_controlword(decode_statusword(slave.statusword()), target, last) : in.u16();
      last = cw;
      (void)slave.step(cw);
    }
    if (decode_statusword(slave.statusword()) != slave.state())
      fail(kTarget, std::string("slave statusword decodes to another state than ") + to_string(slave.state()));
    if (slave.last_transitions().size() > 2) fail(kTarget, "more than two transitions in one step");
  }
}

void ati(Input& in) {
  const uint8_t base = in.u8() & 0x7F;
  const can_frame f = in.frame();
  (void)decode_ati_sg_first(base, f);
  (void)decode_ati_sg_second(base, f);
  if (const auto c = decode_ati_counts(base, f)) (void)c->counts_per_force;
  if (const auto u = decode_ati_units(base, f)) {
    (void)ati_force_unit_name(u->force);
    (void)ati_torque_unit_name(u->torque);
  }
  const std::array<can_frame, 3> row{f, in.frame(), in.frame()};
  (void)decode_ati_matrix_row(base, row);
  AtiSampleAssembler a(base);
  AtiCalibration cal;
  for (auto& r : cal.matrix)
    for (auto& m : r) m = static_cast<float>(static_cast<int16_t>(in.u16())) / 256.0f;
  cal.counts_per_force = 1 + in.u16();
  cal.counts_per_torque = 1 + in.u16();
  while (in.left() > 0) {
    const auto e = in.u8() & 1 ? a.on_request() : a.on_frame(in.frame());
    (void)to_string(e);
    if (e == AtiSampleAssembler::Event::Sample) {
      const auto w = ati_wrench(cal, a.sample(), {});
      for (double x : w)
        if (!std::isfinite(x)) fail(kTarget, "non-finite wrench from a finite calibration");
    }
  }
}

void units(Input& in) {
  const double rated = in.f64(), tau = in.f64();
  const uint16_t max = in.u16();
  const int16_t t = torque_Nm_to_permille(tau, rated, max);
  if (std::abs(static_cast<int>(t)) > std::min<int>(max, 32767)) fail(kTarget, "torque permille beyond its limit");
  (void)torque_permille_to_Nm(static_cast<int32_t>(in.u32()), rated);
  // Positions and velocities as the drive driver converts them: 0x6064 / 0x606C are INTEGER32.
  const double inc_per_rev = 1.0 + in.u32(), gear = 1.0 + in.u16() / 16.0;  // > 0, as can.yaml demands
  const auto pos = static_cast<int32_t>(in.u32()), vel = static_cast<int32_t>(in.u32());
  const int64_t offset = static_cast<int32_t>(in.u32());
  const double q = position_inc_to_rad(pos, inc_per_rev, gear, offset);
  if (position_rad_to_inc(q, inc_per_rev, gear, offset) != pos) fail(kTarget, "position does not round-trip");
  const auto scale = velocity_scale_from_si_unit(in.u32());
  (void)velocity_to_rad_s(vel, scale.value_or(VelocityScale{}), inc_per_rev, gear);
}

void budget(Input& in) {
  BusConfig c;
  c.bitrate_bps = in.i64();
  c.cycle_ns = in.i64();
  c.sync_bytes = in.u8() & 1;
  c.ati_ft = in.u8() & 1;
  c.load_limit_percent = in.u8();
  c.drives.resize(in.u8() % 8);
  for (auto& d : c.drives) {
    d.rpdo_bytes.assign(in.u8() % 4, in.u8() % 9);
    d.tpdo_bytes.assign(in.u8() % 4, in.u8() % 9);
  }
  const BusCheck r = check_bus_budget(c);
  if (!r.ok && r.message.empty()) fail(kTarget, "bus budget refused without a message");
  if (!c.drives.empty())
    (void)max_drives_per_bus(c.drives[0], c.bitrate_bps, c.cycle_ns, c.load_limit_percent, in.u8() & 1, c.sync_bytes);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  Input in(data, size);
  switch (in.u8() % 10) {
    case 0: heartbeat(in); break;
    case 1: nmt(in); break;
    case 2: sdo(in); break;
    case 3: pdo(in); break;
    case 4: emcy(in); break;
    case 5: cia402(in); break;
    case 6: ati(in); break;
    case 7: units(in); break;
    case 8: budget(in); break;
    case 9: (void)to_string(in.frame()); break;
  }
  return 0;
}
