#include "controllers/supervisor/supervisor.h"

#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <ctime>
#include <stdexcept>
#include <utility>
#include <thread>

namespace torquelab::supervisor {
namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

namespace {

double seconds_since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

/// CPU time this thread has used (s): what a cycle's deadline judges.
double thread_cpu_seconds() {
  timespec ts{};
  ::clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

/// Smooth cross-fade weight 3u² − 2u³ (zero slope at both ends).
double fade(double u) {
  u = std::clamp(u, 0.0, 1.0);
  return u * u * (3 - 2 * u);
}

std::string needs_text(uint32_t needs) {
  std::string s;
  if (needs & kNeedFtSensor) s += "ft_sensor";
  if (needs & kNeedRedundant) s += s.empty() ? "redundant" : ",redundant";
  return s;
}

}  // namespace

Supervisor::Supervisor(const RobotDescription& robot, Options options)
    : robot_(robot), opt_(std::move(options)), n_(robot.config.num_joints()) {
  if (opt_.private_dir.empty())
    opt_.private_dir = fs::temp_directory_path() / ("torquelab-plugins-" + std::to_string(::getpid()));
  const double rate = opt_.torque_rate_limit >= 0 ? opt_.torque_rate_limit : robot_.config.torque_rate_limit;
  rate_step_ = rate * opt_.period;
  tau_limit_.resize(n_);
  for (int i = 0; i < n_; ++i) tau_limit_[i] = robot_.config.joints[i].torque;
  model_ = std::make_unique<Model>(robot_);
  loader_ = std::make_unique<PluginLoader>(opt_.private_dir);
  if (robot_.config.has_ft_sensor()) {
    tool_ = ToolLoad::from_robot(robot_);
  }
  data_ = model_->make_data();
  snap_data_ = data_;
  for (VectorN* v : {&tau_meas_, &q_, &qd_, &tau_, &tau_prev_, &tau_a_, &tau_b_, &snap_tau_meas_, &accel_,
                     &tau_applied_, &tau_applied_last_, &q_meas_last_})
    v->setZero(n_);
  if (opt_.velocity_source != VelocityEstimate::Source::kHal &&
      !(std::isfinite(opt_.velocity_observer_hz) && opt_.velocity_observer_hz > 0 &&
        opt_.velocity_observer_hz * opt_.period < 0.5))
    throw std::invalid_argument("velocity observer bandwidth " + std::to_string(opt_.velocity_observer_hz) +
                                " Hz: expected > 0 and below half the cycle rate " + std::to_string(0.5 / opt_.period) +
                                " Hz");
  if (opt_.velocity_observer_delay != 0 && opt_.velocity_observer_delay != 1)
    throw std::invalid_argument("velocity observer delay " + std::to_string(opt_.velocity_observer_delay) +
                                " cycles: expected 0 or 1");
  viscous_.setZero(n_);
  for (int i = 0; i < n_; ++i)
    viscous_[i] = opt_.velocity_observer_viscous >= 0                           ? opt_.velocity_observer_viscous
                  : i < static_cast<int>(robot_.config.viscous_friction.size()) ? robot_.config.viscous_friction[i]
                                                                                : 0.0;
  if (opt_.velocity_source != VelocityEstimate::Source::kHal) observer_.configure(n_, opt_.velocity_observer_hz);
  out_a_.tau.setZero(n_);
  out_b_.tau.setZero(n_);
  in_.model = &data_;
  in_.torque_measured = &tau_meas_;
  in_.ft = &no_ft_;
  in_.dt = opt_.period;

  hold_ = std::make_shared<Slot>();
  hold_->loaded.controller = std::make_unique<HoldController>();
  hold_->loaded.info = hold_->loaded.controller->info();
  hold_->loaded.controller->configure(context());
  for (const auto& p : hold_->loaded.info.params) hold_->params.push_back(p.default_value);
  hold_->path = "builtin";
  slots_["hold"] = hold_;
  active_ = hold_.get();
  publish_slots();
}

Supervisor::~Supervisor() {
  // Controllers before their libraries: Slot member order does it; clear explicitly anyway.
  active_ = incoming_ = nullptr;
  retired_.clear();
  slots_.clear();
  hold_.reset();
  std::error_code ec;
  fs::remove(opt_.private_dir, ec);  // only if empty (copies are unlinked after loading)
}

ControllerContext Supervisor::context() const {
  ControllerContext ctx{robot_, *model_};
  ctx.num_joints = n_;
  ctx.task_dim = model_->task_dim();
  ctx.period = opt_.period;
  ctx.has_ft_sensor = robot_.config.has_ft_sensor();
  ctx.tip_to_sensor = tool_.tip_to_sensor;
  return ctx;
}

// ============================ control thread ============================

void Supervisor::publish_slots() {
  // Order matters to in_use(): active first, then incoming (readers load incoming first).
  active_pub_.store(active_);
  incoming_pub_.store(incoming_);
}

bool Supervisor::run(Slot* slot, ControlOutput& out, Message& why) {
  in_.params = slot->params;
  try {
    slot->ctrl()->update(in_, out);
  } catch (const std::exception& e) {
    why.set("exception from %s: %s", slot->name().c_str(), e.what());
    return false;
  } catch (...) {
    why.set("non-standard exception from %s", slot->name().c_str());
    return false;
  }
  if (out.tau.size() != n_) {
    why.set("%s returned %d torques, expected %d", slot->name().c_str(), static_cast<int>(out.tau.size()), n_);
    out.tau.setZero(n_);
    return false;
  }
  for (int i = 0; i < n_; ++i)
    if (!std::isfinite(out.tau[i])) {
      why.set("non-finite torque from %s (joint %d: %g)", slot->name().c_str(), i + 1, out.tau[i]);
      return false;
    }
  return true;
}

void Supervisor::fall_back(const char* what, const char* name, const char* detail) {
  for (Slot* s : {incoming_, active_})
    if (s && s != hold_.get()) {
      try {
        s->ctrl()->stop();
      } catch (...) {  // it has lost control already; the fallback reason names the fault
      }
    }
  in_.params = hold_->params;
  hold_->ctrl()->start(in_);
  active_ = hold_.get();
  incoming_ = nullptr;
  blend_progress_.store(0);
  publish_slots();
  reason_.back().set("%s%s%s", what, name, detail);
  reason_.publish();
  fallbacks_.fetch_add(1);
  fallback_cycle_.store(cycles_.load(std::memory_order_relaxed));
  consecutive_overruns_ = 0;
}

bool Supervisor::contact_reflex(Message& why) const {
  const WrenchReading& ft = *in_.ft;
  if (ft.status == WrenchReading::kAbsent) return false;
  if (ft.status != WrenchReading::kOk) {
    for (const Slot* s : {active_, incoming_})
      if (s && (s->loaded.info.needs & kNeedFtSensor)) {
        why.set("contact-force reflex: the F/T sensor reports %s while %s uses it",
                ft.status == WrenchReading::kSaturated ? "saturation" : "a fault", s->name().c_str());
        return true;
      }
    return false;
  }
  const FtLimits& L = robot_.config.ft_limits;
  if (!L.enabled) return false;
  const Vector6 w = tool_.contact_at_sensor(ft.wrench, tool_.sensor_rotation(data_.tip_rotation));
  static const char* axis[] = {"fx", "fy", "fz", "tx", "ty", "tz"};
  for (int i = 0; i < 6; ++i) {
    const double limit = i < 3 ? L.force[i] : L.torque[i - 3];
    if (std::abs(w[i]) > limit) {
      const char* unit = i < 3 ? "N" : "N*m";
      why.set("contact-force reflex: %s = %.1f %s at the sensor exceeds the limit %.1f %s (robot.yaml ft_limits.%s)",
              axis[i], w[i], unit, limit, unit, i < 3 ? "force" : "torque");
      return true;
    }
  }
  return false;
}

void Supervisor::apply_command() {
  if (mail_.load(std::memory_order_acquire) != Mail::kPosted) return;
  Command& c = *mail_cmd_;
  c.ok = true;
  c.cycle = cycles_.load(std::memory_order_relaxed);
  c.utime = last_utime_;  // this cycle's state (cycle() stored it before applying commands)
  switch (c.kind) {
    case Command::kSwitch:
      if (incoming_) {
        c.ok = false;
        c.message.set("a switch to %s is in progress", incoming_->name().c_str());
      } else if (c.target == active_) {
        c.message.set("%s is already active", active_->name().c_str());
      } else {
        if (c.target == hold_.get()) {  // hold starts here, at this cycle's pose
          in_.params = hold_->params;
          hold_->ctrl()->start(in_);
        }
        if (c.blend_time <= 0) {
          Slot* old = active_;
          active_ = c.target;
          try {
            old->ctrl()->stop();
          } catch (...) {  // no longer in control; its output is not used
          }
        } else {
          incoming_ = c.target;
          blend_time_ = c.blend_time;
          blend_elapsed_ = 0;
        }
        publish_slots();
      }
      break;
    case Command::kSetParam: c.target->params[c.param_index] = c.param_value; break;
    case Command::kGoal: {
      Slot* s = incoming_ ? incoming_ : active_;
      c.target = s;
      in_.params = s->params;
      try {
        c.ok = s->ctrl()->set_goal(c.setpoint, in_, c.message);
      } catch (const std::exception& e) {
        c.ok = false;
        c.message.set("set_goal of %s threw: %s", s->name().c_str(), e.what());
        fall_back("exception from set_goal of ", s->name().c_str(), "");
      }
      break;
    }
  }
  mail_.store(Mail::kDone, std::memory_order_release);
}

bool Supervisor::task_space_needed() const {
  auto joint_only = [](const Slot* s) { return s && (s->loaded.info.needs & kJointSpaceModelOnly); };
  return opt_.full_model_every_cycle || !joint_only(active_) || (incoming_ && !joint_only(incoming_));
}

void Supervisor::ensure_task_space() {
  if (task_space_current_) return;
  model_->complete_task_space(data_);
  task_space_current_ = true;
}

void Supervisor::serve_snapshot() {
  if (snap_.load(std::memory_order_acquire) != Snapshot::kRequested) return;
  ensure_task_space();  // the snapshot may start any controller
  snap_data_ = data_;
  snap_tau_meas_ = tau_meas_;
  snap_ft_ = *in_.ft;
  snap_in_ = in_;
  snap_in_.model = &snap_data_;
  snap_in_.torque_measured = &snap_tau_meas_;
  snap_in_.ft = &snap_ft_;
  snap_.store(Snapshot::kReady, std::memory_order_release);
}

CycleResult Supervisor::cycle(const JointStateView& s, const WrenchReading* ft, bool reseed) {
  const Clock::time_point t_start = Clock::now();
  const double cpu_start = thread_cpu_seconds();
  if (!take_input(s, ft, reseed)) return CycleResult::kBadState;  // input and model
  apply_service_requests();                                       // fallbacks, the mailbox, the snapshot, the reflex
  if (task_space_needed()) ensure_task_space();                   // a switch just now, to a task-space controller
  if (!run_controllers()) return CycleResult::kBadState;  // controllers and blend (hold fails only on a bad model)
  safety_shell(reseed);                                   // torque-rate limit, saturation
  record_statistics(t_start, cpu_start);                  // compute time, overruns
  return CycleResult::kOk;
}

/// The state into the controllers' input, the model quantities of it, t and dt; on the first
/// cycle (or after a gap in commanding) the previous command seeds from what the HAL applies.
bool Supervisor::take_input(const JointStateView& s, const WrenchReading* ft, bool reseed) {
  if (s.num_joints != n_ || !s.position || !s.velocity) return false;
  for (int i = 0; i < n_; ++i) {
    q_[i] = s.position[i];
    qd_[i] = s.velocity[i];
    tau_meas_[i] = s.torque_measured ? s.torque_measured[i] : 0.0;
    if (!std::isfinite(q_[i]) || !std::isfinite(qd_[i])) return false;
  }
  const double t = static_cast<double>(s.utime) * 1e-6;
  double dt = first_cycle_ ? opt_.period : t - static_cast<double>(last_utime_) * 1e-6;
  const bool gap = !(dt > 0) || dt > 100 * opt_.period;
  if (gap) dt = opt_.period;
  const bool observe = observer_.configured() && (opt_.velocity_source == VelocityEstimate::Source::kObserver ||
                                                  hal_counts_.load(std::memory_order_relaxed));
  if (observe) estimate_velocity(s, ft, dt, first_cycle_ || gap || reseed || !observer_on_);
  observer_on_ = observe;
  task_space_current_ = task_space_needed();
  if (task_space_current_)
    model_->compute(q_, qd_, data_);
  else
    model_->compute_joint_space(q_, qd_, data_);
  last_utime_ = s.utime;
  in_.t = t;
  in_.dt = dt;
  in_.ft = ft ? ft : &no_ft_;

  if (first_cycle_) {
    in_.params = hold_->params;
    hold_->ctrl()->start(in_);
  }
  if (first_cycle_ || reseed) {
    // Continue from what the HAL applies, so the first command is no step either.
    bool have = s.torque_applied != nullptr;
    for (int i = 0; have && i < n_; ++i) have = std::isfinite(s.torque_applied[i]);
    if (have)
      for (int i = 0; i < n_; ++i) tau_prev_[i] = s.torque_applied[i];
    else
      tau_prev_ = data_.g;
  }
  first_cycle_ = false;
  return true;
}

std::string Supervisor::velocity_source_text(bool hal_counts) const {
  using Source = VelocityEstimate::Source;
  char hz[32];
  std::snprintf(hz, sizeof hz, "%g Hz", opt_.velocity_observer_hz);
  const std::string observer = std::string("the model-based observer at ") + hz;
  switch (opt_.velocity_source) {
    case Source::kHal: return "the HAL's (velocity_estimate hal)";
    case Source::kObserver: return observer + " (velocity_estimate observer)";
    case Source::kAuto: break;
  }
  return hal_counts ? observer + " (auto: the HAL's q̇ is made from encoder counts)"
                    : "the HAL's (auto: its q̇ is the plant's own)";
}

/// The model-based velocity observer (velocity_source observer, or auto on a count-difference q̇): the model's acceleration
/// over the step just ended from the torque the HAL applied over it (this state's torque_applied;
/// else the previous command), with M, c, g still those of the previous state in data_; the
/// measured position corrects. Restarts from the measurement on the first cycle, after a gap, and
/// while the supervisor's command is not applied (reseed: the HAL holds the arm by other means,
/// the applied torque does not explain its motion). Its q̇ replaces the HAL's in qd_.
void Supervisor::estimate_velocity(const JointStateView& s, const WrenchReading* ft, double dt, bool restart) {
  bool have = s.torque_applied != nullptr;
  for (int i = 0; have && i < n_; ++i) have = std::isfinite(s.torque_applied[i]);
  for (int i = 0; i < n_; ++i) tau_applied_[i] = have ? s.torque_applied[i] : tau_prev_[i];
  if (restart || !observer_.started()) {
    observer_.reset(q_.data(), qd_.data());
    tau_applied_last_ = tau_applied_;
    q_meas_last_ = q_;
    return;
  }
  // A stale sample: every position bit for bit the last one while the estimate says some joint
  // moved more than kStaleSampleMotion since. On the CAN path a drive's answer that comes late is
  // used a cycle late, and the HAL publishes the previous sample again; corrected with it, the
  // observer read a stop (0.16 rad/s on the iiwa's joint 2 to nothing over 3 ms), and the
  // computed-torque command jumped by 0.95 N·m in real time. Such a state only predicts.
  bool stale = true;
  double moved = 0;
  for (int i = 0; i < n_; ++i) {
    stale = stale && q_[i] == q_meas_last_[i];
    moved = std::max(moved, std::abs(observer_.velocity()[i]) * dt);
  }
  stale = stale && moved > kStaleSampleMotion;
  if (opt_.velocity_observer_delay == 1)
    std::swap(tau_applied_, tau_applied_last_);  // acts now: the last state's; this one kept for next
  for (int i = 0; i < n_; ++i) tau_applied_[i] -= viscous_[i] * observer_.velocity()[i];
  if (opt_.velocity_observer_contact && ft && ft->status == WrenchReading::kOk && robot_.config.has_ft_sensor()) {
    // the environment's wrench on the tool, at the tip, base axes: τ_ext = Jᵀ [f; t]
    const Eigen::Matrix3d R_s = tool_.sensor_rotation(data_.tip_rotation);
    Vector6 c = tool_.contact_at_sensor(ft->wrench, R_s);
    const double f0 = opt_.velocity_observer_contact_deadband;
    const double fn = c.head<3>().norm(), tn = c.tail<3>().norm();
    c.head<3>() *= fn > f0 ? 1 - f0 / fn : 0.0;  // soft threshold: continuous, 0 below f0
    c.tail<3>() *= tn > 0.1 * f0 ? 1 - 0.1 * f0 / tn : 0.0;
    const Eigen::Vector3d t_tip = c.tail<3>() - tool_.tip_sensor.cross(c.head<3>());
    Vector6 w;
    w << R_s * c.head<3>(), R_s * t_tip;
    tau_applied_.noalias() += data_.J.transpose() * w;
  }
  accel_.noalias() = data_.M_inv * (tau_applied_ - data_.c - data_.g);
  if (stale) {
    observer_.predict(dt, accel_.data());
    stale_samples_.fetch_add(1, std::memory_order_relaxed);
  } else {
    observer_.step(dt, accel_.data(), q_.data());
    q_meas_last_ = q_;
  }
  const double* v = observer_.velocity();
  for (int i = 0; i < n_; ++i) qd_[i] = v[i];
}

/// At the cycle boundary, before any controller runs: a fallback for repeated overruns or one
/// the service thread asked for, the mailbox's command (switch, parameter, goal), a requested
/// model snapshot, and the contact-force reflex on this cycle's reading (after a switch applied
/// just now: hold computes this cycle's torque).
void Supervisor::apply_service_requests() {
  if (consecutive_overruns_ >= opt_.max_overruns && (active_ != hold_.get() || incoming_)) {
    Message m;
    m.set("overrun: %d consecutive cycles over the %.0f us deadline in ", consecutive_overruns_, opt_.deadline * 1e6);
    fall_back(m.text, (incoming_ ? incoming_ : active_)->name().c_str(), "");
  }
  PendingFallback pending = PendingFallback::kPending;
  if (pending_fallback_.compare_exchange_strong(pending, PendingFallback::kTaking, std::memory_order_acquire)) {
    fall_back(pending_reason_.text, "", "");
    pending_fallback_.store(PendingFallback::kIdle, std::memory_order_release);
  }
  apply_command();
  serve_snapshot();
  if ((active_ != hold_.get() || incoming_) && contact_reflex(fault_)) {
    fall_back("", fault_.text, "");
    reflex_tripped_.store(true, std::memory_order_release);
  }
}

/// The active controller, and during a blend the incoming one, cross-faded into out_a_; any
/// fault → hold, this cycle. False only if hold itself fails (a bad model).
bool Supervisor::run_controllers() {
  bool fell = false;
  if (!run(active_, out_a_, fault_)) {
    fall_back("", fault_.text, "");
    fell = true;
  } else if (incoming_) {
    if (!run(incoming_, out_b_, fault_)) {
      fall_back("", fault_.text, "");
      fell = true;
    } else {
      blend_elapsed_ += in_.dt;
      const double u = blend_elapsed_ / blend_time_;
      const double w = fade(u);
      out_a_.tau = (1 - w) * out_a_.tau + w * out_b_.tau;
      blend_progress_.store(std::min(u, 1.0));
      if (u >= 1) {
        Slot* old = active_;
        try {
          old->ctrl()->stop();
        } catch (...) {  // no longer in control; its output is not used
        }
        active_ = incoming_;
        incoming_ = nullptr;
        blend_progress_.store(0);
        publish_slots();
      }
    }
  }
  return !fell || run(hold_.get(), out_a_, fault_);
}

/// Torque-rate limit against the previous command, then saturation, into tau_. The change Δτ is
/// scaled as a whole (direction kept) rather than clipped per joint: Δτ = Jᵀ ΔF, so a uniform
/// scale only slows the commanded task force, where a per-joint clip would bend it into other
/// task axes and break the decoupling the task-space controllers promise.
void Supervisor::safety_shell(bool reseed) {
  const double worst = (out_a_.tau - tau_prev_).cwiseAbs().maxCoeff() / rate_step_;
  const double scale = worst > 1 ? 1 / worst : 1;
  if (worst > 1 && !reseed) rate_limited_.fetch_add(1, std::memory_order_relaxed);
  for (int i = 0; i < n_; ++i)
    tau_[i] = std::clamp(tau_prev_[i] + scale * (out_a_.tau[i] - tau_prev_[i]), -tau_limit_[i], tau_limit_[i]);
  if (!reseed) {
    const double step = (tau_ - tau_prev_).cwiseAbs().maxCoeff();
    double seen = max_step_.load(std::memory_order_relaxed);
    while (step > seen && !max_step_.compare_exchange_weak(seen, step)) {
    }
  }
  tau_prev_ = tau_;
  if (!task_space_current_) joint_space_only_cycles_.fetch_add(1, std::memory_order_relaxed);
  cycles_.fetch_add(1, std::memory_order_relaxed);
}

/// The cycle's wall time into the statistics; its CPU time against the deadline (overruns).
void Supervisor::record_statistics(Clock::time_point t_start, double cpu_start) {
  const double compute = seconds_since(t_start);  // wall: the statistics show what the cycle took
  compute_us_.push(compute * 1e6);
  // CPU: the deadline judges the controller. CPU time never exceeds wall time, so it is read (a
  // system call) only when the wall time is over the deadline.
  if (compute > opt_.deadline && thread_cpu_seconds() - cpu_start > opt_.deadline) {
    overruns_.fetch_add(1, std::memory_order_relaxed);
    ++consecutive_overruns_;
  } else {
    consecutive_overruns_ = 0;
  }
}

// ============================ service thread ============================

Reply Supervisor::post(Command& cmd) {
  mail_cmd_ = &cmd;
  mail_.store(Mail::kPosted, std::memory_order_release);
  const Clock::time_point t0 = Clock::now();
  for (;;) {
    if (mail_.load(std::memory_order_acquire) == Mail::kDone) break;
    if (seconds_since(t0) > opt_.request_timeout) {
      Mail expected = Mail::kPosted;
      if (mail_.compare_exchange_strong(expected, Mail::kIdle))
        return {false, "no control cycle ran within " + std::to_string(opt_.request_timeout) +
                           " s (is the joint state arriving?)"};
    }
    if (wait_hook_)
      wait_hook_();
    else
      std::this_thread::sleep_for(std::chrono::microseconds(100));
  }
  mail_.store(Mail::kIdle);
  return {cmd.ok, cmd.message.text, cmd.cycle, cmd.utime};
}

bool Supervisor::take_snapshot(Message& why) {
  snap_.store(Snapshot::kRequested, std::memory_order_release);
  const Clock::time_point t0 = Clock::now();
  while (snap_.load(std::memory_order_acquire) != Snapshot::kReady) {
    if (seconds_since(t0) > opt_.request_timeout) {
      Snapshot expected = Snapshot::kRequested;
      if (snap_.compare_exchange_strong(expected, Snapshot::kIdle)) {
        why.set("no joint state within %.1f s: cannot start a controller at the measured pose", opt_.request_timeout);
        return false;
      }
    }
    if (wait_hook_)
      wait_hook_();
    else
      std::this_thread::sleep_for(std::chrono::microseconds(100));
  }
  return true;
}

std::shared_ptr<Supervisor::Slot> Supervisor::find(const std::string& name) const {
  auto it = slots_.find(name);
  return it == slots_.end() ? nullptr : it->second;
}

bool Supervisor::in_use(const Slot* s) const {
  const Slot* inc = incoming_pub_.load();  // incoming first: see publish_slots()
  const Slot* act = active_pub_.load();
  return s == inc || s == act;
}

std::string Supervisor::needs_unmet(const Slot& s) const {
  const uint32_t needs = s.loaded.info.needs;
  if ((needs & kNeedFtSensor) && !robot_.config.has_ft_sensor())
    return s.name() + " needs a wrist F/T sensor, robot '" + robot_.config.name +
           "' has none (robot.yaml sensor_frame)";
  if ((needs & kNeedRedundant) && !(n_ > model_->task_dim()))
    return s.name() + " needs a redundant arm (n > m), robot '" + robot_.config.name +
           "' has n = " + std::to_string(n_) + ", m = " + std::to_string(model_->task_dim());
  return "";
}

std::string Supervisor::unavailable_text(const Slot& s) const {
  return s.name() + " cannot run on robot '" + robot_.config.name + "': " + s.unavailable;
}

Reply Supervisor::load(const fs::path& file) {
  LoadedController loaded;
  try {
    loaded = loader_->load(file, context());
  } catch (const ConfigureRefused& e) {
    // Listed as unavailable (unless a usable one of that name is loaded), with the reason.
    auto known = find(e.info.name);
    if (!known || !known->unavailable.empty()) {
      auto slot = std::make_shared<Slot>();
      slot->loaded.info = e.info;
      slot->path = fs::absolute(file).string();
      slot->unavailable = e.reason;
      for (const auto& p : slot->loaded.info.params) slot->params.push_back(p.default_value);
      slots_[e.info.name] = slot;
      return {false, "plugin '" + file.string() + "': " + unavailable_text(*slot) + " (listed as unavailable)"};
    }
    return {false, e.what()};
  } catch (const PluginLoadError& e) {
    return {false, e.what()};
  }
  const std::string name = loaded.info.name;
  if (auto known = find(name); known && !known->unavailable.empty()) slots_.erase(name);  // now it can run
  if (find(name))
    return {false, "plugin '" + file.string() + "': a controller named '" + name + "' is already loaded (from " +
                       find(name)->path + "); use reload " + name};
  auto slot = std::make_shared<Slot>();
  slot->loaded = std::move(loaded);
  slot->path = fs::absolute(file).string();
  for (const auto& p : slot->loaded.info.params) slot->params.push_back(p.default_value);
  slots_[name] = slot;
  return {true, "loaded " + name + " " + slot->loaded.info.version + " from " + slot->path};
}

Reply Supervisor::unload(const std::string& name) {
  auto slot = find(name);
  if (!slot) return {false, "no controller named '" + name + "' is loaded"};
  if (slot == hold_) return {false, "hold is built in and cannot be unloaded"};
  if (!slot->unavailable.empty()) {
    slots_.erase(name);
    return {true, "unloaded " + name + " (it was unavailable)"};
  }
  if (in_use(slot.get())) return {false, name + " is in control: switch away first"};
  slots_.erase(name);
  retired_.push_back(slot);
  collect_garbage();
  return {true, "unloaded " + name};
}

Reply Supervisor::start_and_switch(const std::shared_ptr<Slot>& slot, double blend_time) {
  if (blend_time < 0) blend_time = opt_.default_blend_time;
  if (!std::isfinite(blend_time) || blend_time > 60)
    return {false, "blend time " + std::to_string(blend_time) + " s: expected 0..60 s"};
  if (const Slot* inc = incoming_pub_.load()) return {false, "a switch to " + inc->name() + " is in progress"};
  if (slot.get() == active_pub_.load()) return {true, slot->name() + " is already active"};
  if (slot != hold_) {  // off the control path, at the newest state (hold starts in-cycle)
    Message why;
    if (!take_snapshot(why)) return {false, why.text};
    snap_in_.params = slot->params;
    try {
      slot->ctrl()->start(snap_in_);
    } catch (const std::exception& e) {
      snap_.store(Snapshot::kIdle);
      return {false, "start() of " + slot->name() + " threw: " + e.what()};
    }
    snap_.store(Snapshot::kIdle);
  }
  Command cmd;
  cmd.kind = Command::kSwitch;
  cmd.target = slot.get();
  cmd.blend_time = blend_time;
  Reply r = post(cmd);
  if (r.ok && r.message.empty()) {
    r.message = "switching to " + slot->name() + " (generation " + std::to_string(slot->generation) + "), blend " +
                std::to_string(static_cast<int>(std::lround(blend_time * 1000))) + " ms";
    if (slot != hold_) last_reason_.clear();
  }
  return r;
}

Reply Supervisor::switch_to(const std::string& name, double blend_time) {
  auto slot = find(name);
  if (!slot) {
    std::string known;
    for (const auto& [k, v] : slots_) known += (known.empty() ? "" : ", ") + k;
    return {false, "no controller named '" + name + "' (loaded: " + known + ")"};
  }
  if (!slot->unavailable.empty()) return {false, "refused: " + unavailable_text(*slot)};
  if (const std::string why = needs_unmet(*slot); !why.empty()) return {false, "refused: " + why};
  if (slot != hold_ && reflex_tripped())
    return {false,
            "refused: the contact-force reflex tripped (" + status().fallback_reason + "); enable again, then switch"};
  return start_and_switch(slot, blend_time);
}

Reply Supervisor::reload(const std::string& name, double blend_time) {
  auto old = find(name);
  if (!old) return {false, "no controller named '" + name + "' is loaded"};
  if (old == hold_) return {false, "hold is built in: nothing to reload"};
  if (!old->unavailable.empty()) return load(old->path);  // perhaps rebuilt to support this robot
  if (old.get() == incoming_pub_.load()) return {false, "a switch to " + name + " is in progress"};
  LoadedController loaded;
  try {
    loaded = loader_->load(old->loaded.library->source(), context());
  } catch (const PluginLoadError& e) {
    return {false,
            std::string(e.what()) + "; " + name + " generation " + std::to_string(old->generation) + " stays in force"};
  }
  if (loaded.info.name != name)
    return {false, "reload of " + name + ": the library now declares '" + loaded.info.name + "'"};
  auto slot = std::make_shared<Slot>();
  slot->loaded = std::move(loaded);
  slot->path = old->path;
  slot->generation = old->generation + 1;
  for (const auto& p : slot->loaded.info.params) {
    double v = p.default_value;
    for (size_t i = 0; i < old->loaded.info.params.size(); ++i)
      if (old->loaded.info.params[i].name == p.name && old->params[i] >= p.min_value && old->params[i] <= p.max_value)
        v = old->params[i];
    slot->params.push_back(v);
  }
  const bool was_active = old.get() == active_pub_.load();
  if (was_active) {
    if (const std::string why = needs_unmet(*slot); !why.empty()) return {false, "refused: " + why};
    Reply r = start_and_switch(slot, blend_time);
    if (!r.ok) return r;
  }
  slots_[name] = slot;
  retired_.push_back(old);
  collect_garbage();
  return {true, "reloaded " + name + " " + slot->loaded.info.version + " (generation " +
                    std::to_string(slot->generation) + ")" + (was_active ? ", switching to it" : "")};
}

Reply Supervisor::set_param(const std::string& name, const std::string& key, double value) {
  auto slot = find(name);
  if (!slot) return {false, "no controller named '" + name + "' is loaded"};
  if (!slot->unavailable.empty()) return {false, "refused: " + unavailable_text(*slot)};
  const auto& params = slot->loaded.info.params;
  int index = -1;
  std::string keys;
  for (size_t i = 0; i < params.size(); ++i) {
    if (params[i].name == key) index = static_cast<int>(i);
    keys += (keys.empty() ? "" : ", ") + params[i].name;
  }
  if (index < 0) return {false, name + " has no parameter '" + key + "' (parameters: " + keys + ")"};
  const ParamSpec& p = params[index];
  if (!std::isfinite(value) || value < p.min_value || value > p.max_value) {
    char buf[256];
    const std::string unit = p.unit == "1" ? "" : " " + p.unit;
    std::snprintf(buf, sizeof buf, "%s.%s = %g refused: outside the bounds [%g, %g]%s; %g stays in force", name.c_str(),
                  key.c_str(), value, p.min_value, p.max_value, unit.c_str(), slot->params[index]);
    return {false, buf};
  }
  char buf[256];
  std::snprintf(buf, sizeof buf, "%s.%s = %g %s", name.c_str(), key.c_str(), value, p.unit.c_str());
  std::vector<double> values = slot->params;
  values[index] = value;
  Reply r{true, buf};
  if (!in_use(slot.get())) {  // only this thread hands slots to the control thread
    slot->params[index] = value;
  } else {
    Command cmd;
    cmd.kind = Command::kSetParam;
    cmd.target = slot.get();
    cmd.param_index = index;
    cmd.param_value = value;
    r = post(cmd);
    if (r.ok) r.message = buf;
  }
  if (r.ok)
    if (const std::string w = damping_warning(probe_damping(*slot, values), opt_.period, "at the measured pose");
        !w.empty())
      r.message += "; warning: " + w;
  return r;
}

JointDamping Supervisor::probe_damping(const Slot& slot, const std::vector<double>& params) {
  // A second instance of the controller, from its library, on a model of this thread's: the one
  // that may be in charge is never probed. No joint state yet (no cycle run): nothing to measure.
  if (!slot.loaded.library || cycles_.load() == 0) return {};
  try {
    LoadedController probe = loader_->load(slot.loaded.library->source(), context());
    Message why;
    if (!take_snapshot(why)) return {};
    ControlInput in = snap_in_;
    VectorN tau_meas = snap_tau_meas_;
    WrenchReading ft = snap_ft_;
    const VectorN q = snap_data_.q;
    snap_.store(Snapshot::kIdle);
    if (!probe_model_) probe_model_ = std::make_unique<Model>(robot_);
    ModelData d = probe_model_->make_data();
    probe_model_->compute(q, VectorN::Zero(n_), d);
    in.model = &d;
    in.torque_measured = &tau_meas;
    in.ft = &ft;
    in.params = params;
    probe.controller->start(in);
    const JointDamping r = measure_joint_damping(*probe.controller, *probe_model_, q, in, d);
    probe.controller->stop();
    return r;
  } catch (const std::exception&) {
    return {};  // advice only: the value is set either way
  }
}

bool setpoint_fits(const Setpoint& sp, std::string& why) {
  if (sp.num_values >= 0 && sp.num_values <= Setpoint::kMaxValues) return true;
  why = "set-point has " + std::to_string(sp.num_values) + " values, at most " + std::to_string(Setpoint::kMaxValues);
  return false;
}

Reply Supervisor::set_goal(const Setpoint& sp) {
  if (std::string why; !setpoint_fits(sp, why)) return {false, why};
  Command cmd;
  cmd.kind = Command::kGoal;
  cmd.setpoint = sp;
  Reply r = post(cmd);
  if (cmd.target) {
    const std::string who = cmd.target->name();
    r.message = r.ok ? "goal accepted by " + who + (r.message.empty() ? "" : ": " + r.message)
                     : who + " refused the goal: " + r.message;
  }
  return r;
}

Reply Supervisor::fallback(const std::string& reason) {
  last_reason_ = reason;
  PendingFallback expected = PendingFallback::kIdle;
  if (!pending_fallback_.compare_exchange_strong(expected, PendingFallback::kWriting))
    return {true, "a fallback is already pending"};
  pending_reason_.set("%s", reason.c_str());
  pending_fallback_.store(PendingFallback::kPending, std::memory_order_release);
  return {true, "hold takes over at the next cycle: " + reason};
}

void Supervisor::collect_garbage() {
  for (auto it = retired_.begin(); it != retired_.end();) {
    if (in_use(it->get()))
      ++it;
    else
      it = retired_.erase(it);  // controller destroyed, then its library unmapped
  }
}

Status Supervisor::status() {
  collect_garbage();
  Status st;
  const Slot* inc = incoming_pub_.load();
  const Slot* act = active_pub_.load();
  st.active = act ? act->name() : "";
  st.blending_to = inc ? inc->name() : "";
  st.blend_progress = inc ? blend_progress_.load() : 0;
  if (const Message* m = reason_.take()) last_reason_ = m->text;
  st.fallback_reason = last_reason_;
  for (const auto& [name, s] : slots_) {
    PluginStatus p;
    p.name = name;
    p.version = s->loaded.info.version;
    p.path = s->path;
    p.needs = needs_text(s->loaded.info.needs);
    p.generation = s->generation;
    p.unavailable = s->unavailable;
    for (size_t i = 0; i < s->loaded.info.params.size(); ++i)
      p.params.push_back({s->loaded.info.params[i], s->params[i]});
    st.plugins.push_back(std::move(p));
  }
  st.cycles = cycles_.load();
  st.overruns = overruns_.load();
  st.fallbacks = fallbacks_.load();
  st.rate_limited_cycles = rate_limited_.load();
  st.fallback_cycle = fallback_cycle_.load();
  st.compute_us = compute_us_.take();
  st.max_torque_step = max_step_.exchange(0);
  return st;
}

}  // namespace torquelab::supervisor
