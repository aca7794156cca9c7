// HAL benchmarks (bench/README.md "HAL (hal/)"):
//   bench_hal realtime SECONDS   realtime loop at 1 kHz over the sim backend: period p50/p99/max, overruns
//   bench_hal lockstep STEPS     lockstep loop over udpm LCM with an echo client (fake backend: loop + LCM
//                                only; sim backend: + Simbody step, client sends g(q)), next to a raw LCM
//                                ping-pong of the same message sizes, in the same run
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <thread>

#include "hal/fake_backend.h"
#include "hal/loop.h"
#include "lcmtypes/channels.h"
#include "model/model.h"
#include "sim/sim_backend.h"

using namespace torquelab;
using namespace torquelab::hal;

namespace {
const std::string kRobot = std::string(TORQUELAB_SOURCE_DIR) + "/robots/iiwa14/robot.yaml";
const std::string kUrl = "udpm://239.255.76.67:7790?ttl=0";
double now_s() { return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count(); }

int realtime(double seconds) {
  RobotDescription robot = load_robot(kRobot);
  sim::SimBackend backend(robot);
  lcm::LCM lcm(kUrl);
  LoopOptions o;
  o.prefix = "BENCH";
  o.realtime_setup = true;
  o.max_steps = static_cast<int64_t>(seconds * 1000);
  HalLoop loop(backend, robot, lcm, o);
  for (auto& w : loop.realtime_warnings()) std::printf("warning: %s\n", w.c_str());
  std::atomic<bool> stop{false};
  loop.run(stop);
  const RunTiming& t = loop.timing();
  std::printf("realtime %.0f s at 1 kHz (sim backend, drives disabled): %ld cycles\n", seconds,
              (long)t.period_us.count());
  std::printf("  period  p50 %.0f us  p99 %.0f us  max %.0f us\n", t.period_us.percentile(0.5),
              t.period_us.percentile(0.99), t.period_us.max());
  std::printf("  wake lateness p50 %.0f us  p99 %.0f us  max %.0f us\n", t.lateness_us.percentile(0.5),
              t.lateness_us.percentile(0.99), t.lateness_us.max());
  std::printf("  overruns %ld  skipped slots %ld\n", (long)t.overruns, (long)t.skipped_slots);
  return 0;
}

// Client answering every enabled state; returns cycles/s.
double lockstep_loop(Backend& backend, const RobotDescription& robot, int64_t steps, bool gravity) {
  lcm::LCM hal_lcm(kUrl), cl(kUrl);
  LoopOptions o;
  o.prefix = "BENCH";
  o.mode = TimingMode::Lockstep;
  o.watchdog_timeout = 1.0;
  o.max_steps = steps;
  HalLoop loop(backend, robot, hal_lcm, o);
  std::atomic<bool> stop{false};
  struct Ctx {
    lcm::LCM* lcm;
    int64_t lease = 0;
    std::optional<Model> model;
    std::optional<ModelData> data;
    hal_status_t status;
    int64_t last_seq = -1;
  } ctx;
  ctx.lcm = &cl;
  if (gravity) {
    ctx.model.emplace(robot);
    ctx.data.emplace(ctx.model->make_data());
  }
  cl.subscribeFunction(
      channels::hal_status("BENCH"),
      +[](const lcm::ReceiveBuffer*, const std::string&, const hal_status_t* m, Ctx* c) { c->status = *m; }, &ctx);
  cl.subscribeFunction(
      channels::joint_state("BENCH"),
      +[](const lcm::ReceiveBuffer*, const std::string&, const joint_state_t* m, Ctx* c) {
        c->last_seq = m->seq;
        if (!c->lease) return;
        joint_command_t cmd{};
        cmd.state_seq = m->seq;
        cmd.lease = c->lease;
        cmd.num_joints = m->num_joints;
        cmd.torque = m->torque_applied;  // echo
        if (c->model) {
          VectorN q(m->num_joints), qd = VectorN::Zero(m->num_joints);
          for (int i = 0; i < m->num_joints; ++i) q[i] = m->position[i];
          c->model->compute(q, qd, *c->data);
          for (int i = 0; i < m->num_joints; ++i) cmd.torque[i] = c->data->g[i] - 2.0 * m->velocity[i];
        }
        c->lcm->publish(channels::joint_command("BENCH"), &cmd);
      },
      &ctx);
  std::thread th([&] { loop.run(stop); });
  auto request = [&](int8_t kind, int64_t id) {
    hal_request_t r{};
    r.request_id = id;
    r.kind = kind;
    r.requester = "bench";
    r.lease = ctx.lease;
    cl.publish(channels::hal_request("BENCH"), &r);
    while (ctx.status.request_id != id) cl.handleTimeout(10);
  };
  while (ctx.last_seq < 0) cl.handleTimeout(10);
  request(hal_request_t::ACQUIRE, 1);
  ctx.lease = ctx.status.lease;
  request(hal_request_t::ENABLE, 2);
  const int64_t s0 = loop.steps();
  const double t0 = now_s();
  while (loop.steps() < steps && ctx.status.state != hal_status_t::STATE_HOLD) cl.handleTimeout(10);
  const double rate = (loop.steps() - s0) / (now_s() - t0);
  stop = true;
  th.join();
  if (ctx.status.state == hal_status_t::STATE_HOLD)
    std::printf("  (HAL went to hold: %s; accepted %ld, stale %ld, lease %ld, not enabled %ld, err %s)\n",
                ctx.status.state_reason.c_str(), (long)ctx.status.commands_accepted, (long)ctx.status.rejected_stale,
                (long)ctx.status.rejected_foreign_lease, (long)ctx.status.rejected_not_enabled,
                ctx.status.last_error.c_str());
  return rate;
}

double raw_pingpong(int64_t n, int num_joints) {
  lcm::LCM a(kUrl), b(kUrl);
  joint_state_t st{};
  st.num_joints = num_joints;
  for (auto* v : {&st.position, &st.velocity, &st.torque_measured, &st.torque_applied}) v->assign(num_joints, 0.1);
  wrench_t ft{};
  ft.frame = "ft_sensor";
  std::atomic<bool> stop{false};
  struct Echo {
    lcm::LCM* lcm;
    int n;
  } echo{&b, num_joints};
  b.subscribeFunction(
      "PING_STATE",
      +[](const lcm::ReceiveBuffer*, const std::string&, const joint_state_t* m, Echo* e) {
        joint_command_t c{};
        c.state_seq = m->seq;
        c.num_joints = e->n;
        c.torque = m->torque_applied;
        e->lcm->publish("PING_COMMAND", &c);
      },
      &echo);
  std::thread th([&] {
    while (!stop) b.handleTimeout(10);
  });
  int64_t answered = -1;
  a.subscribeFunction(
      "PING_COMMAND",
      +[](const lcm::ReceiveBuffer*, const std::string&, const joint_command_t* m, int64_t* s) { *s = m->state_seq; },
      &answered);
  const double t0 = now_s();
  for (int64_t k = 0; k < n; ++k) {
    st.seq = k;
    a.publish("PING_STATE", &st);
    a.publish("PING_FT", &ft);  // the HAL publishes the wrench too
    while (answered != k) a.handleTimeout(100);
  }
  const double rate = n / (now_s() - t0);
  stop = true;
  th.join();
  return rate;
}

int lockstep(int64_t steps) {
  RobotDescription robot = load_robot(kRobot);
  fakes::FakeBackend fake({"j1", "j2", "j3", "j4", "j5", "j6", "j7"}, false);
  const double fake_rate = lockstep_loop(fake, robot, steps, false);
  const double raw = raw_pingpong(steps, 7);
  sim::SimBackend sim(robot);
  const double sim_rate = lockstep_loop(sim, robot, steps, true);
  std::printf("lockstep over udpm, %ld steps, 7 joints\n", (long)steps);
  std::printf("  raw LCM ping-pong (state+ft -> command)  %8.0f round trips/s\n", raw);
  std::printf("  HAL lockstep, fake backend, echo client   %8.0f cycles/s  (ratio to raw %.2f)\n", fake_rate,
              fake_rate / raw);
  std::printf("  HAL lockstep, sim backend, g(q) client    %8.0f cycles/s  (ratio to raw %.2f, %.1fx real time)\n",
              sim_rate, sim_rate / raw, sim_rate / 1000.0);
  return 0;
}
}  // namespace

int main(int argc, char** argv) {
  const std::string what = argc > 1 ? argv[1] : "";
  if (what == "realtime") return realtime(argc > 2 ? std::atof(argv[2]) : 60);
  if (what == "lockstep") return lockstep(argc > 2 ? std::atol(argv[2]) : 20000);
  std::fprintf(stderr, "usage: bench_hal realtime [SECONDS] | lockstep [STEPS]\n");
  return 2;
}
