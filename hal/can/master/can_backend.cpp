#include "hal/can/master/can_backend.h"

#include <poll.h>

#include <algorithm>
#include <stdexcept>
#include <thread>

#include "hal/can/port/hub_port.h"
#include "hal/can/port/socketcan_port.h"

namespace torquelab::can::master {

std::unique_ptr<CanPort> open_can_port(const CanBackendConfig::Bus& bus) {
  if (bus.kind == "hub") return std::make_unique<HubPort>(bus.hub_name());
  if (bus.kind == "socketcan") return std::make_unique<SocketCanPort>(bus.name);
  throw std::invalid_argument("CAN bus '" + bus.name + "': kind '" + bus.kind + "' is not socketcan or hub");
}

CanBackend::CanBackend(const CanBackendConfig& config, PortFactory ports, Clock clock)
    : monotonic_clock_(!clock),
      clock_(clock ? std::move(clock) : Clock([] { return monotonic_now().count(); })),
      ports_(ports),
      buses_(config.buses),
      velocity_source_(config.velocity_estimate) {
  CanMasterConfig mc = to_master_config(config);
  const auto errors = check_master_config(mc);  // before opening anything
  if (!errors.empty()) {
    std::string m = errors.front();
    for (size_t i = 1; i < errors.size(); ++i) m += "; " + errors[i];
    throw std::invalid_argument(m);
  }
  std::vector<std::unique_ptr<CanPort>> opened;
  for (const auto& b : config.buses) opened.push_back(ports(b));
  master_ = std::make_unique<CanMaster>(std::move(mc), std::move(opened));
  for (size_t i = 0; i < master_->drive_count(); ++i) drives_.push_back(&master_->drive(i));
}

hal::LinkStats CanBackend::link_stats() const {
  hal::LinkStats l;
  const CanMasterStats& s = master_->stats();
  for (const DriveLink& d : s.links) {
    l.on_time += static_cast<int64_t>(d.on_time);
    l.late += static_cast<int64_t>(d.late);
    l.missing += static_cast<int64_t>(d.missing);
    l.longest_streak = std::max(l.longest_streak, d.longest_streak);
    l.max_age_us = std::max(l.max_age_us, static_cast<double>(d.max_age_ns) * 1e-3);
  }
  l.sync_p50_us = s.sync_intervals.percentile_us(0.5);
  l.sync_p99_us = s.sync_intervals.percentile_us(0.99);
  l.sync_max_us = s.sync_intervals.max_us();
  return l;
}

void CanBackend::reset() {
  reopen_error_.clear();
  sync_sent_ns_ = -1;  // the SYNCs of a re-run bring-up are its own: the next state takes its wake-up
  for (size_t b = 0; b < buses_.size(); ++b) {
    if (!master_->bus_failed(b)) continue;
    try {
      master_->replace_port(b, ports_(buses_[b]));
    } catch (const std::exception& e) {
      reopen_error_ = "bus " + buses_[b].name + " could not be reopened: " + e.what();
    }
  }
  master_->reset(now());
  const int64_t deadline = clock_() + 5'000'000'000;
  int64_t next = clock_();
  while (master_->any_recovering()) {
    if (clock_() > deadline) {
      master_->abandon_recoveries("bring-up after reboot did not finish within 5 s");
      return;
    }
    if (!lockstep()) {  // paced like the cycle
      next += master_->config().cycle_ns;
      while (clock_() < next) std::this_thread::sleep_for(std::chrono::microseconds(100));
    }
    master_->write(now());
    master_->read(now());
  }
}

void CanBackend::bring_up(std::chrono::milliseconds timeout) {
  const bool lockstep = this->lockstep();
  const int64_t t0 = clock_();
  const int64_t deadline = t0 + std::chrono::duration_cast<std::chrono::nanoseconds>(timeout).count();
  master_->start_bringup(now());
  std::vector<pollfd> fds;
  for (size_t b = 0; b < master_->config().buses.size(); ++b) fds.push_back({master_->port(b).fd(), POLLIN, 0});
  const int cycle_ms = static_cast<int>(std::max<int64_t>(1, master_->config().cycle_ns / 1'000'000));
  // Lockstep: a cycle despite an awaited frame only after this many silent polls (one cycle
  // period each): a node that does not answer; its timeouts then run out on bus time.
  constexpr int kSilentPollsBeforeCycle = 20;
  int silent_polls = 0;
  for (;;) {
    const int64_t wall = clock_();
    CanMaster::BringupStatus st;
    if (lockstep) {
      // Handle what arrived first; a cycle runs once nobody awaits a frame, so the number of
      // bring-up cycles does not depend on the host's timing.
      st = master_->step_bringup(now(), false);
      if (st == CanMaster::BringupStatus::Running &&
          (master_->bringup_quiet() || silent_polls >= kSilentPollsBeforeCycle)) {
        silent_polls = 0;
        st = master_->step_bringup(now(), true);
      }
    } else {
      st = master_->step_bringup(wall);
    }
    switch (st) {
      case CanMaster::BringupStatus::Done: return;
      case CanMaster::BringupStatus::Failed:
        throw std::runtime_error("CAN bring-up failed: " + master_->bringup_error());
      case CanMaster::BringupStatus::Running: break;
    }
    if (wall > deadline) {
      std::string where;
      for (size_t i = 0; i < master_->drive_count(); ++i)
        if (!master_->bringup(i).done())
          where += (where.empty() ? "" : ", ") + std::string("node ") + std::to_string(master_->drive(i).node()) +
                   " at " + master_->bringup(i).step_name();
      if (master_->ft() && !master_->ft()->calibrated())
        where += (where.empty() ? "" : ", ") + std::string(
                                                   "the F/T sensor: its calibration (counts per unit, units, "
                                                   "matrix rows; ATI opcodes 0x7, 0x8, 0x2) was not read");
      throw std::runtime_error("CAN bring-up did not finish within " + std::to_string(timeout.count()) +
                               " ms: " + where);
    }
    for (auto& p : fds) p.revents = 0;
    const int ready = ::poll(fds.data(), fds.size(), lockstep && master_->bringup_quiet() ? 0 : cycle_ms);
    silent_polls = ready == 0 ? silent_polls + 1 : 0;
  }
}

}  // namespace torquelab::can::master
