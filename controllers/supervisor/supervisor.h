// The supervisor core (docs/architecture.md §4): controller registry, switching with a cross-fade,
// torque-rate limit, fallback to `hold`, the contact-force reflex, parameters and goals
// applied at cycle boundaries, statistics.
//
// Contact-force reflex (robot.yaml ft_limits): in the cycle whose F/T reading has a contact
// wrench (tool weight removed, sensor frame) beyond a per-axis limit, or reports saturation or a
// fault while a controller that needs the sensor is in control, `hold` takes over in that same
// cycle and the fallback reason names the axis, the value and the limit. Switching away from
// hold is then refused until the arm is enabled again (reflex_tripped(), clear_reflex()). No LCM, no YAML, no JSON: the transport (lcm_node.h) and tests drive it.
//
// Threads. Exactly two callers:
//   - the control thread calls cycle() once per joint state. cycle() allocates nothing,
//     takes no lock and never blocks; plugin exceptions are caught inside it.
//   - one service thread calls everything else (load, switch, reload, set_param, goal,
//     status, collect_garbage). These may allocate, load libraries and configure/start
//     controllers; what must reach the control thread is posted in a one-slot mailbox that
//     cycle() applies at its start, and the service call waits (bounded) for the answer.
//     What comes back: counters in atomics, the newest fallback reason through a LatestValue
//     (triple buffer: the control thread never writes the text status() is reading).
#pragma once

#include <atomic>
#include <chrono>
#include <filesystem>
#include <functional>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "controllers/controller.h"
#include "controllers/damping_probe.h"
#include "controllers/plugin_loader.h"
#include "controllers/supervisor/hold.h"
#include "controllers/supervisor/latest_value.h"
#include "controllers/supervisor/model_velocity_observer.h"
#include "controllers/supervisor/stats.h"
#include "controllers/build_flavour.h"
#include "model/tool_load.h"

