#include "controllers/supervisor/lcm_node.h"

#include <poll.h>
#include <pthread.h>
#include <sched.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <condition_variable>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <deque>
#include <functional>
#include <lcm/lcm-cpp.hpp>
#include <mutex>
#include <optional>
#include <stdexcept>
#include <thread>

#include "controllers/supervisor/lease_client.h"
#include "controllers/supervisor/messages.h"
#include "controllers/supervisor/rival_owner.h"
#include "controllers/supervisor/stale_watch.h"
#include "controllers/supervisor/status_encoder.h"
#include "lcmtypes/channels.h"
#include "lcmtypes/owner.h"
#include "torquelab/hal_request_t.hpp"
#include "torquelab/hal_status_t.hpp"
#include "torquelab/joint_command_t.hpp"
#include "torquelab/joint_state_t.hpp"
#include "torquelab/setpoint_t.hpp"
#include "torquelab/supervisor_request_t.hpp"
#include "torquelab/supervisor_status_t.hpp"
#include "torquelab/wrench_t.hpp"

namespace torquelab::supervisor {
namespace {
using Clock = std::chrono::steady_clock;

int64_t wall_us() {
  return std::chrono::duration_cast<std::chrono::microseconds>(std::chrono::system_clock::now().time_since_epoch())
      .count();
}

void make_lcm(std::optional<lcm::LCM>& l, const std::string& url) {
  l.emplace(url);
  if (!l->good()) throw std::runtime_error("cannot initialise LCM at '" + (url.empty() ? "default" : url) + "'");
}

}  // namespace

struct Node::Impl {
  Impl(Supervisor& c, NodeOptions o) : core(c), opt(std::move(o)) {}
  Supervisor& core;
  NodeOptions opt;
  owner::Identity id = owner::make_identity();  // in <P>_SUPERVISOR_STATUS

  // shared between the two threads
  std::atomic<bool> commanding{false};
  std::atomic<int64_t> lease{0};
  std::atomic<int64_t> last_state_ns{0};  // steady clock of the newest state received, 0 = never
  std::atomic<int64_t> published{0};
  SampleWindow latency_us;

  // Service messages, received by the control thread's LCM and handed over raw: the service
  // thread decodes and acts on them. (One receiving LCM per process: LCM 1.3 runs a receive
  // thread per subscribed instance, and every instance wakes for every message on the group,
  // so a second receiver would wake twice more per joint state and compete with the cycle.)
  enum class Inbound { Request, Setpoint, HalStatus, SupervisorStatus };
  struct Raw {
    Inbound kind;
    std::vector<uint8_t> data;
  };
  std::mutex inbox_mu;
  std::condition_variable inbox_cv;
  std::deque<Raw> inbox;
  void to_service(Inbound k, const lcm::ReceiveBuffer* rb) {
    const auto* b = static_cast<const uint8_t*>(rb->data);
    {
      std::lock_guard<std::mutex> l(inbox_mu);
      inbox.push_back(Raw{k, std::vector<uint8_t>(b, b + rb->data_size)});
    }
    inbox_cv.notify_one();
  }
  void on_request_raw(const lcm::ReceiveBuffer* rb, const std::string&) { to_service(Inbound::Request, rb); }
  void on_setpoint_raw(const lcm::ReceiveBuffer* rb, const std::string&) { to_service(Inbound::Setpoint, rb); }
  void on_hal_raw(const lcm::ReceiveBuffer* rb, const std::string&) { to_service(Inbound::HalStatus, rb); }
  // Our own status comes back from LCM: told apart by its instance id, not decoded.
  void on_supervisor_raw(const lcm::ReceiveBuffer* rb, const std::string&) {
    if (owner::peek_instance<supervisor_status_t>(rb->data, rb->data_size) == id.instance) return;
    to_service(Inbound::SupervisorStatus, rb);
  }

