#include "sim/can/arm/arm_emulator.h"

#include <poll.h>
#include <time.h>

#include <cerrno>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <numbers>
#include <stdexcept>

#include "hal/can/port/hub_port.h"

namespace torquelab::can::emulator::arm {

namespace {

std::string joint_what(const master::CanBackendConfig::Joint& j) { return "arm emulator: joint " + j.name + ": "; }

}  // namespace

DriveConfig drive_config(const master::CanBackendConfig::Joint& j) {
  DriveConfig c;
  if (j.node < 1 || j.node > 127)
    throw std::invalid_argument(joint_what(j) + "node " + std::to_string(j.node) + " not in 1..127");
  c.node = j.node;
  const double inc = j.encoder_counts_per_rev;
  if (!(inc >= 1 && inc <= 4294967295.0) || inc != std::floor(inc))
    throw std::invalid_argument(joint_what(j) + "encoder_counts_per_rev " + std::to_string(inc) +
                                " is not a whole number in 1..2^32-1 (0x608F:1)");
  c.encoder_increments = static_cast<uint32_t>(inc);
  const double rated = j.rated_torque_mNm;
  if (!(rated >= 1 && rated <= 4294967295.0) || rated != std::floor(rated))
    throw std::invalid_argument(joint_what(j) + "rated_torque_mNm " + std::to_string(rated) +
                                " is not a whole number of mNm (0x6076)");
  c.rated_torque_mNm = static_cast<uint32_t>(rated);
  c.max_torque_permille = j.max_torque_permille;
  // The emulated drive's identity: emulate.identity (a drive other than the one expected, to test
  // the master's check), else the expected identity, else DriveConfig's defaults.
  const auto& id = j.emulate.identity ? j.emulate.identity : j.identity;
  if (id) {
    if (id->vendor) c.vendor_id = *id->vendor;
    if (id->product) c.product_code = *id->product;
    if (id->revision) c.revision = *id->revision;
    if (id->serial) c.serial = *id->serial;
  }
  DriveProfile& pr = c.profile;
  pr.u32_replies = j.emulate.u32_replies;
  pr.tpdo2_valid = j.emulate.tpdo2_valid;
  pr.optional_absent = j.emulate.optional_objects_absent;
  pr.feed_num = j.emulate.feed_num;
  pr.feed_den = j.emulate.feed_den;
  pr.fault_reset_hold_ns = j.emulate.fault_reset_hold_ms * 1'000'000;
  pr.brake_engage_ns = j.emulate.brake_engage_ms * 1'000'000;
  // 0x6091 = a / b: the smallest denominator that gives the ratio back (the master compares
  // the drive's a/b with gear_ratio).
  const double n = j.gear_ratio;
  if (!(n > 0) || !std::isfinite(n)) throw std::invalid_argument(joint_what(j) + "gear_ratio must be > 0");
  for (uint32_t b = 1; b <= 10000; ++b) {
    const double a = std::round(n * b);
    if (a < 1 || a > 4294967295.0) continue;
    if (std::abs(a / b - n) <= 1e-12 * n) {
      c.gear_motor_revs = static_cast<uint32_t>(a);
      c.gear_shaft_revs = b;
      return c;
    }
  }
  throw std::invalid_argument(joint_what(j) + "gear_ratio " + std::to_string(n) +
                              " is not a fraction a/b with b <= 10000 (0x6091)");
}

PlantJoints::JointUnits joint_units(const master::CanBackendConfig::Joint& j) {
  PlantJoints::JointUnits u;
  u.efficiency = j.efficiency;
  u.offset_rad =
      static_cast<double>(j.position_offset_inc) * 2.0 * std::numbers::pi / (j.encoder_counts_per_rev * j.gear_ratio);
  return u;
}

ArmEmulator::ArmEmulator(const RobotDescription& robot, const master::CanBackendConfig& can, sim::PlantOptions options,
                         bool lockstep, PortOpener open_port)
    : lockstep_(lockstep) {
  const int n = robot.config.num_joints();
  if (static_cast<int>(can.joints.size()) != n)
    throw std::invalid_argument("arm emulator: can.yaml has " + std::to_string(can.joints.size()) +
                                " joints, the robot " + std::to_string(n));
  for (int i = 0; i < n; ++i)
    if (can.joints[i].name != robot.config.joints[i].name)
      throw std::invalid_argument("arm emulator: can.yaml joints[" + std::to_string(i) + "] is " + can.joints[i].name +
                                  ", the robot's joint " + std::to_string(i) + " is " + robot.config.joints[i].name);
  if (!(can.cycle_hz > 0)) throw std::invalid_argument("arm emulator: cycle_hz must be > 0");
  auto bus_index = [&](const std::string& name, const std::string& who) {
    for (size_t b = 0; b < can.buses.size(); ++b)
      if (can.buses[b].name == name) return static_cast<int>(b);
    throw std::invalid_argument("arm emulator: " + who + " is on bus " + name + ", which buses[] does not name");
  };
  std::vector<int> joint_bus;
  std::vector<PlantJoints::JointUnits> units;
  std::vector<DriveConfig> configs;
  for (const auto& j : can.joints) {
    joint_bus.push_back(bus_index(j.bus, "joint " + j.name));
    units.push_back(joint_units(j));
    configs.push_back(drive_config(j));
  }
  int ft_bus = -1;
  if (can.ft) {
    ft_bus = bus_index(can.ft->bus, "ft_sensor");
    if (!robot.config.has_ft_sensor())
      throw std::invalid_argument("arm emulator: can.yaml has an ft_sensor, the robot has no sensor_frame");
  }

  options.dt = 1.0 / can.cycle_hz;
  // The drives round the command to their torque step, apply it at the next SYNC and count the
  // encoder, and the F/T board counts its gauges: the plant adds only what is physical (friction,
  // ripple, the sensor's noise and drift), so sim and CAN differ by the bus alone.
  options.encoder_quantisation = false;
  options.drive_command = false;
  period_ns_ = std::llround(1e9 / can.cycle_hz);
  ft_bus_ = ft_bus;
  joints_ = std::make_unique<PlantJoints>(robot, options, std::move(units));

  for (const auto& b : can.buses) {
    bus_names_.push_back(b.name);
    ports_.push_back(open_port ? open_port(b.name) : std::make_unique<HubPort>(b.name));
    emus_.push_back(std::make_unique<BusEmulator>(*ports_.back()));
    emus_.back()->set_frame_stamps(!lockstep_);  // real time: a SYNC at the time it was sent
  }
  for (int i = 0; i < n; ++i) {
    BusEmulator& emu = *emus_[joint_bus[i]];
    drives_.push_back(std::make_unique<DriveNode>(configs[i], joints_->joint(i), emu.sink()));
    DriveNode* d = drives_.back().get();
    d->set_lockstep(lockstep_);
    d->set_real_time_motion(!lockstep_);  // the arm moves for the time that passed between SYNCs
    joints_->set_enabled_source(i, [d] { return d->drive_state() == canopen::DriveState::OperationEnabled; });
    joints_->set_brake_engage_steps(
        i, static_cast<int>((configs[i].profile.brake_engage_ns + period_ns_ - 1) / period_ns_));
    emu.attach(*d);
  }
  if (ft_bus >= 0) {
    // The board's own calibration (AtiConfig defaults: 1/32 N and 1/1000 N·m per gauge count,
    // 1 000 000 counts per unit); the master reads it at bring-up (counts, units, matrix).
    AtiConfig c;
    c.base = can.ft->base_id;
    ati_ = std::make_unique<AtiNode>(c, emus_[ft_bus]->sink());
    ati_->set_wrench_source([this] {
      ++ft_samples_;
      const sim::WrenchReading w = joints_->plant().ft();
      return Wrench{w.force[0], w.force[1], w.force[2], w.torque[0], w.torque[1], w.torque[2]};
    });
    ati_->set_defer_answers(lockstep_);
    emus_[ft_bus]->attach(*ati_);
  }
}

ArmEmulator::~ArmEmulator() = default;

void ArmEmulator::power_on(int64_t now_ns) {
  for (auto& e : emus_) e->power_on(lockstep_ ? 0 : now_ns);
}

void ArmEmulator::complete_rounds() {
  uint64_t all = UINT64_MAX;  // SYNC rounds every bus has seen
  for (const auto& e : emus_) all = std::min(all, e->stats().syncs);
  while (rounds_ < all) {
    joints_->step_round();
    ++rounds_;
    const int64_t bus_now = static_cast<int64_t>(rounds_) * period_ns_;
    for (auto& e : emus_) e->tick(bus_now);  // heartbeats, deadlines: before the answers
    for (auto& d : drives_) d->answer_sync();
    // The F/T request follows the SYNC on its bus: answer it once that SYNC's round stepped.
    if (ati_ && ati_->request_pending() && emus_[ft_bus_]->stats().syncs <= rounds_) ati_->answer_request();
  }
  if (ati_ && ati_->request_pending() && emus_[ft_bus_]->stats().syncs <= rounds_) ati_->answer_request();
}

int ArmEmulator::pump(int64_t now_ns) {
  if (!lockstep_) return pump_in_time_order(now_ns);
  now_ns = static_cast<int64_t>(rounds_) * period_ns_;
  int total = 0;
  for (auto& e : emus_) {
    const int r = e->pump(now_ns);
    if (r < 0) {
      last_error_ = e->last_error();
      return -1;
    }
    total += r;
  }
  if (lockstep_) complete_rounds();
  return total;
}

int ArmEmulator::pump_in_time_order(int64_t now_ns) {
  // Real time: every bus's frames in the order they were sent (their stamps), so a late turn
  // that holds two SYNC rounds steps the plant once per round — bus by bus, the second bus's
  // first SYNC would find the round stepped twice already and sample the wrong state.
  batch_.clear();
  origin_.clear();
  for (size_t b = 0; b < emus_.size(); ++b) {
    const size_t before = batch_.size();
    if (emus_[b]->take(batch_) < 0) {
      last_error_ = emus_[b]->last_error();
      return -1;
    }
    origin_.insert(origin_.end(), batch_.size() - before, b);
  }
  order_.resize(batch_.size());
  for (size_t k = 0; k < order_.size(); ++k) order_[k] = k;
  std::stable_sort(order_.begin(), order_.end(),
                   [&](size_t a, size_t b) { return batch_[a].monotonic_stamp < batch_[b].monotonic_stamp; });
  for (size_t k : order_) emus_[origin_[k]]->feed(batch_[k]);
  for (auto& e : emus_) e->tick(now_ns);
  free_run(now_ns);
  return static_cast<int>(batch_.size());
}

// A real arm moves through time whether or not the master sends SYNCs: under the last target
// while a drive keeps it, then under its quick-stop reaction (no torque) until its brake holds.
// The plant steps on SYNCs (each drive's advance); with none for two periods it is moved here,
// one period per step (the brakes' closing delays count steps), and the next SYNC round steps
// the rest of its interval (PlantJoints::free_step), so the plant's time stays the SYNCs'. Once every brake holds nothing can move, and it stops.
void ArmEmulator::free_run(int64_t now_ns) {
  uint64_t syncs = 0;
  for (const auto& e : emus_) syncs += e->stats().syncs;
  if (syncs != syncs_seen_) {
    syncs_seen_ = syncs;
    moved_to_ns_ = now_ns;  // the drives' advance() moved it to this SYNC
    return;
  }
  if (!free_running() || now_ns - moved_to_ns_ < 2 * period_ns_) return;
  const int64_t steps = std::min<int64_t>((now_ns - moved_to_ns_) / period_ns_, 100);
  for (int64_t k = 0; k < steps && free_running(); ++k) joints_->free_step(period_ns_ * 1e-9);
  moved_to_ns_ += steps * period_ns_;
}

bool ArmEmulator::free_running() const {
  if (lockstep_ || moved_to_ns_ < 0) return false;
  for (int i = 0; i < joints_->num_joints(); ++i)
    if (!joints_->braked(i)) return true;
  return false;
}

std::vector<int> ArmEmulator::port_fds() const {
  std::vector<int> fds;
  for (const auto& p : ports_) fds.push_back(p->fd());
  return fds;
}

int64_t ArmEmulator::next_deadline_ns() const {
  int64_t next = INT64_MAX;
  for (const auto& e : emus_) next = std::min(next, e->next_deadline_ns());
  return next;
}

std::chrono::nanoseconds ArmEmulator::wait_before_deadline(int64_t cap_ns) const {
  if (lockstep_) return std::chrono::nanoseconds(cap_ns);  // bus time: timers run on frames only
  int64_t next = next_deadline_ns();
  if (free_running()) next = std::min(next, moved_to_ns_ + 2 * period_ns_);  // the plant's next move
  if (next == INT64_MAX) return std::chrono::nanoseconds(cap_ns);
  return std::chrono::nanoseconds(std::clamp<int64_t>(next - monotonic_now().count(), 0, cap_ns));
}

bool ArmEmulator::run(const std::atomic<bool>& stop, int poll_ms) {
  power_on(monotonic_now().count());
  return serve(stop, poll_ms);
}

bool ArmEmulator::serve(const std::atomic<bool>& stop, int poll_ms) {
  std::vector<pollfd> fds;
  for (const auto& p : ports_) fds.push_back({p->fd(), POLLIN, 0});
  while (!stop.load(std::memory_order_relaxed)) {
    for (auto& p : fds) p.revents = 0;
    // Lockstep: nothing happens but on a frame (bus time), so block; wake now and then for `stop`.
    // Real time: at most poll_ms, and no later than the nodes' next deadline.
    const int r =
        wait_readable(fds.data(), fds.size(), wait_before_deadline(lockstep_ ? 100'000'000 : poll_ms * 1'000'000LL));
    if (r < 0) {
      last_error_ = "poll on the CAN ports failed";
      return false;
    }
    for (size_t b = 0; b < fds.size(); ++b)
      if (fds[b].revents & (POLLHUP | POLLERR)) {
        last_error_ = "the CAN port " + bus_names_[b] + " failed (hub gone, or the interface went down)";
        return false;
      }
    if (pump(monotonic_now().count()) < 0) return false;
  }
  return true;
}

bool ArmEmulator::serve_hubs(const std::vector<Hub*>& hubs, const std::atomic<bool>& stop, int64_t coalesce_ns) {
  std::vector<int> fds;
  std::vector<pollfd> polled;
  std::vector<size_t> listen_at(hubs.size());
  while (!stop.load(std::memory_order_relaxed)) {
    fds.clear();
    for (size_t k = 0; k < hubs.size(); ++k) {
      listen_at[k] = fds.size();  // poll_fds() puts the listening socket first
      hubs[k]->poll_fds(fds);
    }
    polled.clear();
    for (int fd : fds) polled.push_back({fd, POLLIN, 0});
    const int64_t before_poll = monotonic_now().count();
    // Wake now and then for `stop`; in real time also at the nodes' next deadline, so a drive's
    // timers fire on time when no frame comes (a dead master: the heartbeat consumer's EMCY at
    // its 0x1016 timeout, not at the next 100 ms wake-up).
    const int r = wait_readable(polled.data(), polled.size(), wait_before_deadline(100'000'000));
    const int64_t woke = monotonic_now().count();
    if (r > 0) longest_wait_ns_ = std::max(longest_wait_ns_, woke - before_poll);
    if (r < 0) {
      last_error_ = "poll on the hub sockets failed";
      return false;
    }
    if (r > 0 && !lockstep_ && coalesce_ns > 0) {
      // The rest of the master's burst is on its way: take it in the same turn.
      timespec ts{0, static_cast<long>(coalesce_ns)};
      while (::clock_nanosleep(CLOCK_MONOTONIC, 0, &ts, &ts) == EINTR) {
      }
    }
    for (size_t k = 0; k < hubs.size(); ++k) hubs[k]->service(polled[listen_at[k]].revents & POLLIN);
    const int r2 = pump(monotonic_now().count());
    for (Hub* h : hubs) h->flush();  // the answers, after the echoes the service queued
    if (r2 < 0) return false;
    longest_turn_ns_ = std::max(longest_turn_ns_, monotonic_now().count() - woke);
  }
  return true;
}

}  // namespace torquelab::can::emulator::arm
