#include "hal/loop.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <stdexcept>

#include "model/model.h"
#include "model/tool_load.h"

namespace torquelab::hal {

/// The Eigen model, for two things. g(q): the torque drives engage from after off / quick stop
/// (every backend), and the hold torque when holding by torque (sim), evaluated only then. And
/// the contact wrench of the reflex: the reading minus the tool's weight at the sensor's
/// orientation, from the kinematics of this cycle's q (allocation-free).
struct HalLoop::ArmModel : GravitySource {
  explicit ArmModel(const RobotDescription& robot)
      : model(robot), data(model.make_data()), tool(ToolLoad::from_robot(robot)) {
    q.setZero(model.num_joints());
    qd.setZero(model.num_joints());
  }
  void gravity(std::span<const double> qin, std::span<double> g) override {
    for (int i = 0; i < model.num_joints(); ++i) q[i] = qin[i];
    model.compute(q, qd, data);
    for (int i = 0; i < model.num_joints(); ++i) g[i] = data.g[i];
  }
  void contact(std::span<const JointSample> samples, const WrenchSample& w, std::array<double, 6>& out) {
    for (int i = 0; i < model.num_joints(); ++i) q[i] = samples[i].position;
    model.compute_kinematics(q, qd, data);
    Vector6 reading;
    reading << w.force[0], w.force[1], w.force[2], w.torque[0], w.torque[1], w.torque[2];
    const Vector6 c = tool.contact_at_sensor(reading, tool.sensor_rotation(data.tip_rotation));
    for (int i = 0; i < 6; ++i) out[i] = c[i];
  }
  Model model;
  ModelData data;
  ToolLoad tool;
  VectorN q, qd;
};

namespace {
// Hold damping D_i from robot.yaml, capped so the one-cycle-delayed damping loop stays
// stable: q̈ = −(D/M_ii) q̇(t − T) is stable for D·T/M_ii < 1; keep it ≤ kHoldDampingMargin
// (M_ii at the home pose). A light wrist with a tool on its axis needs this at 1 kHz.
constexpr double kHoldDampingMargin = 0.5;
SafetyConfig safety_config(const RobotDescription& robot, const LoopOptions& o, bool hold_by_torque) {
  SafetyConfig c = SafetyConfig::from_robot(robot.config, 1.0 / o.rate, o.watchdog_timeout, hold_by_torque,
                                            o.mode == TimingMode::Lockstep);
  c.max_sample_age = o.max_sample_age;
  if (!hold_by_torque) return c;
  Model model(robot);
  ModelData d = model.make_data();
  const int n = model.num_joints();
  VectorN q = VectorN::Zero(n), qd = VectorN::Zero(n);
  if (static_cast<int>(robot.config.home.size()) == n)
    for (int i = 0; i < n; ++i) q[i] = robot.config.home[i];
  model.compute(q, qd, d);
  for (int i = 0; i < n; ++i) c.hold_damping[i] = std::min(c.hold_damping[i], kHoldDampingMargin * d.M(i, i) * o.rate);
  return c;
}

LoopOptions with_identity(LoopOptions o) {
  if (o.identity.instance == 0) o.identity = owner::make_identity();
  return o;
}

int8_t drive_code(DriveState s) { return static_cast<int8_t>(s); }  // DriveState == DRIVE_* values
}  // namespace

HalLoop::HalLoop(Backend& backend, const RobotDescription& robot, lcm::LCM& lcm, LoopOptions options)
    : backend_(backend),
      drives_(backend.drives()),
      ft_(backend.ft_sensor()),
      robot_name_(robot.config.name),
      opt_(with_identity(std::move(options))),
      period_ns_(static_cast<int64_t>(std::llround(1e9 / opt_.rate))),
      command_wait_ns_(static_cast<int64_t>(std::llround(opt_.command_wait * 1e9 / opt_.rate))),
      rt_warnings_(opt_.realtime_setup ? setup_realtime().warnings : std::vector<std::string>{}),
      model_(std::make_unique<ArmModel>(robot)),  // engage from g(q) on every backend; hold by torque in sim
      core_(safety_config(robot, opt_, backend.hold_by_torque()), model_.get()),
      lcm_(lcm, opt_.prefix, *this, opt_.identity.instance),
      n_(robot.config.num_joints()),
      period_win_(4096),
      jitter_win_(4096),
      latency_win_(4096) {
  if (static_cast<int>(drives_.size()) != n_)
    throw std::invalid_argument("backend '" + backend.name() + "' has " + std::to_string(drives_.size()) +
                                " drives, robot '" + robot_name_ + "' has " + std::to_string(n_) + " joints");
  if (!(opt_.command_wait >= 0 && opt_.command_wait <= 0.9))
    throw std::invalid_argument("command wait " + std::to_string(opt_.command_wait) +
                                " of the period: expected 0..0.9 (the write must leave the bus time to answer)");
  samples_.resize(n_);
  drive_states_.resize(n_, DriveState::Disabled);
  tau_.assign(n_, 0.0);
  applied_.assign(n_, 0.0);
  state_msg_.num_joints = n_;
  for (auto* v : {&state_msg_.position, &state_msg_.velocity, &state_msg_.torque_measured, &state_msg_.torque_applied})
    v->assign(n_, 0.0);
  ft_msg_.frame = ft_ ? ft_->frame() : "";
  status_.instance = opt_.identity.instance;
  status_.host = opt_.identity.host;
  status_.pid = opt_.identity.pid;
  status_.backend = backend.name();
  status_.velocity_source = backend.velocity_source();
  status_.robot = robot_name_;
  status_.num_joints = n_;
  status_.drive_state.assign(n_, 0);
  status_.drive_fault.assign(n_, 0);
  for (Drive* d : drives_) d->disable();  // start-up guard: drives come up disabled
}

HalLoop::~HalLoop() = default;

void HalLoop::sample() {
  backend_.read();
  for (int i = 0; i < n_; ++i) {
    samples_[i] = drives_[i]->read();
    drive_states_[i] = drives_[i]->state();
  }
  if (ft_) {
    wrench_ = ft_->read();
    if (!core_.config().contact_limit.empty()) model_->contact(samples_, wrench_, contact_);
  } else {
    wrench_ = WrenchSample{};
    wrench_.status = FtStatus::Absent;
  }
}

void HalLoop::publish_state(int64_t now_ns) {
  // Lockstep: plant steps × period. Real time: when the samples were taken (Backend::sample_time:
  // the sim's plant time, the SYNC the drives answered), else the wake-up.
  int64_t utime = (now_ns - start_ns_) / 1000;
  if (opt_.mode == TimingMode::Lockstep) {
    utime = steps_ * period_ns_ / 1000;
  } else {
    const Backend::SampleTime st = backend_.sample_time();
    if (st.clock == Backend::SampleTime::Clock::Own) utime = st.ns / 1000;
    if (st.clock == Backend::SampleTime::Clock::Monotonic) utime = (st.ns - start_ns_) / 1000;
  }
  state_msg_.utime = utime;
  state_msg_.seq = steps_;
  for (int i = 0; i < n_; ++i) {
    state_msg_.position[i] = samples_[i].position;
    state_msg_.velocity[i] = samples_[i].velocity;
    state_msg_.torque_measured[i] = samples_[i].torque;
    state_msg_.torque_applied[i] = applied_[i];
  }
  state_msg_.hal_state = static_cast<int8_t>(core_.state());
  ft_msg_.utime = utime;
  ft_msg_.seq = steps_;
  for (int k = 0; k < 3; ++k) {
    ft_msg_.force[k] = wrench_.force[k];
    ft_msg_.torque[k] = wrench_.torque[k];
  }
  ft_msg_.status = static_cast<int8_t>(wrench_.status);
  core_.on_state_published(steps_);
  publish_ns_[steps_ & 255] = this->now_ns();  // latency starts as the state leaves, not at the wake
  // Wrench first: the joint state is what starts a supervisor cycle, so the same cycle's F/T
  // reading is already queued when it arrives (not the previous cycle's).
  lcm_.publish(ft_msg_);
  lcm_.publish(state_msg_);
}

void HalLoop::apply_mode(DriveMode mode) {
  if (mode_applied_ && mode == mode_) return;
  for (Drive* d : drives_) {
    switch (mode) {
      case DriveMode::Off: d->disable(); break;
      case DriveMode::Torque: d->enable(); break;
      case DriveMode::QuickStop: d->quick_stop(); break;
    }
  }
  mode_ = mode;
  mode_applied_ = true;
}

void HalLoop::supervise(int64_t now_ns) {
  // The drives' states now: a request handled since sample() (RESET: the fault reset) may
  // have changed them.
  for (int i = 0; i < n_; ++i) drive_states_[i] = drives_[i]->state();
  const HalState before = core_.state();
  core_.supervise(samples_, drive_states_, safety_time(now_ns));
  if (ft_) {
    if (core_.state() != HalState::Fault) core_.check_sensor(wrench_.status);
    core_.check_contact(contact_, wrench_.status);
  }
  if (before == HalState::Fault || core_.state() != HalState::Fault) return;
  // Entered FAULT: add the device's own words (node, cause) to the reason.
  for (int i = 0; i < n_; ++i)
    if (drive_states_[i] == DriveState::Fault) {
      if (std::string m = drives_[i]->fault_message(); !m.empty()) core_.annotate(": " + m);
      return;
    }
  if (ft_ && wrench_.status == FtStatus::Fault)
    if (std::string m = ft_->fault_message(); !m.empty()) core_.annotate(": " + m);
}

void HalLoop::decide(bool write) {
  const DriveMode mode = core_.output(samples_, tau_);
  apply_mode(mode);
  if (!write) return;
  for (int i = 0; i < n_; ++i) drives_[i]->write_torque(tau_[i]);
  backend_.write();
  applied_ = tau_;
  ++steps_;
  if (coop_) virtual_ns_ += period_ns_;
}

void HalLoop::on_command(const joint_command_t& m) {
  const int64_t now = now_ns();
  if (m.state_seq >= 0 && m.state_seq <= steps_ && steps_ - m.state_seq < 256)
    latency_win_.add(static_cast<double>(now - publish_ns_[m.state_seq & 255]) * 1e-3);
  CommandView v{m.state_seq, m.lease, m.num_joints, std::span<const double>(m.torque)};
  const Rejection r = core_.on_command(v, safety_time(now));
  if (r != Rejection::None) {
    last_error_ = core_.last_error();
  } else if (m.state_seq == steps_) {
    answered_ = true;
  }
}

void HalLoop::on_request(const hal_request_t& m) {
  if (m.kind == hal_request_t::RUN_TO) {  // the lockstep gate: the loop's business, not the safety core's
    request_id_ = m.request_id;
    request_ok_ = opt_.mode == TimingMode::Lockstep && m.steps >= -1;
    if (request_ok_) run_to_ = m.steps;
    request_message_ = opt_.mode != TimingMode::Lockstep ? "RUN_TO refused: only in lockstep mode"
                       : !request_ok_ ? "RUN_TO refused: steps " + std::to_string(m.steps) + " (expected >= -1)"
                                      : "running to step " + std::to_string(run_to_);
    if (!request_ok_) last_error_ = request_message_;
    maybe_publish_status(now_ns(), true);
    return;
  }
  RequestView v{m.request_id, m.kind, m.requester, m.lease};
  RequestResult r = core_.on_request(v, safety_time(now_ns()));
  if (r.ok && m.kind == hal_request_t::TARE) {
    if (ft_) {
      ft_->tare();
      r.message = "F/T sensor tared";
    } else {
      r = {false, "tare refused: no F/T sensor on backend '" + backend_.name() + "'"};
    }
  }
  if (r.ok && m.kind == hal_request_t::RESET) backend_.reset();  // CAN: fault reset, re-bring-up
  if (!r.ok) last_error_ = r.message;
  request_id_ = m.request_id;
  request_ok_ = r.ok;
  request_message_ = r.message;
  maybe_publish_status(now_ns(), true);
}

void HalLoop::on_malformed(const std::string& what) { last_error_ = what; }

void HalLoop::on_other_hal(const hal_status_t& m) {
  const bool first = core_.counters().other_owner_heard == 0;
  core_.on_other_owner(owner::describe(m), safety_time(now_ns()));
  if (first)
    std::fprintf(stderr,
                 "torquelab-hal: another HAL publishes on %s (%s): holding, ENABLE refused while it is heard; "
                 "stop one of them, or run them on different --prefix or LCM ports\n",
                 channels::hal_status(opt_.prefix).c_str(), core_.other_owner().c_str());
  maybe_publish_status(now_ns(), true);
}

void HalLoop::maybe_publish_status(int64_t now_ns, bool force) {
  if (!force && now_ns < next_status_ns_) return;
  const auto& c = core_.counters();
  hal_status_t& s = status_;
  s.utime = (now_ns - start_ns_) / 1000;
  s.state = static_cast<int8_t>(core_.state());
  s.state_reason = core_.state_reason();
  s.lease = core_.lease();
  s.lease_holder = core_.lease_holder();
  for (int i = 0; i < n_; ++i) {
    s.drive_state[i] = drive_code(drives_[i]->state());
    s.drive_fault[i] = drives_[i]->fault_code();
  }
  s.ft_status = static_cast<int8_t>(wrench_.status);
  s.cycles = steps_;
  s.commands_accepted = c.commands_accepted;
  s.rejected_foreign_lease = c.rejected_foreign_lease;
  s.rejected_joint_count = c.rejected_joint_count;
  s.rejected_non_finite = c.rejected_non_finite;
  s.rejected_stale = c.rejected_stale;
  s.rejected_not_enabled = c.rejected_not_enabled;
  s.malformed_messages = lcm_.malformed();
  s.watchdog_trips = c.watchdog_trips;
  s.limit_trips = c.limit_trips;
  s.torque_saturations = c.torque_saturations;
  s.rate_limited = c.rate_limited;
  s.contact_trips = c.contact_trips;
  s.overruns = timing_.overruns;
  s.stale_feedback_trips = c.stale_feedback_trips;
  s.other_owner_heard = c.other_owner_heard;
  s.other_owner = core_.other_owner();
  const LinkStats link = backend_.link_stats();
  s.tpdo_on_time = link.on_time;
  s.tpdo_late = link.late;
  s.tpdo_missing = link.missing;
  s.tpdo_longest_streak = link.longest_streak;
  s.sample_age_max_us = link.max_age_us;
  s.sync_period_p50_us = link.sync_p50_us;
  s.sync_period_p99_us = link.sync_p99_us;
  s.sync_period_max_us = link.sync_max_us;
  if (!force) {  // statistics cover one status period; a request-triggered status leaves them
    s.period_p50_us = period_win_.percentile(0.5);
    s.period_p99_us = period_win_.percentile(0.99);
    s.period_max_us = period_win_.max();
    s.jitter_p99_us = jitter_win_.percentile(0.99);
    s.cmd_latency_p50_us = latency_win_.percentile(0.5);
    s.cmd_latency_p99_us = latency_win_.percentile(0.99);
    s.cmd_latency_max_us = latency_win_.max();
    period_win_.clear();
    jitter_win_.clear();
    latency_win_.clear();
    next_status_ns_ = now_ns + static_cast<int64_t>(1e9 / opt_.status_rate);
  }
  s.limit_joint = core_.limit_joint();
  s.last_error = last_error_;
  s.request_id = request_id_;
  s.request_ok = request_ok_;
  s.request_message = request_message_;
  s.run_to = run_to_;
  s.paused = paused_;
  lcm_.publish(s);
}

void HalLoop::run_one_cycle() {
  if (start_ns_ == 0) start_ns_ = now_ns();
  sample();
  const int64_t t = now_ns();
  supervise(t);
  publish_state(t);
  lcm_.drain();
  decide(true);
  maybe_publish_status(now_ns(), false);
}

double HalLoop::safety_time(int64_t now_ns) const {
  const int64_t paused = paused_ns_ + (paused_ ? now_ns - pause_start_ns_ : 0);
  return static_cast<double>(now_ns - paused) * 1e-9;
}

void HalLoop::wait_at_gate(const std::atomic<bool>& stop) {
  if (gate_open()) return;
  paused_ = true;
  pause_start_ns_ = now_ns();
  maybe_publish_status(now_ns(), true);
  // Requests still count here (disable, estop); a state change ends the wait, so the step the
  // safety core asks for (hold) is not blocked behind the gate.
  const HalState at = core_.state();
  while (!stop.load() && !gate_open() && core_.state() == at) {
    lcm_.wait_until(now_ns() + 50'000'000, [&] { return stop.load() || gate_open() || core_.state() != at; });
    maybe_publish_status(now_ns(), false);  // the status keeps its rate while the plant waits
  }
  paused_ns_ += now_ns() - pause_start_ns_;
  paused_ = false;
}

int64_t HalLoop::now_ns() const { return coop_ ? virtual_ns_ : monotonic_ns(); }

template <typename Done>
void HalLoop::wait(int64_t deadline_ns, Done done) {
  if (!coop_) {
    lcm_.wait_until(deadline_ns, done);
    return;
  }
  for (;;) {
    lcm_.drain();
    if (done()) return;
    if (!coop_->run_others()) break;  // nothing else can happen: the deadline comes at once
  }
  virtual_ns_ = std::max(virtual_ns_, deadline_ns);
}

HalLoop::Lockstep HalLoop::lockstep_publish(const std::atomic<bool>& stop) {
  sample();
  const int64_t t_pub = now_ns();
  supervise(t_pub);  // limits and faults show in the state published now
  publish_state(t_pub);
  answered_ = false;
  // Branch on the state the clients saw: an ENABLE handled in the drain below must not make
  // the loop wait for an answer to a state that was published as DISABLED.
  const bool enabled_at_publish = core_.state() == HalState::Enabled;
  lcm_.drain();  // a command answering this seq may already be queued (re-published state)
  if (enabled_at_publish && core_.state() == HalState::Enabled) {
    auto done = [&] { return answered_ || core_.state() != HalState::Enabled || stop.load(); };
    if (!done()) wait(t_pub + static_cast<int64_t>(opt_.watchdog_timeout * 1e9), done);
    if (stop.load()) return Lockstep::Stopped;
    supervise(now_ns());  // no answer in time: the watchdog trips → a HOLD step
    // Answered: the gate may hold the plant here (no watchdog while it does).
    return answered_ ? Lockstep::AnsweredAtGate : Lockstep::Enabled;
  }
  wait(t_pub + period_ns_, [&] { return stop.load() || core_.state() == HalState::Enabled; });
  supervise(now_ns());
  return Lockstep::NotEnabled;
}

void HalLoop::lockstep_step(Lockstep k) {
  switch (k) {
    case Lockstep::Stopped: return;
    case Lockstep::AnsweredAtGate:
    case Lockstep::Enabled: decide(gate_open() || core_.state() != HalState::Enabled); break;
    case Lockstep::NotEnabled:
      // DISABLED: time frozen, the state is re-published next round. HOLD/ESTOP/FAULT: one step
      // under hold. Became ENABLED during the wait: nothing moves before the answer to the
      // re-published state.
      if (core_.state() == HalState::Disabled) {
        decide(false);
      } else if (core_.state() != HalState::Enabled) {
        decide(gate_open());
      }
      break;
  }
  maybe_publish_status(now_ns(), false);
}

void HalLoop::cycle_lockstep(const std::atomic<bool>& stop) {
  const Lockstep k = lockstep_publish(stop);
  if (k == Lockstep::Stopped) return;
  if (k == Lockstep::AnsweredAtGate) {
    wait_at_gate(stop);
    if (stop.load()) return;
  }
  lockstep_step(k);
}

void HalLoop::set_cooperative(Cooperative& others) {
  if (opt_.mode != TimingMode::Lockstep)
    throw std::logic_error("HalLoop::set_cooperative: lockstep only (real time is paced by the clock)");
  coop_ = &others;
  virtual_ns_ = 1'000'000'000;  // not 0: clients take a zero time for "never"
  start_ns_ = virtual_ns_;
  next_status_ns_ = start_ns_;
}

bool HalLoop::step_cooperative() {
  if (pending_ != Lockstep::Stopped) {
    // wait_at_gate's end: the gate opened, or the state changed (a request handled meanwhile:
    // requests still count at the gate).
    lcm_.drain();
    if (!gate_open() && core_.state() == pending_state_) return false;
    paused_ = false;
    const Lockstep k = pending_;
    pending_ = Lockstep::Stopped;
    lockstep_step(k);
    return true;
  }
  const Lockstep k = lockstep_publish(never_stop_);
  if (k == Lockstep::AnsweredAtGate && !gate_open()) {
    pending_ = k;
    pending_state_ = core_.state();
    paused_ = true;
    maybe_publish_status(now_ns(), true);
    return true;
  }
  lockstep_step(k);
  return true;
}

void HalLoop::run(const std::atomic<bool>& stop) {
  start_ns_ = now_ns();
  next_status_ns_ = start_ns_;
  auto more = [&] { return !stop.load() && (opt_.max_steps < 0 || steps_ < opt_.max_steps); };
  if (opt_.mode == TimingMode::Lockstep) {
    while (more()) cycle_lockstep(stop);
  } else {
    Pacer pacer(period_ns_);
    pacer.start();
    while (more()) {
      // Until the deadline, take commands and requests as they arrive (so the state-to-command
      // latency is measured at arrival, not at the next cycle); they are applied, as before,
      // at the cycle boundary. Then the absolute-deadline sleep covers any remainder.
      lcm_.wait_until(pacer.next_deadline_ns(), [&] { return stop.load(); });
      const Pacer::Wake w = pacer.wait();
      const double late_us = static_cast<double>(w.wake_ns - w.deadline_ns) * 1e-3;
      jitter_win_.add(std::abs(late_us));
      timing_.lateness_us.add(late_us);
      if (last_wake_ns_ != 0) {
        const double period_us = static_cast<double>(w.wake_ns - last_wake_ns_) * 1e-3;
        period_win_.add(period_us);
        timing_.period_us.add(period_us);
      }
      last_wake_ns_ = w.wake_ns;
      if (w.overrun) ++timing_.overruns;
      timing_.skipped_slots = pacer.skipped_slots();
      auto part = [&](RunTiming::Part p, int64_t& t) {
        const int64_t now = now_ns();
        timing_.slowest_ns[p] = std::max(timing_.slowest_ns[p], now - t);
        t = now;
      };
      int64_t t = now_ns();
      sample();
      part(RunTiming::Read, t);
      supervise(w.wake_ns);
      publish_state(w.wake_ns);
      answered_ = false;
      part(RunTiming::Publish, t);
      // Waiting for the answer below drains first anyway: no second poll while the answer is on
      // its way (this thread still holds its core then, and the receivers queue on the other).
      if (command_wait_ns_ == 0 || core_.state() != HalState::Enabled) lcm_.drain();
      part(RunTiming::Drain, t);
      if (command_wait_ns_ > 0) {
        // The write goes out at a fixed phase of the period, whenever the answer came: CAN sends
        // SYNC with it and the drives sample on SYNC, so a write that followed the answer's
        // arrival would sample the arm at uneven times (a velocity error of q̇ × jitter / T).
        const int64_t write_at = w.wake_ns + command_wait_ns_;
        if (core_.state() == HalState::Enabled) {
          lcm_.wait_until(write_at, [&] { return answered_ || stop.load() || core_.state() != HalState::Enabled; });
          ++(answered_ ? timing_.answers_in_cycle : timing_.answers_late);
        }
        lcm_.wait_until(write_at, [&] { return stop.load(); });
        part(RunTiming::Wait, t);
      }
      decide(true);
      part(RunTiming::Write, t);
      maybe_publish_status(now_ns(), false);
      part(RunTiming::Status, t);
    }
  }
  shutdown();
  maybe_publish_status(now_ns(), true);
}

void HalLoop::shutdown() {
  for (Drive* d : drives_) {
    d->write_torque(0.0);
    d->disable();
  }
  backend_.write();  // push the disable (CAN: RPDOs; sim: one torque-free step)
  mode_ = DriveMode::Off;
  mode_applied_ = true;
}

}  // namespace torquelab::hal