  // The process's clock (ns): steady; cooperative (Node::attach), the HAL's simulated time. The
  // latency measurement stays on the steady clock (it measures this host's compute).
  std::function<int64_t()> clock_ns = [] { return Clock::now().time_since_epoch().count(); };
  std::function<bool()> pump;  // cooperative: lets the HAL answer while a request waits for it

  // ---- control thread ----
  std::optional<lcm::LCM> ctl_own;
  lcm::LCM* ctl = nullptr;
  // Set once the control thread has subscribed (LCM's UDP socket joins the group at the first
  // subscribe): the service thread publishes no status before, because a client takes the first
  // status as "the supervisor is up" and sends its request at once. Before this, a request sent
  // in that window was never received and the client waited out its timeout (seen in CI's TSan
  // stage, where the control thread started late: a sweep run's --param got no reply in 25 s).
  std::mutex listening_mu;
  std::condition_variable listening_cv;
  bool listening = false;
  joint_state_t state_msg;
  wrench_t ft_msg;
  WrenchReading ft;
  bool have_state = false, have_ft = false;
  Clock::time_point state_received;
  int64_t state_received_ns = 0;  // clock_ns()
  joint_command_t cmd_msg;
  std::vector<uint8_t> cmd_buf;
  std::string cmd_channel;
  bool commanded_last = false;
  int8_t prev_hal_state = hal_status_t::STATE_DISABLED;  // hal_state of the previous state handled
  bool heard_backend = false, hal_counts = false;        // the HAL status's backend, once heard (on_hal)

  // Control-thread decode failures: counted here, named by the service thread (no strings on
  // the control path).
  std::atomic<int64_t> bad_state{0}, bad_ft{0};
  std::atomic<int> bad_state_size{0}, bad_ft_size{0};
  std::atomic<int64_t> bad_content{0};  // decoded, but wrong joint count or non-finite
  std::atomic<int> bad_content_joints{0};
  joint_state_t state_scratch;  // decoded into first: a bad message never touches state_msg
  wrench_t ft_scratch;
  void on_state(const lcm::ReceiveBuffer* rb, const std::string&) {
    if (state_scratch.decode(rb->data, 0, rb->data_size) != static_cast<int>(rb->data_size)) {
      bad_state_size.store(static_cast<int>(rb->data_size));
      bad_state.fetch_add(1);
      return;
    }
    if (!state_fits(state_scratch, core.num_joints())) {  // never displaces the newest good state
      bad_content_joints.store(state_scratch.num_joints);
      bad_content.fetch_add(1);
      return;
    }
    std::swap(state_msg, state_scratch);  // vectors swap their buffers: no allocation
    have_state = true;
    state_received = Clock::now();
    state_received_ns = clock_ns();
  }
  void on_ft(const lcm::ReceiveBuffer* rb, const std::string&) {
    if (ft_scratch.decode(rb->data, 0, rb->data_size) != static_cast<int>(rb->data_size)) {
      bad_ft_size.store(static_cast<int>(rb->data_size));
      bad_ft.fetch_add(1);
      return;
    }
    std::swap(ft_msg, ft_scratch);
    have_ft = true;
  }

  void control_setup() {
    const int n = core.num_joints();
    cmd_msg.num_joints = n;
    cmd_msg.torque.assign(n, 0.0);
    cmd_buf.resize(cmd_msg.getEncodedSize());
    cmd_channel = channels::joint_command(opt.prefix);
    for (joint_state_t* m : {&state_msg, &state_scratch})  // decode re-uses capacity: no allocation per cycle
      for (auto* v : {&m->position, &m->velocity, &m->torque_measured, &m->torque_applied}) v->reserve(kMaxJoints);
    ft_msg.frame.reserve(64);
    ft_scratch.frame.reserve(64);
    if (opt.rt_priority > 0) {  // before the first subscribe: LCM's receive thread inherits it
      sched_param sp{};
      sp.sched_priority = opt.rt_priority;
      const int e = pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp);
      if (e != 0)
        std::fprintf(stderr,
                     "torquelab-supervisor: warning: SCHED_FIFO %d for the control thread refused (%s): "
                     "running with the default scheduler\n",
                     opt.rt_priority, std::strerror(e));
    }
    ctl->subscribe(channels::joint_state(opt.prefix), &Impl::on_state, this);
    ctl->subscribe(channels::ft(opt.prefix), &Impl::on_ft, this);
    ctl->subscribe(channels::supervisor_request(opt.prefix), &Impl::on_request_raw, this)->setQueueCapacity(1000);
    ctl->subscribe(channels::setpoint(opt.prefix), &Impl::on_setpoint_raw, this)->setQueueCapacity(1000);
    ctl->subscribe(channels::hal_status(opt.prefix), &Impl::on_hal_raw, this)->setQueueCapacity(1000);
    ctl->subscribe(channels::supervisor_status(opt.prefix), &Impl::on_supervisor_raw, this);
    {
      std::lock_guard<std::mutex> l(listening_mu);
      listening = true;
    }
    listening_cv.notify_all();
  }