namespace torquelab::supervisor {

// The default compute budget is 5x in a sanitizer build (build_flavour.h), so the overrun rule
// judges a controller at that build's own speed (measured: under ASan hybrid_force_position's first
// cycles after a switch took over 500 us of CPU). Release: 500 us.
using torquelab::kBuildSlowdown;

struct Options {
  double period = 1e-3;                       // s, nominal control period (first cycle's dt; rate-limit step)
  double torque_rate_limit = -1;              // N·m/s per joint; < 0 = robot.yaml torque_rate_limit
  double default_blend_time = 0.2;            // s, cross-fade when a request asks for the default
  double deadline = 0.5e-3 * kBuildSlowdown;  // s, compute-time budget of one cycle, in the control thread's
                                              // own CPU time (CLOCK_THREAD_CPUTIME_ID): a controller that
                                              // computes too long is a fault, a thread preempted by other
                                              // processes is not (hold would not help a starved process)
  int max_overruns = 3;                       // consecutive cycles over the deadline → hold
  double request_timeout = 1.0;               // s, how long a service call waits for the control thread
  std::filesystem::path private_dir;          // plugin copies; "" = /tmp/torquelab-plugins-<pid>
  // The controllers' joint velocity (robot.yaml velocity_estimate, docs/velocity.md). The
  // supervisor's main() fills both from the robot file; a bare Options passes the HAL's q̇ on.
  //   kHal: q̇ as the HAL publishes it; kObserver: the model-based observer's estimate
  //   (model_velocity_observer.h) with error poles at velocity_observer_hz; kAuto: the observer
  //   once set_hal_velocity_is_count_difference(true) says the HAL's q̇ is a count difference.
  VelocityEstimate::Source velocity_source = VelocityEstimate::Source::kHal;
  double velocity_observer_hz = 20;
  // Cycles between the torque_applied a state reports and the step it first acts on in the
  // plant that produced the next position (0 or 1; the CAN path applies a command at the SYNC
  // after the one whose positions it answered: 1).
  int velocity_observer_delay = 1;
  // The joints' viscous friction in the observer's prediction, N·m·s/rad (< 0 = robot.yaml
  // viscous_friction, the controllers' model of it). On the iiwa14 model joint 7's M⁻¹ is ~866
  // 1/(kg·m²): 0.5 N·m·s/rad is a 2.3 ms time constant there, far too fast for the disturbance
  // state to learn, so the observer must predict it.
  double velocity_observer_viscous = -1;
  // The contact wrench the F/T sensor measures (tool weight removed) through Jᵀ in the
  // prediction (robots with a sensor; a reading that is not ok is left out).
  bool velocity_observer_contact = true;
  // N (torque axes 0.1 × this, N·m): that wrench is soft-thresholded first, f · max(0, 1 − f0/|f|)
  // (robot.yaml velocity_estimate.contact_deadband): in free space the sensor's noise is no
  // contact. Without it 0.1 N of white F/T noise made the null-space phase of the demo rough
  // (p99 |Δτ| 0.18 N·m on joint 1, 0.003 without the noise).
  double velocity_observer_contact_deadband = 1.0;
  // The model's task-space part (Λ, J̄, μ, p, Nᵀ, σ_min) every cycle, even while only
  // controllers declaring kJointSpaceModelOnly run (joint_pd, hold), which skip it by default.
  bool full_model_every_cycle = false;
};

/// `o` with the robot file's velocity estimate (velocity_estimate: source, observer_hz,
/// contact_deadband): what torquelab-supervisor runs unless its command line says otherwise.
inline Options with_robot_velocity_estimate(Options o, const RobotDescription& robot) {
  o.velocity_source = robot.config.velocity_estimate.source;
  o.velocity_observer_hz = robot.config.velocity_estimate.observer_hz;
  o.velocity_observer_contact_deadband = robot.config.velocity_estimate.contact_deadband;
  return o;
}

/// One joint state, as plain arrays of num_joints entries.
struct JointStateView {
  int64_t utime = 0;  // µs, HAL clock
  int64_t seq = 0;
  int num_joints = 0;
  const double* position = nullptr;         // rad
  const double* velocity = nullptr;         // rad/s
  const double* torque_measured = nullptr;  // N·m
  const double* torque_applied = nullptr;   // N·m (rate-limit seed when reseeding)
};

/// Result of a service request: ok, or refused with a message that says why.
struct Reply {
  bool ok = false;
  std::string message;
  int64_t cycle = -1;  // control cycle at whose start it took effect (-1: not via the cycle)
  int64_t utime = -1;  // µs, that cycle's state time (joint_state_t.utime)
};

struct ParamStatus {
  ParamSpec spec;
  double value = 0;
};
struct PluginStatus {
  std::string name, version, path, needs;
  int generation = 0;
  std::vector<ParamStatus> params;
  std::string unavailable;  // "" = can run; else why not on this robot (configure refused)
};
struct Status {
  std::string active, blending_to, fallback_reason;
  double blend_progress = 0;
  std::vector<PluginStatus> plugins;
  int64_t cycles = 0, overruns = 0, fallbacks = 0;
  int64_t rate_limited_cycles = 0;  // cycles in which the torque-rate limit scaled the step down
  int64_t fallback_cycle = -1;      // cycle in which hold last took over after a fault
  Summary compute_us;               // per-cycle compute time since the last status()
  double max_torque_step = 0;       // N·m, largest per-cycle |Δτ| since the last status()
};

enum class CycleResult {
  kOk,        // torque() holds a finite, rate-limited command
  kBadState,  // wrong joint count or non-finite state: nothing to publish
};

/// The one check of a set-point's size before any controller sees it (Supervisor::set_goal, and
/// whoever hands a plugin a goal directly): at most Setpoint::kMaxValues values. False with the
/// reason in `why`.
bool setpoint_fits(const Setpoint& sp, std::string& why);

class Supervisor {
 public:
  Supervisor(const RobotDescription& robot, Options options = {});
  ~Supervisor();
  Supervisor(const Supervisor&) = delete;
  Supervisor& operator=(const Supervisor&) = delete;

  // ---- control thread ----
  /// One control cycle. `reseed` = the previous command was not applied (not commanding):
  /// the rate limit then starts from the state's torque_applied. Allocation-free.
  CycleResult cycle(const JointStateView& state, const WrenchReading* ft, bool reseed);
  /// The command of the last kOk cycle (n entries).
  const VectorN& torque() const { return tau_; }
  /// The q̇ the controllers saw in the last cycle (the HAL's, or the velocity observer's).
  const VectorN& velocity_in_use() const { return qd_; }
  /// Any thread: what the HAL's q̇ is (its status's backend: "can" = the difference of encoder
  /// counts over a SYNC interval). With velocity_source kAuto, true puts the observer in.
  void set_hal_velocity_is_count_difference(bool yes) { hal_counts_.store(yes, std::memory_order_relaxed); }
  /// What the controllers' q̇ is with the HAL's q̇ of that kind, in words (for the log).
  std::string velocity_source_text(bool hal_counts) const;
  /// Whether the last cycle's q̇ was the observer's.
  bool velocity_observer_in_use() const { return observer_on_; }
  /// States the observer only predicted through: their position was the last sample again.
  int64_t stale_samples() const { return stale_samples_.load(std::memory_order_relaxed); }
  /// rad: a joint the estimate moves more than this over a step must show a new count.
  static constexpr double kStaleSampleMotion = 1e-5;

