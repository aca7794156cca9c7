#include "hal/can/master/can_master.h"

#include <cerrno>

#include <poll.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <set>
#include <stdexcept>

#include "hal/can/canopen/bus_budget.h"
#include "hal/can/canopen/cob_id.h"
#include "hal/can/canopen/emcy.h"
#include "hal/can/canopen/nmt.h"
#include "hal/can/canopen/sync.h"
#include "hal/can/master/cst_pdo.h"

namespace torquelab::can::master {

using namespace canopen;

std::vector<std::string> check_master_config(const CanMasterConfig& c) {
  std::vector<std::string> err;
  if (c.buses.empty()) err.push_back("CAN master: no bus configured");
  if (!valid_node_id(c.master_node))
    err.push_back("CAN master: master node-id " + std::to_string(c.master_node) + " is not 1..127");
  if (c.cycle_ns <= 0 || !interpolation_period(c.cycle_ns))
    err.push_back("CAN master: cycle " + std::to_string(c.cycle_ns) +
                  " ns cannot be expressed in 0x60C2 (value 1..255 × 10^-3..10^-6 s)");
  std::vector<std::set<int>> nodes(c.buses.size());
  for (size_t i = 0; i < c.drives.size(); ++i) {
    const auto& d = c.drives[i];
    const std::string who = "drive '" + d.drive.name + "'";
    if (d.bus < 0 || static_cast<size_t>(d.bus) >= c.buses.size()) {
      err.push_back(who + ": bus index " + std::to_string(d.bus) + " does not exist (" +
                    std::to_string(c.buses.size()) + " buses)");
      continue;
    }
    if (!valid_node_id(d.drive.node)) {
      err.push_back(who + ": node-id " + std::to_string(d.drive.node) + " is not 1..127");
      continue;
    }
    if (d.drive.node == c.master_node)
      err.push_back(who + ": node-id " + std::to_string(d.drive.node) + " is the master's own");
    if (!nodes[d.bus].insert(d.drive.node).second)
      err.push_back(who + ": node-id " + std::to_string(d.drive.node) + " is used twice on bus '" +
                    c.buses[d.bus].name + "'");
  }
  if (c.ft && (c.ft->bus < 0 || static_cast<size_t>(c.ft->bus) >= c.buses.size()))
    err.push_back("F/T sensor: bus index " + std::to_string(c.ft->bus) + " does not exist");
  if (c.cycle_ns <= 0) return err;
  for (size_t b = 0; b < c.buses.size(); ++b) {
    BusConfig bc;
    bc.bitrate_bps = c.buses[b].bitrate_bps;
    bc.cycle_ns = c.cycle_ns;
    bc.load_limit_percent = c.load_limit_percent;
    for (const auto& d : c.drives)
      if (d.bus == static_cast<int>(b)) bc.drives.push_back(cst_pdo_set());
    bc.ati_ft = c.ft && c.ft->bus == static_cast<int>(b);
    const BusCheck chk = check_bus_budget(bc);
    if (!chk.ok) err.push_back("bus '" + c.buses[b].name + "': " + chk.message);
  }
  return err;
}

CanMaster::CanMaster(CanMasterConfig config, std::vector<std::unique_ptr<CanPort>> ports)
    : config_(std::move(config)), ports_(std::move(ports)) {
  std::vector<std::string> err = check_master_config(config_);
  if (ports_.size() != config_.buses.size())
    err.push_back("CAN master: " + std::to_string(ports_.size()) + " ports for " +
                  std::to_string(config_.buses.size()) + " buses");
  for (const auto& p : ports_)
    if (!p) err.push_back("CAN master: a bus has no port");
  if (!err.empty()) {
    std::string m = err.front();
    for (size_t i = 1; i < err.size(); ++i) m += "; " + err[i];
    throw std::invalid_argument(m);
  }
  node_to_drive_.assign(config_.buses.size(), {});
  for (auto& a : node_to_drive_) a.fill(-1);
  for (size_t i = 0; i < config_.drives.size(); ++i) {
    auto& e = config_.drives[i];
    e.drive.cycle_ns = config_.cycle_ns;
    e.drive.fault_reset_hold_ns = config_.fault_reset_hold_ns;
    drives_.push_back(std::make_unique<Cia402Drive>(e.drive));
    node_to_drive_[e.bus][e.drive.node] = static_cast<int16_t>(i);
    BringupConfig bc;
    bc.node = e.drive.node;
    bc.master_node = config_.master_node;
    bc.cycle_ns = config_.cycle_ns;
    bc.heartbeat_producer_ms = config_.drive_heartbeat_ms;
    bc.master_heartbeat_timeout_ms = config_.drive_watch_master_ms;
    bc.sync_window_us = config_.sync_window_us;
    bc.boot_timeout_ns = config_.boot_timeout_ns;
    bc.sdo_timeout_ns = config_.sdo_timeout_ns;
    bc.state_timeout_ns = config_.state_timeout_ns;
    bc.fault_reset_hold_ns = config_.fault_reset_hold_ns;
    bc.rated_torque_mNm = static_cast<uint32_t>(e.drive.rated_torque_mNm);
    bc.inc_per_rev = e.drive.inc_per_rev;
    bc.gear_ratio = e.drive.gear_ratio;
    bc.vendor_id = e.identity_vendor;
    bc.product_code = e.identity_product;
    bc.revision = e.identity_revision;
    bc.serial = e.identity_serial;
    bringups_.push_back(std::make_unique<Bringup>(bc));
  }
  if (config_.ft) ft_ = std::make_unique<AtiFtSensor>(config_.ft->sensor);
  for (auto& p : ports_) sdo_.push_back(std::make_unique<SdoClient>(*p, config_.sdo_timeout_ns));
  last_heartbeat_ns_.assign(drives_.size(), 0);
  bus_sync_.assign(ports_.size(), BusSync{});
  answered_.assign(drives_.size(), 0);
  answers_.assign(drives_.size(), 0);
  lag_.assign(drives_.size(), 0);
  steady_lag_.assign(drives_.size(), 0);
  rebooted_.assign(drives_.size(), false);
  recovering_.assign(drives_.size(), false);
  stats_.links.assign(drives_.size(), DriveLink{});
  // Own frames tell which SYNC an answer follows; error frames tell of bus-off and restarts.
  for (auto& p : ports_) {
    p->set_recv_own(true);
    p->set_error_mask(CAN_ERR_BUSOFF | CAN_ERR_RESTARTED | CAN_ERR_CRTL);
  }
  stats_.tx_dropped.assign(ports_.size(), 0);
  stats_.bad_frames.assign(ports_.size(), 0);
  stats_.controller_warnings.assign(ports_.size(), 0);
  stats_.last_send_error.assign(ports_.size(), std::string{});
}

void CanMaster::send(size_t bus, const can_frame& f) {
  const SendStatus st = ports_[bus]->send(f);
  if (st.ok()) return;
  ++stats_.tx_dropped[bus];
  // A full queue is the expected back-pressure; anything else (ENETDOWN, ENODEV…) is named.
  if (st.result == SendResult::error) {
    stats_.last_send_error[bus] = "bus " + config_.buses[bus].name + ": " + st.message();
    interface_gone(bus, st);
  }
}

void CanMaster::interface_gone(size_t bus, const SendStatus& st) {
  // The kernel reports `ip link set canX down` (ENETDOWN) or an unplugged adapter (ENODEV) once
  // per socket, to its next call: when that is a write, the reads that follow find nothing and
  // only this write tells. Latch the bus failed as drain() does for a read.
  if (bus_sync_[bus].failed || (st.error_number != ENETDOWN && st.error_number != ENODEV)) return;
  bus_sync_[bus].failed = true;
  bus_fault(bus, "port error: " + st.message() + " (bus gone? the hub or interface must be back before RESET)");
}
void CanMaster::send_all(size_t bus, const std::vector<can_frame>& frames) {
  for (const can_frame& f : frames) send(bus, f);
}

void CanMaster::sent_sync(size_t bus, int64_t now_ns) {
  BusSync& b = bus_sync_[bus];
  ++b.sent;
  // Real time: the clock at the send itself, not the cycle's `now` — a thread held up between
  // the two (seen: 9.6 ms inside a write() on this kernel) would date the SYNC too early, and
  // the velocity of its answer would come out ten times too high.
  // (The time elapsed since the cycle began is added to the caller's `now`, so a caller on
  // virtual time keeps its clock.)
  b.sent_ns[b.sent % kSyncRing] =
      config_.lockstep || !config_.date_sync_at_send ? now_ns : now_ns + (monotonic_now().count() - cycle_mono_ns_);
  const SendStatus st = ports_[bus]->send(sync_frame());
  const bool out = st.ok();
  if (!out) ++stats_.tx_dropped[bus];
  if (st.result == SendResult::error) {
    stats_.last_send_error[bus] = "bus " + config_.buses[bus].name + ": " + st.message();
    interface_gone(bus, st);
  }
  b.went_out[b.sent % kSyncRing] = out;  // a SYNC the port refused has no echo to wait for
}

void CanMaster::on_sync_echo(size_t bus) {
  BusSync& b = bus_sync_[bus];
  b.echoes = true;
  uint64_t e = b.echoed + 1;
  while (e <= b.sent && b.sent - e < kSyncRing && !b.went_out[e % kSyncRing]) ++e;
  if (e <= b.sent) b.echoed = e;
}

bool CanMaster::fresh(size_t drive) const { return answered_[drive] >= bus_sync_[config_.drives[drive].bus].sent; }

void SyncIntervals::add(int64_t ns) {
  if (ns < 0) return;
  ++buckets_[std::min<int64_t>(ns / 10'000, kBuckets - 1)];
  ++count_;
  max_ns_ = std::max(max_ns_, ns);
}

double SyncIntervals::percentile_us(double p) const {
  if (count_ == 0) return 0;
  const auto rank = static_cast<uint64_t>(std::ceil(p * static_cast<double>(count_)));
  uint64_t seen = 0;
  for (int i = 0; i < kBuckets; ++i) {
    seen += buckets_[i];
    if (seen >= std::max<uint64_t>(rank, 1)) return i * 10.0 + 5.0;
  }
  return max_us();
}

void CanMaster::start_bringup(int64_t now_ns) {
  bringup_error_.clear();
  for (size_t i = 0; i < bringups_.size(); ++i) send_all(config_.drives[i].bus, bringups_[i]->start(now_ns));
  if (ft_) send_all(config_.ft->bus, ft_->calibration_requests());  // counts, units, matrix (docs/canopen.md §10)
  next_cycle_ns_ = now_ns;
}

void CanMaster::master_heartbeat(int64_t now_ns) {
  if (now_ns < next_master_heartbeat_ns_) return;
  next_master_heartbeat_ns_ = now_ns + int64_t{config_.master_heartbeat_ms} * 1'000'000;
  for (size_t b = 0; b < ports_.size(); ++b) send(b, heartbeat_frame(config_.master_node, NmtState::Operational));
}

CanMaster::BringupStatus CanMaster::step_bringup(int64_t now_ns) {
  return step_bringup(now_ns, now_ns >= next_cycle_ns_);
}

bool CanMaster::bringup_quiet() const {
  if (ft_ && (ft_->calibrating() || (ft_first_requested_ && ft_->samples() == 0))) return false;
  for (size_t i = 0; i < bringups_.size(); ++i) {
    if (bringups_[i]->awaiting_frame()) return false;
    if (bringups_[i]->done() && syncing_ && !fresh(i)) return false;
  }
  return true;
}

CanMaster::BringupStatus CanMaster::step_bringup(int64_t now_ns, bool cycle_due) {
  cycle_mono_ns_ = monotonic_now().count();
  drain(now_ns, true);
  for (const auto& b : bringups_) {
    if (b->failed()) {
      bringup_error_ = b->error();
      return BringupStatus::Failed;
    }
  }
  if (cycle_due) {
    next_cycle_ns_ = now_ns + config_.cycle_ns;
    std::vector<bool> sync(ports_.size(), false);
    for (size_t i = 0; i < bringups_.size(); ++i) {
      Bringup& b = *bringups_[i];
      const size_t bus = config_.drives[i].bus;
      if (b.done()) {  // keep it where it is until every drive is up
        send(bus, drives_[i]->rpdo_frame());
        sync[bus] = true;
        continue;
      }
      send_all(bus, b.on_cycle(now_ns));
      if (b.failed()) {
        bringup_error_ = b.error();
        return BringupStatus::Failed;
      }
      if (b.wants_sync()) sync[bus] = true;
    }
    if (config_.lockstep) sync.assign(ports_.size(), true);  // every bus counts every SYNC
    bool any = false;
    for (size_t bus = 0; bus < ports_.size(); ++bus) {
      if (!sync[bus]) continue;
      sent_sync(bus, now_ns);
      any = true;
    }
    if (any) {
      ++syncs_;
      syncing_ = true;
      master_heartbeat(now_ns);
    }
  }
  if (ft_ && !ft_->calibration_error().empty()) {
    bringup_error_ = ft_->calibration_error();
    return BringupStatus::Failed;
  }
  for (const auto& b : bringups_)
    if (!b->done()) return BringupStatus::Running;
  if (ft_ && !ft_->calibrated()) return BringupStatus::Running;
  if (ft_ && ft_->samples() == 0) {  // the first sample, so the HAL's first state has a wrench
    if (!ft_first_requested_) {
      send(config_.ft->bus, ft_->request_frame());
      ft_first_requested_ = true;
    }
    return BringupStatus::Running;
  }
  operational_ = true;
  for (size_t i = 0; i < drives_.size(); ++i) last_heartbeat_ns_[i] = now_ns;  // fresh deadline
  for (auto& b : bus_sync_) b.read_seq = b.sent > 0 ? b.sent - 1 : 0;          // no read judged the last SYNC yet
  last_write_ns_ = -1;
  return BringupStatus::Done;
}

namespace {
// CiA 301 §7.2.7.1 codes a drive sends about the communication while it keeps running: a
// warning for the master's log, not a drive fault (0x8130, heartbeat/life guard, is one: the
// drive reacts to it with 0x6007). Not 0x8210 (RPDO not processed: too short) nor 0x8250
// (RPDO timeout): with either the drive no longer takes 0x6071 and keeps applying the last
// torque, so they latch a fault (docs/canopen.md §9 step 8; CANopenNode reports both as errors).
bool communication_warning(uint16_t code) {
  switch (code) {
    case 0x8100:
    case 0x8110:
    case 0x8120:
    case 0x8140:
    case 0x8220:
    case 0x8240: return true;
    default: return false;
  }
}
}  // namespace

void CanMaster::bus_fault(size_t bus, const std::string& why) {
  for (size_t i = 0; i < drives_.size(); ++i)
    if (config_.drives[i].bus == static_cast<int>(bus))
      drives_[i]->latch_fault(0x8140, "node " + std::to_string(drives_[i]->node()) + " (" + drives_[i]->name() +
                                          "): bus " + config_.buses[bus].name + ": " + why);
  if (ft_ && config_.ft->bus == static_cast<int>(bus)) ft_->latch_fault("bus " + config_.buses[bus].name + ": " + why);
}

void CanMaster::on_answer(size_t di, const can_frame& f, size_t bus) {
  // A drive answers every SYNC it received once, in order (CAN delivers every frame or none
  // to all), so its answers are numbered in order: the first after `answered` answers the
  // next SYNC that went out — never one the bus order has not reached (the echo of SYNC s
  // precedes its answers). A burst after a late drive thus gets its SYNCs one by one, each
  // sample its own SYNC's time. A drive that really missed a SYNC shows as a steady lag; read()
  // resynchronises it (counted missing).
  const BusSync& b = bus_sync_[bus];
  const uint64_t s = answering(bus);
  Cia402Drive& d = *drives_[di];
  DriveLink& link = stats_.links[di];
  const uint64_t before = answered_[di];
  if (before >= s) {  // more answers than SYNCs on the bus: position only
    if (!d.on_tpdo(f, d.sample_sync_ns())) ++stats_.bad_frames[bus];
    return;
  }
  uint64_t target = before == 0 ? s : before + 1;
  while (target < s && b.sent - target < kSyncRing && !b.went_out[target % kSyncRing]) ++target;
  const bool counting = operational_ && before != 0;
  if (b.sent - target >= kSyncRing - 1) {  // hopelessly behind: take the bus's SYNC
    if (counting) link.missing += s - target;
    target = s;
  }
  if (!d.on_tpdo(f, sync_time(bus, target))) {
    ++stats_.bad_frames[bus];
    return;
  }
  if (counting && target <= b.read_seq) ++link.late;  // its cycle has read: used a cycle late
  answered_[di] = target;
  ++answers_[di];
}

void CanMaster::dispatch(size_t bus, const ReceivedFrame& rf, int64_t now_ns, bool bringing_up) {
  const can_frame& f = rf.frame;
  if (f.can_id & CAN_ERR_FLAG) {
    if (f.can_id & CAN_ERR_BUSOFF) {
      bus_sync_[bus].bus_off = true;
      bus_fault(bus, "bus-off (error frame " + to_string(f) + "): the controller stopped sending");
    } else if (f.can_id & CAN_ERR_RESTARTED) {
      // The controller restarted after bus-off: the echo of the frame in flight was flushed
      // (drivers/net/can/dev can_restart()), so take every SYNC sent so far as echoed — the
      // echo count would otherwise stay one behind for good.
      BusSync& b = bus_sync_[bus];
      b.bus_off = false;
      if (b.echoes) b.echoed = b.sent;
    } else if (f.can_id & CAN_ERR_CRTL) {
      // data[1] (linux/can/error.h): an RX or TX overflow lost frames — the bus's samples or
      // commands are no longer what was sent: a fault. Warning / passive: counted.
      const uint8_t d1 = f.data[1];
      if (d1 & (CAN_ERR_CRTL_RX_OVERFLOW | CAN_ERR_CRTL_TX_OVERFLOW)) {
        bus_fault(bus, std::string("controller ") + ((d1 & CAN_ERR_CRTL_RX_OVERFLOW) ? "RX" : "TX") +
                           " buffer overflow (error frame " + to_string(f) + "): frames were lost");
      } else if (d1 != 0) {
        ++stats_.controller_warnings[bus];
        const char* what = (d1 & (CAN_ERR_CRTL_RX_PASSIVE | CAN_ERR_CRTL_TX_PASSIVE)) ? "error passive"
                           : (d1 & CAN_ERR_CRTL_ACTIVE)                               ? "back to error active"
                                                                                      : "error warning";
        stats_.last_warning =
            "bus " + config_.buses[bus].name + ": controller " + what + " (error frame " + to_string(f) + ")";
      }
    }
    return;
  }
  const auto id = standard_id(f);
  if (!id) return;
  if (rf.own) {
    if (*id == cob::kSync) on_sync_echo(bus);
    return;
  }
  if (ft_ && config_.ft->bus == static_cast<int>(bus) && (*id >> 4) == config_.ft->sensor.base_id) {
    ft_->on_frame(f);
    return;
  }
  const CobInfo info = classify_cob_id(*id);
  if (info.node == 0) return;
  const int di = node_to_drive_[bus][info.node];
  if (di < 0) return;
  Cia402Drive& d = *drives_[di];
  if ((bringing_up || recovering_[di]) && !bringups_[di]->done()) {
    Bringup& b = *bringups_[di];
    // The drive's sample follows the bring-up's TPDO1s too, so the first state the HAL
    // publishes is the arm's (a lockstep HAL publishes it before any further SYNC).
    if (info.service == CobService::Tpdo && info.pdo_number == 1) on_answer(di, f, bus);
    send_all(bus, b.on_frame(f, now_ns));
    if (info.service == CobService::Heartbeat) last_heartbeat_ns_[di] = now_ns;
    if (b.done()) d.set_bus_state(b.last_controlword(), b.statusword());
    return;
  }
  switch (info.service) {
    case CobService::Tpdo:
      if (info.pdo_number == 1) on_answer(di, f, bus);
      break;
    case CobService::Emcy: {
      const auto e = decode_emcy(f);
      if (!e) {
        ++stats_.bad_frames[bus];
      } else if (communication_warning(e->error_code)) {
        ++stats_.emcy_warnings;
        char buf[160];
        std::snprintf(buf, sizeof buf, "node %d (%s): EMCY 0x%04X %s (a warning: the drive runs on)", info.node,
                      d.name().c_str(), e->error_code, emcy_code_text(e->error_code));
        stats_.last_warning = buf;
      } else {
        d.on_emcy(*e);
      }
      break;
    }
    case CobService::SdoResponse:
      if (auto c = sdo_[bus]->on_frame(f); c && c->ok() && c->request.index == 0x603F)
        d.set_error_code(static_cast<uint16_t>(c->result.value));
      break;
    case CobService::Heartbeat: {
      last_heartbeat_ns_[di] = now_ns;
      const auto hb = decode_heartbeat(f);
      if (!hb) {
        ++stats_.bad_frames[bus];
      } else if (operational_ && hb->state != NmtState::Operational) {
        if (hb->boot_up()) rebooted_[di] = true;
        char buf[200];
        std::snprintf(buf, sizeof buf, "node %d (%s): %s (heartbeat %s, NMT state %s)%s", info.node, d.name().c_str(),
                      hb->boot_up() ? "rebooted" : "left NMT operational", to_string(f).c_str(), to_string(hb->state),
                      hb->boot_up() ? "; RESET runs its bring-up again" : "");
        d.latch_fault(0x8130, buf);
      }
      break;
    }
    default: break;
  }
}

void CanMaster::drain(int64_t now_ns, bool bringing_up) {
  for (size_t b = 0; b < ports_.size(); ++b) {
    if (bus_sync_[b].failed) continue;
    ReceivedFrame rf;
    for (;;) {
      const ReceiveStatus st = ports_[b]->receive(rf);
      if (st.has_frame()) {
        dispatch(b, rf, now_ns, bringing_up);
        continue;
      }
      if (st.result == ReceiveResult::error) {
        bus_sync_[b].failed = true;
        bus_fault(b, "port error: " + st.message() + " (bus gone? the hub or interface must be back before RESET)");
      }
      break;
    }
  }
}

bool CanMaster::waiting_for_tpdos() const {
  if (!syncing_) return false;
  for (size_t i = 0; i < drives_.size(); ++i) {
    const BusSync& b = bus_sync_[config_.drives[i].bus];
    if (b.failed || b.bus_off || recovering_[i] || drives_[i]->fault_latched()) continue;
    if (!fresh(i)) return true;
  }
  return ft_ && ft_requested_ && !ft_->sample_this_cycle() && !ft_->fault_latched();
}

void CanMaster::wait_lockstep(int64_t now_ns) {
  const int64_t deadline = monotonic_now().count() + config_.lockstep_guard_ns;
  std::array<pollfd, 8> fds{};
  const size_t n = std::min(ports_.size(), fds.size());
  for (size_t b = 0; b < n; ++b) fds[b] = {ports_[b]->fd(), POLLIN, 0};
  while (waiting_for_tpdos()) {
    const int64_t left = deadline - monotonic_now().count();
    if (left <= 0) {
      std::string who;
      for (size_t i = 0; i < drives_.size(); ++i)
        if (!fresh(i))
          who += (who.empty() ? "" : ", ") + std::string("node ") + std::to_string(drives_[i]->node()) + " (" +
                 drives_[i]->name() + ") on bus " + config_.buses[config_.drives[i].bus].name + ": no TPDO1";
      if (ft_ && ft_requested_ && !ft_->sample_this_cycle())
        who += (who.empty() ? "" : ", ") + std::string("F/T sensor on bus ") + config_.buses[config_.ft->bus].name +
               ": no sample";
      throw CanLockstepTimeout("CAN lockstep: SYNC " + std::to_string(syncs_) + " not answered within " +
                               std::to_string(config_.lockstep_guard_ns / 1'000'000) + " ms of wall time: " + who +
                               " (is the emulator running in lockstep, on these buses?)");
    }
    for (size_t b = 0; b < n; ++b) fds[b].revents = 0;
    wait_readable(fds.data(), n, std::chrono::nanoseconds(std::min<int64_t>(left, 100'000'000)));
    drain(now_ns, false);
  }
}

void CanMaster::read(int64_t now_ns) {
  drain(now_ns, false);
  if (config_.lockstep) {
    wait_lockstep(now_ns);
  } else if (config_.rx_wait_ns > 0 && waiting_for_tpdos()) {
    const int64_t deadline = monotonic_now().count() + config_.rx_wait_ns;
    std::array<pollfd, 8> fds{};
    const size_t n = std::min(ports_.size(), fds.size());
    for (size_t b = 0; b < n; ++b) fds[b] = {ports_[b]->fd(), POLLIN, 0};
    while (waiting_for_tpdos()) {
      const int64_t left = deadline - monotonic_now().count();
      if (left <= 0) break;
      wait_readable(fds.data(), n, std::chrono::nanoseconds(left));  // to the ns, not whole ms
      drain(now_ns, false);
    }
  }
  if (!operational_) return;
  for (auto& c : sdo_) c->check_timeouts(now_ns);  // a lost 0x603F read leaves the code at 0
  for (size_t i = 0; i < drives_.size(); ++i) {
    Cia402Drive& d = *drives_[i];
    const size_t bus = config_.drives[i].bus;
    DriveLink& link = stats_.links[i];
    if (d.take_fault_entered() && !sdo_[bus]->pending(d.node()))
      sdo_[bus]->start(SdoRequest::upload(d.node(), 0x603F, 0, 2), now_ns, "error code");
    if (recovering_[i]) continue;
    const BusSync& b = bus_sync_[bus];
    // A steady lag — the same number of SYNCs owed for 5 reads while one answer a cycle comes
    // in — is a SYNC the drive never got: those are missing; its answers are the current ones.
    if (!config_.lockstep && syncing_) {
      const uint64_t lag = b.sent - answered_[i];
      steady_lag_[i] = (lag > 0 && lag == lag_[i] && answers_[i] == 1) ? steady_lag_[i] + 1 : 0;
      lag_[i] = lag;
      if (steady_lag_[i] >= 5 && lag < kSyncRing) {
        link.missing += lag;
        answered_[i] = b.sent;
        // Answers keep coming while the echo count lags: a SYNC echo was lost (a restart
        // flushes the frame in flight), so count the echoes up to the SYNCs sent, or every
        // answer would go on being taken for the SYNC before.
        if (bus_sync_[bus].echoes && bus_sync_[bus].echoed < b.sent) bus_sync_[bus].echoed = b.sent;
        d.reattribute(sync_time(bus, b.sent));
        steady_lag_[i] = 0;
        lag_[i] = 0;
      }
    }
    answers_[i] = 0;
    if (syncing_) {
      if (fresh(i)) {
        ++link.on_time;
        link.streak = 0;
      } else {
        link.longest_streak = std::max(link.longest_streak, ++link.streak);
      }
      link.age_ns = d.has_sample() ? now_ns - d.sample_sync_ns() : 0;
      if (stats_.cycles > 1) link.max_age_ns = std::max(link.max_age_ns, link.age_ns);  // not the bring-up's gap
      d.set_sample_age(link.age_ns);
      // Silence: how long the drive has owed an answer (since the first SYNC it did not
      // answer) — not the sample's age, which also grows when the master itself is late.
      if (!config_.lockstep && answered_[i] < b.sent && b.sent - answered_[i] < kSyncRing) {
        const int64_t owed_ns = now_ns - sync_time(bus, answered_[i] + 1);
        if (owed_ns > config_.tpdo_timeout_ns) {
          char buf[400];
          std::snprintf(buf, sizeof buf,
                        "node %d (%s) on bus %s: no TPDO1 for %.1f ms (limit %.1f ms, %llu SYNCs unanswered)%s",
                        d.node(), d.name().c_str(), config_.buses[bus].name.c_str(), owed_ns * 1e-6,
                        config_.tpdo_timeout_ns * 1e-6, static_cast<unsigned long long>(b.sent - answered_[i]),
                        config_.emulated ? "; the emulated arm missed its deadline: the PC is loaded (torquelab "
                                           "doctor --can measures the margin), not a drive"
                                         : "");
          d.latch_fault(0x8100, buf);
        }
      }
    }
    const int64_t silent_ns = now_ns - last_heartbeat_ns_[i];
    if (silent_ns > int64_t{config_.heartbeat_timeout_ms} * 1'000'000) {
      char buf[200];
      std::snprintf(buf, sizeof buf, "node %d (%s): heartbeat lost: silent for %lld ms (consumer timeout %u ms)",
                    d.node(), d.name().c_str(), static_cast<long long>(silent_ns / 1'000'000),
                    config_.heartbeat_timeout_ms);
      d.latch_fault(0x8130, buf);
    }
  }
  for (auto& b : bus_sync_) b.read_seq = b.sent;
  if (ft_ && ft_requested_ && !ft_->sample_this_cycle()) ++stats_.ft_missing;
  ft_requested_ = false;
}

void CanMaster::replace_port(size_t bus, std::unique_ptr<CanPort> port) {
  if (!port) throw std::invalid_argument("CAN master: replace_port without a port");
  port->set_recv_own(true);
  port->set_error_mask(CAN_ERR_BUSOFF | CAN_ERR_RESTARTED | CAN_ERR_CRTL);
  ports_[bus] = std::move(port);
  sdo_[bus] = std::make_unique<SdoClient>(*ports_[bus], config_.sdo_timeout_ns);
  BusSync& b = bus_sync_[bus];
  b.failed = false;
  b.bus_off = false;
  b.echoes = false;
  b.echoed = b.sent;
  for (size_t i = 0; i < drives_.size(); ++i)
    if (config_.drives[i].bus == static_cast<int>(bus)) rebooted_[i] = true;
}

void CanMaster::reset(int64_t now_ns) {
  for (size_t i = 0; i < drives_.size(); ++i) {
    Cia402Drive& d = *drives_[i];
    const size_t bus = config_.drives[i].bus;
    if (bus_sync_[bus].failed) continue;  // the latch stays: the bus is gone
    d.reset_fault();
    last_heartbeat_ns_[i] = now_ns;
    stats_.links[i].streak = 0;
    answered_[i] = std::max(answered_[i], bus_sync_[bus].sent);  // owes nothing sent before the RESET
    steady_lag_[i] = 0;
    if (!rebooted_[i] || recovering_[i]) continue;
    // It lost its configuration with the reboot: the whole bring-up again, in the cycles.
    rebooted_[i] = false;
    BringupConfig bc = bringups_[i]->config();
    bringups_[i] = std::make_unique<Bringup>(bc);
    recovering_[i] = true;
    d.set_recovering(true);
    send_all(bus, bringups_[i]->start(now_ns));
  }
  if (ft_) ft_->reset_fault();
}

bool CanMaster::any_recovering() const {
  for (bool r : recovering_)
    if (r) return true;
  return false;
}

void CanMaster::abandon_recoveries(const std::string& why) {
  for (size_t i = 0; i < drives_.size(); ++i) {
    if (!recovering_[i]) continue;
    recovering_[i] = false;
    drives_[i]->set_recovering(false);
    drives_[i]->latch_fault(0x8130, "node " + std::to_string(drives_[i]->node()) + " (" + drives_[i]->name() +
                                        "): " + why + " (step: " + bringups_[i]->step_name() + ")");
  }
}

void CanMaster::step_recoveries(int64_t now_ns) {
  for (size_t i = 0; i < drives_.size(); ++i) {
    if (!recovering_[i]) continue;
    Bringup& b = *bringups_[i];
    const size_t bus = config_.drives[i].bus;
    if (!b.done() && !b.failed()) send_all(bus, b.on_cycle(now_ns));
    if (b.failed()) {
      recovering_[i] = false;
      drives_[i]->set_recovering(false);
      drives_[i]->latch_fault(0x8130, "node " + std::to_string(drives_[i]->node()) + " (" + drives_[i]->name() +
                                          "): bring-up after reboot failed: " + b.error());
    } else if (b.done()) {
      recovering_[i] = false;
      drives_[i]->set_recovering(false);
      drives_[i]->set_bus_state(b.last_controlword(), b.statusword());
      drives_[i]->disable();  // the HAL decides when it is enabled again
      answered_[i] = std::max(answered_[i], bus_sync_[bus].sent);
      last_heartbeat_ns_[i] = now_ns;
    }
  }
}

void CanMaster::write(int64_t now_ns) {
  cycle_mono_ns_ = monotonic_now().count();
  if (!config_.lockstep) {
    if (last_write_ns_ >= 0) stats_.sync_intervals.add(now_ns - last_write_ns_);
    last_write_ns_ = now_ns;
  }
  step_recoveries(now_ns);
  for (size_t i = 0; i < drives_.size(); ++i)
    if (!recovering_[i]) send(config_.drives[i].bus, drives_[i]->rpdo_frame());
  for (size_t b = 0; b < ports_.size(); ++b)
    if (!bus_sync_[b].failed) sent_sync(b, now_ns);
  if (ft_) {
    send(config_.ft->bus, ft_->request_frame());
    ft_requested_ = true;
  }
  syncing_ = true;
  ++syncs_;
  ++stats_.cycles;
  master_heartbeat(now_ns);
}

}  // namespace torquelab::can::master