  void control_loop(const std::atomic<bool>& stop) {
    control_setup();
    while (!stop.load()) {
      // Block until one message is handled (never spin on a readable descriptor: at SCHED_FIFO
      // that would starve the ordinary threads of this core); a state starts the cycle at once.
      if (!have_state && (ctl->handleTimeout(50) <= 0 || !have_state)) continue;
      control_once();
      // Then drain, off the state-to-command path: a state already queued behind this one (a
      // backlog) replaces it, so the next cycle starts from the newest.
      while (ctl->handleTimeout(0) > 0) {
      }
    }
  }

  /// One control cycle on the newest state, if one came since the last; false if none did.
  bool control_once() {
    const int n = core.num_joints();
    if (!have_state) return false;
    have_state = false;
    last_state_ns.store(state_received_ns);
    const WrenchReading* ftp = nullptr;
    if (have_ft) {
      ft = wrench_reading(ft_msg);
      ftp = &ft;
    }
    // A disabled HAL applies nothing (brakes hold the arm): the first command after enable must
    // start from gravity compensation, not ramp up from zero at the rate limit while the arm sags.
    // torque_applied is what the step *into* this state applied, under the previous state: the
    // first state published as ENABLED still carries the disabled step's zeros, while the HAL
    // engages its drives from g(q). Seeding from those zeros would ramp the arm down from 0.
    const bool applied_meaningful =
        state_msg.hal_state != hal_status_t::STATE_DISABLED && prev_hal_state != hal_status_t::STATE_DISABLED;
    prev_hal_state = state_msg.hal_state;
    const JointStateView v = state_view(state_msg, applied_meaningful);
    const bool commanding_now = commanding.load();
    const CycleResult r = core.cycle(v, ftp, !commanded_last);
    commanded_last = false;
    if (r == CycleResult::kBadState) {
      bad_content_joints.store(v.num_joints);
      bad_content.fetch_add(1);
    }
    if (r != CycleResult::kOk || !commanding_now) return true;
    const VectorN& tau = core.torque();
    cmd_msg.utime = wall_us();
    cmd_msg.state_seq = state_msg.seq;
    cmd_msg.lease = lease.load();
    for (int i = 0; i < n; ++i) cmd_msg.torque[i] = tau[i];
    cmd_msg.encode(cmd_buf.data(), 0, static_cast<int>(cmd_buf.size()));
    ctl->publish(cmd_channel, cmd_buf.data(), static_cast<unsigned>(cmd_buf.size()));
    commanded_last = true;
    published.fetch_add(1, std::memory_order_relaxed);
    latency_us.push(std::chrono::duration<double, std::micro>(Clock::now() - state_received).count());
    return true;
  }