  // ---- service thread ----
  /// What a service call does while it waits for the control cycle to take its request (by
  /// default: sleep 100 µs). One thread for the whole process (`torquelab experiment
  /// --in-process`): the hook runs the cycle, stepping the HAL for a state if need be.
  void set_wait_hook(std::function<void()> hook) { wait_hook_ = std::move(hook); }
  /// Loads a plugin library and configures its controller (not yet active). A controller whose
  /// configure() refuses this robot is refused with its reason and stays listed as unavailable
  /// (status, switch and a later load answer with that reason; reload tries again).
  Reply load(const std::filesystem::path& file);
  Reply unload(const std::string& name);
  /// Starts `name` at the newest state and cross-fades to it over `blend_time` (< 0 = default).
  Reply switch_to(const std::string& name, double blend_time);
  /// Loads a fresh copy of `name`'s library as a new generation and switches to it if `name`
  /// is active (else it replaces the idle instance). Parameter values carry over.
  Reply reload(const std::string& name, double blend_time);
  Reply set_param(const std::string& name, const std::string& key, double value);
  /// Hands a set-point to the controller in charge (the incoming one during a blend).
  Reply set_goal(const Setpoint& sp);
  /// Makes `hold` take over at the next cycle (no blend) at the pose then, with `reason` in the
  /// status. Does not wait (works while no state arrives, e.g. when the state went stale).
  Reply fallback(const std::string& reason);
  /// Whether the contact-force reflex tripped since the last clear_reflex(); its reason.
  bool reflex_tripped() const { return reflex_tripped_.load(std::memory_order_acquire); }
  /// Re-arms switching after a reflex trip (the transport calls it after a successful ENABLE).
  void clear_reflex() { reflex_tripped_.store(false, std::memory_order_release); }
  /// Destroys retired controllers the control thread no longer uses (unloading libraries).
  void collect_garbage();
  Status status();

  const RobotDescription& robot() const { return robot_; }
  int num_joints() const { return n_; }
  const Options& options() const { return opt_; }
  /// Joint state received yet (at least one cycle ran).
  bool running() const { return cycles_.load() > 0; }
  /// Cycles that computed the model's joint-space part alone (every controller running declared
  /// kJointSpaceModelOnly, Options::full_model_every_cycle off).
  int64_t joint_space_only_cycles() const { return joint_space_only_cycles_.load(std::memory_order_relaxed); }

 private:
  struct Slot {
    LoadedController loaded;     // library (null for hold) + controller + info
    std::vector<double> params;  // values in force, info.params order
    std::string path;
    int generation = 1;
    std::string unavailable;  // configure() refused the robot: listed, never run (no controller)
    Controller* ctrl() const { return loaded.controller.get(); }
    const std::string& name() const { return loaded.info.name; }
  };
  struct Command {
    enum Kind { kSwitch, kSetParam, kGoal } kind = kSwitch;
    Slot* target = nullptr;
    double blend_time = 0;
    int param_index = 0;
    double param_value = 0;
    Setpoint setpoint;
    bool ok = false;
    int64_t cycle = -1;
    int64_t utime = -1;
    Message message;
  };
  // The service thread's one-slot mailbox to the control thread (post → apply_command):
  // kIdle → kPosted (service) → kDone (control, at a cycle boundary) → kIdle (service); a post the
  // control thread did not pick up in time goes back kPosted → kIdle (compare-exchange: either the
  // cycle took it or the timeout did, never both).
  enum class Mail : uint8_t { kIdle, kPosted, kDone };
  // A fallback requested from the service thread (fallback()): kIdle → kWriting (its reason being
  // written) → kPending → kTaking (the control thread falls back) → kIdle.
  enum class PendingFallback : uint8_t { kIdle, kWriting, kPending, kTaking };
  // The model snapshot a switch starts the incoming controller from (take_snapshot):
  // kIdle → kRequested (service) → kReady (control, serve_snapshot) → kIdle (service).
  enum class Snapshot : uint8_t { kIdle, kRequested, kReady };

