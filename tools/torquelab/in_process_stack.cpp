#include "torquelab/in_process_stack.h"

#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <stdexcept>
#include <vector>

#include "controllers/supervisor/lcm_node.h"
#include "controllers/supervisor/supervisor.h"
#include "hal/loop.h"
#include "lcmtypes/channels.h"
#include "robots/description/install_paths.h"
#include "robots/description/robot.h"
#include "sim/sim_backend.h"
#include "torquelab/client.h"
#include "torquelab/hal_request_t.hpp"

namespace torquelab::cli {
namespace {
int64_t wall_us() {
  return std::chrono::duration_cast<std::chrono::microseconds>(std::chrono::system_clock::now().time_since_epoch())
      .count();
}

RobotDescription robot_for(const InProcessOptions& o) {
  RobotDescription robot = load_robot(o.robot_file);
  if (o.seed) robot.config.sim.seed = *o.seed;
  if (!o.plant.empty()) robot.config.sim.ideal = o.plant == "ideal";
  return robot;
}

hal::LoopOptions loop_options(const InProcessOptions& o) {
  hal::LoopOptions l;
  l.prefix = o.prefix;
  l.mode = hal::TimingMode::Lockstep;
  l.rate = 1000;  // as `torquelab up`, which passes no --rate
  l.watchdog_timeout = o.watchdog_ms * 1e-3;
  return l;
}

supervisor::Options supervisor_options(const RobotDescription& robot) {
  // As torquelab-supervisor's main() with no options.
  return supervisor::with_robot_velocity_estimate({}, robot);
}

supervisor::NodeOptions node_options(const InProcessOptions& o) {
  supervisor::NodeOptions n;
  n.prefix = o.prefix;
  n.stale_timeout = 10;  // as `torquelab up --mode lockstep`: a plant waiting at the gate is not stale
  return n;
}
}  // namespace

struct InProcessStack::Impl : hal::Cooperative {
  explicit Impl(const InProcessOptions& o)
      : opt(o),
        robot(robot_for(o)),
        backend(robot, [] {
          sim::SimBackendOptions so;
          so.plant.dt = 1e-3;  // one plant step per HAL cycle
          return so;
        }()),
        bus("memq://"),
        hal(backend, robot, bus, loop_options(o)),
        core(robot, supervisor_options(robot)),
        node(core, node_options(o)),
        log(o.log_file, "w") {
    if (!bus.good()) throw std::runtime_error("in-process stack: cannot create the memq:// LCM instance");
    if (!log.good()) throw std::runtime_error("in-process stack: cannot write the recording " + o.log_file);
    hal.set_cooperative(*this);
    bus.subscribe(".*", &Impl::record, this);
    const std::filesystem::path dir = o.plugins_dir.empty() ? install::plugin_dir() : std::filesystem::path(o.plugins_dir);
    std::error_code ec;
    if (!std::filesystem::is_directory(dir, ec))
      throw std::runtime_error("in-process stack: plugin directory '" + dir.string() + "' does not exist");
    for (const auto& f : plugin_libraries(dir))
      std::fprintf(stderr, "torquelab experiment (in process): %s\n", core.load(f).message.c_str());
    node.attach(
        bus, [this] { return hal.now_ns(); }, [this] { return drain() > 0; });
    core.set_wait_hook([this] { pump(); });
    start_wall_us = wall_us();
  }
  ~Impl() override {
    node.detach();  // the lease back, as the supervisor process does when it stops
    drain();
    hal.shutdown();
    hal.publish_status_now();
    drain();
  }

  int drain() {
    int n = 0;
    while (bus.handleTimeout(0) > 0) ++n;
    return n;
  }
  bool run_others() override { return node.poll(); }

  bool pump() {
    bool any = drain() > 0;
    if (node.poll()) any = true;
    if (any) return true;
    if (hal.step_cooperative()) return true;
    if (!gate_movable) return false;
    move_gate(gate + 1);
    return true;
  }

  void move_gate(int64_t steps) {
    const hal_request_t r = run_to_request(steps, ++request_id);
    bus.publish(channels::hal_request(opt.prefix), &r);
    gate = steps;
    drain();
  }

  // Every message, in the order published, on the simulated clock (from the run's start on the wall
  // clock): lcm-logplayer replays the arm's time, not the host's.
  void record(const lcm::ReceiveBuffer* rb, const std::string& channel) {
    lcm::LogEvent e;
    e.eventnum = events++;
    e.timestamp = start_wall_us + (hal.now_ns() - start_ns) / 1000;
    e.channel = channel;
    e.datalen = static_cast<int32_t>(rb->data_size);
    e.data = rb->data;
    log.writeEvent(&e);
  }

  InProcessOptions opt;
  RobotDescription robot;
  sim::SimBackend backend;
  lcm::LCM bus;
  hal::HalLoop hal;
  supervisor::Supervisor core;
  supervisor::Node node;
  lcm::LogFile log;
  int64_t start_ns = hal.now_ns();
  int64_t start_wall_us = 0;
  int64_t events = 0;
  int64_t request_id = 0;
  int64_t gate = -1;
  bool gate_movable = false;
};

InProcessStack::InProcessStack(const InProcessOptions& options) : impl_(std::make_unique<Impl>(options)) {}
InProcessStack::~InProcessStack() = default;

lcm::LCM& InProcessStack::bus() { return impl_->bus; }
bool InProcessStack::pump() { return impl_->pump(); }
void InProcessStack::idle() {
  impl_->node.publish_status();
  impl_->hal.publish_status_now();
}

bool InProcessStack::run_to(int64_t steps, const std::function<bool()>& stop) {
  impl_->move_gate(steps);
  hal::HalLoop& h = impl_->hal;
  for (;;) {
    // As the multi-process runner's: there, or time frozen (disabled), or stepping under hold.
    if (h.steps() >= steps && (h.paused() || h.core().state() != hal::HalState::Enabled)) return true;
    if (h.core().state() == hal::HalState::Disabled) return true;
    if (stop()) return false;
    if (!impl_->pump()) return h.steps() >= steps;
  }
}

void InProcessStack::settle() {
  const hal::HalLoop& h = impl_->hal;
  for (;;) {
    const hal::HalState st = h.core().state();
    // Paused at the gate when a request (disable, e-stop) changed the state: the HAL process takes
    // its step out of the gate then (wait_at_gate ends on a state change), so this one does too.
    const bool stands = !h.paused() && (st == hal::HalState::Disabled ||
                                        (st != hal::HalState::Enabled && h.steps() >= impl_->gate));
    if (stands) {
      impl_->hal.step_cooperative();  // the standing state, published as it now is (time frozen or held)
      while (impl_->drain() > 0 || impl_->node.poll()) {
      }
      return;
    }
    if (!impl_->pump()) return;
  }
}

void InProcessStack::set_gate_movable(bool yes) { impl_->gate_movable = yes; }
int64_t InProcessStack::gate() const { return impl_->gate; }
int64_t InProcessStack::plant_steps() const { return impl_->hal.steps(); }
bool InProcessStack::disabled() const { return impl_->hal.core().state() == hal::HalState::Disabled; }
double InProcessStack::seconds() const { return static_cast<double>(impl_->hal.now_ns() - impl_->start_ns) * 1e-9; }

}  // namespace torquelab::cli