  // ---- service thread ----
  std::optional<lcm::LCM> svc_own;  // publish only: never subscribed, so it has no receive thread
  lcm::LCM* svc = nullptr;
  std::optional<LeaseClient> hal;  // the HAL's lease protocol (made in the constructor)
  RivalOwner rival{1.0};
  std::optional<StaleWatch> stale;
  std::deque<supervisor_request_t> requests;
  std::deque<setpoint_t> setpoints;
  int64_t reply_id = 0;
  bool reply_ok = true;
  std::string reply_msg;
  int64_t reply_utime = -1;
  std::string note;  // node-side reason (stale state, lease lost), shown as fallback reason
  int64_t epoch_ns = 0;  // clock_ns() at the start
  double now() const { return static_cast<double>(clock_ns() - epoch_ns) * 1e-9; }  // s, the pieces' clock

  /// Decodes and dispatches what the control thread handed over; waits up to `timeout_ms` for
  /// something to arrive. A malformed message is reported and dropped.
  bool serve_inbox(int timeout_ms) {
    std::deque<Raw> got;
    {
      std::unique_lock<std::mutex> l(inbox_mu);
      if (inbox.empty() && timeout_ms > 0) inbox_cv.wait_for(l, std::chrono::milliseconds(timeout_ms));
      got.swap(inbox);
    }
    for (const Raw& r : got) {
      const int size = static_cast<int>(r.data.size());
      auto bad = [&](const std::string& channel, const char* type) { malformed(channel, size, type); };
      switch (r.kind) {
        case Inbound::Request: {
          supervisor_request_t m{};
          if (m.decode(r.data.data(), 0, size) != size)
            bad(channels::supervisor_request(opt.prefix), "supervisor_request_t");
          else
            requests.push_back(std::move(m));
          break;
        }
        case Inbound::Setpoint: {
          setpoint_t m{};
          if (m.decode(r.data.data(), 0, size) != size)
            bad(channels::setpoint(opt.prefix), "setpoint_t");
          else
            setpoints.push_back(std::move(m));
          break;
        }
        case Inbound::HalStatus: {
          hal_status_t m{};
          if (m.decode(r.data.data(), 0, size) != size)
            bad(channels::hal_status(opt.prefix), "hal_status_t");
          else
            on_hal(m);
          break;
        }
        case Inbound::SupervisorStatus: {
          supervisor_status_t m{};
          if (m.decode(r.data.data(), 0, size) != size)
            bad(channels::supervisor_status(opt.prefix), "supervisor_status_t");
          else
            on_other_supervisor(m);
          break;
        }
      }
    }
    return !got.empty();
  }
  int64_t malformed_count = 0;
  std::string last_error;
  int64_t bad_state_seen = 0, bad_ft_seen = 0, bad_content_seen = 0;
  void malformed(const std::string& channel, int size, const char* type, int64_t count = 1) {
    malformed_count += count;
    last_error = "malformed message on " + channel + " (" + std::to_string(size) + " bytes, not a torquelab." + type +
                 ") dropped";
    std::fprintf(stderr, "torquelab-supervisor: %s\n", last_error.c_str());
  }
  /// Picks up the control thread's decode failures.
  void collect_control_errors() {
    if (const int64_t n = bad_state.load(); n != bad_state_seen) {
      malformed(channels::joint_state(opt.prefix), bad_state_size.load(), "joint_state_t", n - bad_state_seen);
      bad_state_seen = n;
    }
    if (const int64_t n = bad_content.load(); n != bad_content_seen) {
      malformed_count += n - bad_content_seen;
      bad_content_seen = n;
      last_error = "joint state on " + channels::joint_state(opt.prefix) + " with " +
                   std::to_string(bad_content_joints.load()) + " joints or a non-finite value dropped (expected " +
                   std::to_string(core.num_joints()) + " finite positions and velocities): no command for it";
      std::fprintf(stderr, "torquelab-supervisor: %s\n", last_error.c_str());
    }
    if (const int64_t n = bad_ft.load(); n != bad_ft_seen) {
      malformed(channels::ft(opt.prefix), bad_ft_size.load(), "wrench_t", n - bad_ft_seen);
      bad_ft_seen = n;
    }
  }