  // control thread: the stages of cycle()
  bool take_input(const JointStateView& s, const WrenchReading* ft, bool reseed);
  void estimate_velocity(const JointStateView& s, const WrenchReading* ft, double dt, bool restart);
  void apply_service_requests();
  bool run_controllers();
  void safety_shell(bool reseed);
  void record_statistics(std::chrono::steady_clock::time_point t_start, double cpu_start);
  // and their parts
  void apply_command();
  bool run(Slot* slot, ControlOutput& out, Message& why);
  void fall_back(const char* fmt_reason, const char* name, const char* detail);
  bool contact_reflex(Message& why) const;
  void publish_slots();
  void serve_snapshot();

  // service thread
  ControllerContext context() const;
  Reply post(Command& cmd);
  bool take_snapshot(Message& why);
  std::shared_ptr<Slot> find(const std::string& name) const;
  bool in_use(const Slot* s) const;
  std::string needs_unmet(const Slot& s) const;
  std::string unavailable_text(const Slot& s) const;
  Reply start_and_switch(const std::shared_ptr<Slot>& slot, double blend_time);
  JointDamping probe_damping(const Slot& slot, const std::vector<double>& params);

  RobotDescription robot_;
  Options opt_;
  int n_;
  double rate_step_;  // N·m per cycle
  VectorN tau_limit_;
  std::unique_ptr<Model> model_;
  std::unique_ptr<PluginLoader> loader_;
  std::unique_ptr<Model> probe_model_;  // service thread: probe_damping's
  ToolLoad tool_;                       // the tool's weight on the sensor (reflex compensation)

  // control-thread state
  ModelData data_;
  VectorN tau_meas_, q_, qd_, tau_, tau_prev_, tau_a_, tau_b_;
  ModelVelocityObserver observer_;  // off unless opt_.velocity_observer_hz > 0
  VectorN accel_, tau_applied_;     // the observer's model acceleration and the torque behind it
  VectorN q_meas_last_;             // the last position the observer was corrected with
  std::atomic<int64_t> stale_samples_{0};  // states whose position was the last one again (predicted only)
  VectorN tau_applied_last_;        // the previous state's torque_applied (velocity_observer_delay 1)
  VectorN viscous_;                 // N·m·s/rad per joint, the observer's friction model
  std::atomic<bool> hal_counts_{false};
  bool observer_on_ = false;  // control thread: the observer fed the last cycle
  ControlOutput out_a_, out_b_;
  ControlInput in_;
  WrenchReading no_ft_;
  int64_t last_utime_ = 0;
  bool first_cycle_ = true;
  Slot* active_ = nullptr;
  Slot* incoming_ = nullptr;
  // data_'s task-space part is this cycle's (else only its joint-space part is: every
  // controller running declared kJointSpaceModelOnly).
  bool task_space_current_ = false;
  bool task_space_needed() const;
  void ensure_task_space();
  double blend_time_ = 0, blend_elapsed_ = 0;
  int consecutive_overruns_ = 0;
  Message fault_;

  // shared (atomics + mailbox)
  std::atomic<Slot*> active_pub_{nullptr}, incoming_pub_{nullptr};
  std::atomic<double> blend_progress_{0};
  std::atomic<int64_t> joint_space_only_cycles_{0};
  std::atomic<int64_t> cycles_{0}, overruns_{0}, fallbacks_{0}, fallback_cycle_{-1}, rate_limited_{0};
  std::atomic<double> max_step_{0};
  std::atomic<bool> reflex_tripped_{false};
  std::atomic<Mail> mail_{Mail::kIdle};
  std::function<void()> wait_hook_;  // set_wait_hook
  Command* mail_cmd_ = nullptr;
  LatestValue<Message> reason_;  // the newest fallback reason, control → service thread
  std::atomic<PendingFallback> pending_fallback_{PendingFallback::kIdle};
  Message pending_reason_;
  std::atomic<Snapshot> snap_{Snapshot::kIdle};
  ModelData snap_data_;
  VectorN snap_tau_meas_;
  WrenchReading snap_ft_;
  ControlInput snap_in_;
  SampleWindow compute_us_;

  // service-thread state
  std::shared_ptr<Slot> hold_;
  std::map<std::string, std::shared_ptr<Slot>> slots_;  // newest generation per name, hold included
  std::vector<std::shared_ptr<Slot>> retired_;          // older generations, freed when unused
  std::string last_reason_;
};

}  // namespace torquelab::supervisor
