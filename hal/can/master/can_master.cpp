#include "hal/can/master/can_master.h"

#include <poll.h>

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
    drives_.push_back(std::make_unique<Cia402Drive>(e.drive));
    node_to_drive_[e.bus][e.drive.node] = static_cast<int16_t>(i);
    BringupConfig bc;
    bc.node = e.drive.node;
    bc.master_node = config_.master_node;
    bc.cycle_ns = config_.cycle_ns;
    bc.heartbeat_producer_ms = config_.drive_heartbeat_ms;
    bc.master_heartbeat_timeout_ms = config_.drive_watch_master_ms;
    bc.boot_timeout_ns = config_.boot_timeout_ns;
    bc.sdo_timeout_ns = config_.sdo_timeout_ns;
    bc.state_timeout_ns = config_.state_timeout_ns;
    bc.rated_torque_mNm = static_cast<uint32_t>(e.drive.rated_torque_mNm);
    bc.inc_per_rev = e.drive.inc_per_rev;
    bc.gear_ratio = e.drive.gear_ratio;
    bringups_.push_back(std::make_unique<Bringup>(bc));
  }
  if (config_.ft) ft_ = std::make_unique<AtiFtSensor>(config_.ft->sensor);
  for (auto& p : ports_) sdo_.push_back(std::make_unique<SdoClient>(*p, config_.sdo_timeout_ns));
  last_heartbeat_ns_.assign(drives_.size(), 0);
  stats_.missing_tpdo.assign(drives_.size(), 0);
  stats_.tx_dropped.assign(ports_.size(), 0);
  stats_.bad_frames.assign(ports_.size(), 0);
}

void CanMaster::send(size_t bus, const can_frame& f) {
  if (!ports_[bus]->send(f).ok()) ++stats_.tx_dropped[bus];
}
void CanMaster::send_all(size_t bus, const std::vector<can_frame>& frames) {
  for (const can_frame& f : frames) send(bus, f);
}

void CanMaster::start_bringup(int64_t now_ns) {
  bringup_error_.clear();
  for (size_t i = 0; i < bringups_.size(); ++i) send_all(config_.drives[i].bus, bringups_[i]->start(now_ns));
  if (ft_) send_all(config_.ft->bus, ft_->calibration_requests());  // counts, units, matrix (can.md §10)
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
    if (bringups_[i]->done() && syncing_ && drives_[i]->cycles_since_tpdo() > 0) return false;
  }
  return true;
}

CanMaster::BringupStatus CanMaster::step_bringup(int64_t now_ns, bool cycle_due) {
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
      send(bus, sync_frame());
      any = true;
    }
    if (any) {
      ++syncs_;
      syncing_ = true;
      for (size_t i = 0; i < drives_.size(); ++i)
        if (bringups_[i]->done()) drives_[i]->cycle_sent();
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
  return BringupStatus::Done;
}

void CanMaster::dispatch(size_t bus, const can_frame& f, int64_t now_ns, bool bringing_up) {
  const auto id = standard_id(f);
  if (!id) return;
  if (ft_ && config_.ft->bus == static_cast<int>(bus) && (*id >> 4) == config_.ft->sensor.base_id) {
    ft_->on_frame(f);
    return;
  }
  const CobInfo info = classify_cob_id(*id);
  if (info.node == 0) return;
  const int di = node_to_drive_[bus][info.node];
  if (di < 0) return;
  Cia402Drive& d = *drives_[di];
  if (bringing_up && !bringups_[di]->done()) {
    Bringup& b = *bringups_[di];
    // The drive's sample follows the bring-up's TPDO1s too, so the first state the HAL
    // publishes is the arm's (a lockstep HAL publishes it before any further SYNC).
    if (info.service == CobService::Tpdo && info.pdo_number == 1) d.on_tpdo(f);
    send_all(bus, b.on_frame(f, now_ns));
    if (info.service == CobService::Heartbeat) last_heartbeat_ns_[di] = now_ns;
    if (b.done()) d.set_bus_state(b.last_controlword(), b.statusword());
    return;
  }
  switch (info.service) {
    case CobService::Tpdo:
      if (info.pdo_number == 1 && !d.on_tpdo(f)) ++stats_.bad_frames[bus];
      break;
    case CobService::Emcy: {
      const auto e = decode_emcy(f);
      if (e) d.on_emcy(*e);
      else ++stats_.bad_frames[bus];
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
        char buf[160];
        std::snprintf(buf, sizeof buf, "node %d: %s (heartbeat %s, NMT state %s)", info.node,
                      hb->boot_up() ? "rebooted" : "left NMT operational", to_string(f).c_str(),
                      to_string(hb->state));
        d.latch_fault(0x8130, buf);
      }
      break;
    }
    default: break;
  }
}

void CanMaster::drain(int64_t now_ns, bool bringing_up) {
  for (size_t b = 0; b < ports_.size(); ++b) {
    ReceivedFrame rf;
    while (ports_[b]->receive(rf).has_frame()) dispatch(b, rf.frame, now_ns, bringing_up);
  }
}

bool CanMaster::waiting_for_tpdos() const {
  if (!syncing_) return false;
  for (const auto& d : drives_)
    if (d->cycles_since_tpdo() > 0) return true;
  return ft_ && ft_requested_ && !ft_->sample_this_cycle();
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
        if (drives_[i]->cycles_since_tpdo() > 0)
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
    ::poll(fds.data(), n, static_cast<int>(std::min<int64_t>((left + 999'999) / 1'000'000, 100)));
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
      ::poll(fds.data(), n, static_cast<int>((left + 999'999) / 1'000'000));
      drain(now_ns, false);
    }
  }
  if (!operational_) return;
  for (auto& c : sdo_) c->check_timeouts(now_ns);  // a lost 0x603F read leaves the code at 0
  for (size_t i = 0; i < drives_.size(); ++i) {
    Cia402Drive& d = *drives_[i];
    if (d.take_fault_entered() && !sdo_[config_.drives[i].bus]->pending(d.node()))
      sdo_[config_.drives[i].bus]->start(SdoRequest::upload(d.node(), 0x603F, 0, 2), now_ns, "error code");
    if (syncing_ && d.cycles_since_tpdo() > 0) {
      ++stats_.missing_tpdo[i];
      if (d.cycles_since_tpdo() > config_.max_missing_tpdo_cycles) {
        char buf[120];
        std::snprintf(buf, sizeof buf, "node %d: no TPDO1 for %d cycles (limit %d)", d.node(),
                      d.cycles_since_tpdo(), config_.max_missing_tpdo_cycles);
        d.latch_fault(0x8100, buf);
      }
    }
    const int64_t silent_ns = now_ns - last_heartbeat_ns_[i];
    if (silent_ns > int64_t{config_.heartbeat_timeout_ms} * 1'000'000) {
      char buf[160];
      std::snprintf(buf, sizeof buf, "node %d: heartbeat lost: silent for %lld ms (consumer timeout %u ms)",
                    d.node(), static_cast<long long>(silent_ns / 1'000'000), config_.heartbeat_timeout_ms);
      d.latch_fault(0x8130, buf);
    }
  }
  if (ft_ && ft_requested_ && !ft_->sample_this_cycle()) ++stats_.ft_missing;
  ft_requested_ = false;
}

void CanMaster::write(int64_t now_ns) {
  for (size_t i = 0; i < drives_.size(); ++i) send(config_.drives[i].bus, drives_[i]->rpdo_frame());
  for (size_t b = 0; b < ports_.size(); ++b) send(b, sync_frame());
  for (auto& d : drives_) d->cycle_sent();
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