  /// Commanding stopped for `why`: hold takes over here too, so the state after `enable` is the
  /// one the status shows.
  void stopped(const std::string& why, bool log) {
    commanding.store(false);
    note = why;
    core.fallback(note);
    if (log) std::fprintf(stderr, "torquelab-supervisor: %s\n", note.c_str());
  }
  void on_hal(const hal_status_t& m) {
    // Its q̇ is made from encoder counts unless it is a plant's own (hal_status_t.velocity_source;
    // a HAL that does not say: the CAN backend's is).
    const bool counts = m.velocity_source.empty() ? m.backend == "can" : m.velocity_source != "plant";
    if (counts != hal_counts || !heard_backend) {
      heard_backend = true;
      hal_counts = counts;
      core.set_hal_velocity_is_count_difference(counts);
      std::fprintf(stderr, "torquelab-supervisor: joint velocity: %s\n", core.velocity_source_text(counts).c_str());
    }
    switch (hal->on_status(m)) {
      case LeaseClient::Event::kNone: break;
      case LeaseClient::Event::kLeaseLost: stopped(hal->reason(), false); break;
      case LeaseClient::Event::kHalLeftEnabled: stopped(hal->reason(), true); break;
    }
  }

  void on_other_supervisor(const supervisor_status_t& m) {
    const bool first = rival.heard(owner::describe(m), now());
    const std::string what =
        "another supervisor on " + channels::supervisor_status(opt.prefix) + " (" + rival.who() + ")";
    if (hal->stop()) {
      stopped(what + ": stopped commanding; stop one of them, then enable again", true);
    } else if (first) {
      std::fprintf(stderr,
                   "torquelab-supervisor: %s: enable refused while it is heard; stop one of them, or run "
                   "them on different --prefix or LCM ports\n",
                   what.c_str());
    }
  }

  void publish(hal_request_t r) {
    r.utime = wall_us();
    svc->publish(channels::hal_request(opt.prefix), &r);
  }
  /// Serves the inbox (HAL statuses reach the lease client) while `waiting` holds and the
  /// outstanding request has neither its echo nor expired.
  template <typename Waiting>
  void await_hal(Waiting waiting) {
    while (waiting() && !hal->echo() && !hal->expired(now())) {
      if (pump) {  // cooperative: the HAL answers in the drain; nothing left to drain, no answer will come
        const bool moved = pump();
        const bool served = serve_inbox(0);
        hal->poll(now());
        if (!moved && !served) break;
        continue;
      }
      serve_inbox(10);
      hal->poll(now());
    }
    hal->poll(now());
  }

  Reply enable() {
    if (rival.recent(now()))
      return {false, "another supervisor publishes on " + channels::supervisor_status(opt.prefix) + " (" + rival.who() +
                         "): stop it, or run this one on another --prefix or LCM port"};
    if (std::optional<hal_request_t> acquire = hal->enable(now())) {
      publish(*acquire);
      await_hal([&] { return hal->state() == LeaseClient::State::kAcquiring; });
    }
    if (hal->state() != LeaseClient::State::kReadyToEnable) return {false, hal->reason()};
    lease.store(hal->lease());
    // Take over in hold at the current pose, and start commanding before ENABLE so the HAL's
    // watchdog never sees a gap (commands before enable are rejected, not applied).
    Reply h = core.switch_to("hold", 0);
    if (!h.ok) {
      hal->stop();
      commanding.store(false);
      return {false, "cannot start hold: " + h.message};
    }
    const hal_request_t enable_request = hal->confirm_enable(now());
    commanding.store(true);  // before ENABLE goes out, as the HAL's first enabled cycle may follow it at once
    publish(enable_request);
    await_hal([&] { return hal->state() == LeaseClient::State::kEnabling; });
    if (hal->state() != LeaseClient::State::kCommanding) {
      commanding.store(false);
      return {false, hal->reason()};
    }
    note.clear();
    core.clear_reflex();
    return {true, "enabled: commanding under lease " + std::to_string(hal->lease()) +
                      " with hold; switch to a controller to move"};
  }

  Reply forward(int8_t kind, const char* what) {
    hal->stop();
    commanding.store(false);
    publish(hal->request(kind, now()));
    await_hal([] { return true; });
    if (!hal->echo()) return {false, std::string("no answer from the HAL to ") + what};
    return {hal->echo()->ok, std::string("HAL ") + what + ": " + hal->echo()->message};
  }

  Reply handle(const supervisor_request_t& r) {
    const double blend = r.blend_time;
    switch (r.kind) {
      case supervisor_request_t::LOAD: return core.load(r.path);
      case supervisor_request_t::UNLOAD: return core.unload(r.controller);
      case supervisor_request_t::RELOAD:
        // A reload switches (and so moves the arm) only when the controller is in charge; an idle
        // one just gets its new code.
        if (!commanding.load() && core.status().active == r.controller)
          return {false, "cannot reload " + r.controller + ": " + hal->why_not_commanding()};
        return core.reload(r.controller, blend);
      case supervisor_request_t::SWITCH:
        // One rule for whatever would move the arm: refused, with the reason and what to type,
        // while nothing reaches the drives (enable always starts in hold anyway).
        if (!commanding.load()) return {false, "cannot switch to " + r.controller + ": " + hal->why_not_commanding()};
        return core.switch_to(r.controller, blend);
      case supervisor_request_t::SET_PARAM: return core.set_param(r.controller, r.param_name, r.param_value);
      case supervisor_request_t::ENABLE:
        if (stale->stale()) return {false, "no joint state from the HAL (stale): cannot enable"};
        return enable();
      case supervisor_request_t::DISABLE: {
        Reply d = forward(hal_request_t::DISABLE, "disable");
        if (hal->lease() != 0) forward(hal_request_t::RELEASE, "release");
        hal->drop_lease();
        lease.store(0);
        return d;
      }
      case supervisor_request_t::ESTOP: return forward(hal_request_t::ESTOP, "e-stop");
      case supervisor_request_t::RESET: return forward(hal_request_t::RESET, "reset");
    }
    return {false, "unknown request kind " + std::to_string(r.kind)};
  }

  void reply(int64_t id, const Reply& r) {
    reply_id = id;
    reply_ok = r.ok;
    reply_msg = r.message;
    reply_utime = r.utime;
    std::fprintf(stderr, "torquelab-supervisor: request %lld %s: %s\n", static_cast<long long>(id),
                 r.ok ? "ok" : "refused", r.message.c_str());
    publish_status();
  }

  void publish_status() {
    NodeFacts f;
    f.id = id;
    f.utime = wall_us();
    f.robot = core.robot().config.name;
    f.commanding = commanding.load();
    f.lease = lease.load();
    f.note = note;
    f.stale = stale->stale();
    f.latency_us = latency_us.take();
    f.commands_published = published.load();
    f.malformed_messages = malformed_count;
    f.last_error = last_error;
    f.request_id = reply_id;
    f.request_ok = reply_ok;
    f.request_message = reply_msg;
    f.request_utime = reply_utime;
    f.other_owner_heard = rival.count();
    f.other_owner = rival.who();
    const supervisor_status_t m = encode_status(core.status(), f);
    svc->publish(channels::supervisor_status(opt.prefix), &m);
  }

  void check_stale() {
    const int64_t ns = last_state_ns.load();
    if (ns == 0) return;
    const double age = static_cast<double>(clock_ns() - ns) * 1e-9;
    if (stale->check(age) != StaleWatch::Change::kBecameStale) return;
    const bool was = hal->stop();
    char buf[160];
    std::snprintf(buf, sizeof buf, "stale state: no joint state for %.0f ms%s", age * 1e3,
                  was ? "; stopped commanding, enable again when the HAL is back" : "");
    stopped(buf, true);
  }

  int64_t last_status_ns = 0;
  bool servicing = false;  // attached: inside service_once (Node::poll)
  /// One round of the service work, waiting up to `timeout_ms` for the inbox; false when there
  /// was nothing to do.
  bool service_once(int timeout_ms) {
    bool did = serve_inbox(timeout_ms);
    collect_control_errors();
    check_stale();
    did = did || !requests.empty() || !setpoints.empty();
    {
      while (!requests.empty()) {
        const supervisor_request_t r = requests.front();
        requests.pop_front();
        reply(r.request_id, handle(r));
      }
      while (!setpoints.empty()) {
        const setpoint_t sp = setpoints.front();
        setpoints.pop_front();
        Setpoint g;
        std::string why;
        if (!commanding.load())
          reply(sp.request_id, Reply{false, "goal refused: " + hal->why_not_commanding()});
        else
          reply(sp.request_id, to_setpoint(sp, g, why) ? core.set_goal(g) : Reply{false, why});
      }
      if (clock_ns() - last_status_ns >= static_cast<int64_t>(1e9 / opt.status_rate)) {
        last_status_ns = clock_ns();
        publish_status();
        did = true;
      }
    }
    return did;
  }

  void service_loop(const std::atomic<bool>& stop) {
    last_status_ns = clock_ns();
    // The inbox wakes this thread when a message comes; otherwise it needs to wake for the next
    // status and the stale check only, not every few milliseconds: each wake-up is a context
    // switch on the cores the control cycle runs on. At most 20 ms late for the stale check (its
    // timeout is 100 ms; the HAL's own watchdog, 20 ms, is what keeps the arm safe).
    const int64_t period_ns = static_cast<int64_t>(1e9 / opt.status_rate);
    while (!stop.load()) {
      const int64_t to_status_ms = (last_status_ns + period_ns - clock_ns()) / 1'000'000;
      service_once(static_cast<int>(std::clamp<int64_t>(to_status_ms, 1, 20)));
    }
    release();
  }

  void release() {
    if (hal->lease() != 0 && hal->lease_is_ours()) {  // let another supervisor take over
      hal->stop();
      commanding.store(false);
      publish(hal->request(hal_request_t::RELEASE, now()));
    }
  }
};

Node::Node(Supervisor& core, NodeOptions options) : impl_(new Impl(core, std::move(options))) {
  // A stable name, not the pid: a restarted supervisor re-acquires the lease its predecessor
  // held (the HAL grants the current lease again to the same holder).
  impl_->hal.emplace("torquelab-supervisor", channels::hal_request(impl_->opt.prefix),
                     static_cast<int64_t>(::getpid()) << 24, impl_->opt.hal_reply_timeout);
  impl_->stale.emplace(impl_->opt.stale_timeout);
}
Node::~Node() { delete impl_; }

void Node::run(const std::atomic<bool>& stop) {
  make_lcm(impl_->ctl_own, impl_->opt.lcm_url);
  make_lcm(impl_->svc_own, impl_->opt.lcm_url);
  impl_->ctl = &*impl_->ctl_own;
  impl_->svc = &*impl_->svc_own;
  impl_->epoch_ns = impl_->clock_ns();
  std::thread control([&] { impl_->control_loop(stop); });
  {
    std::unique_lock<std::mutex> l(impl_->listening_mu);
    impl_->listening_cv.wait(l, [&] { return impl_->listening; });
  }
  impl_->service_loop(stop);
  control.join();
}

void Node::attach(lcm::LCM& bus, std::function<int64_t()> clock_ns, std::function<bool()> pump) {
  impl_->ctl = impl_->svc = &bus;
  impl_->clock_ns = std::move(clock_ns);
  impl_->pump = std::move(pump);
  impl_->epoch_ns = impl_->clock_ns();
  impl_->last_status_ns = impl_->epoch_ns;
  impl_->control_setup();
}

bool Node::poll() {
  const bool cycled = impl_->control_once();
  // A service call under way (a switch waiting for its cycle, which this poll may be running):
  // the control cycle only. The service work is not re-entered.
  if (impl_->servicing) return cycled;
  impl_->servicing = true;
  const bool served = impl_->service_once(0);
  impl_->servicing = false;
  return cycled || served;
}

void Node::publish_status() { impl_->publish_status(); }

void Node::detach() { impl_->release(); }

}  // namespace torquelab::supervisor
