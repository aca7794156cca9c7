// State-to-command latency measured at the HAL (realtime, 1 kHz, SCHED_FIFO when permitted)
// with the real torquelab-supervisor running joint_pd, against a raw LCM ping-pong of the same
// protocol (wrench + joint state out, joint command back, same sizes, same thread priorities,
// same number of sockets on the group), side by side: D seconds of each, in B alternating blocks
// (stack D/B s, then the ping-pong for as many cycles with the stack stopped, twice: its pinger
// paced as the HAL paces, and paced in 50 µs sleep steps as this benchmark did before
// 2026-12-21), so a drift of the host's speed over the run reaches all alike. A switch to hold
// and back falls in the second block, a hot reload in the fourth.
//   build/bench/supervisor/bench_latency [seconds=60] [--blocks B (default 12)]
//                                        [--sup-rt PRIORITY (default 0 = ordinary)]
#include <pthread.h>
#include <sched.h>
#include <sys/prctl.h>

#include <algorithm>
#include <cstdio>
#include <vector>

#include "controllers/stack.h"
#include "hal/timing.h"

using namespace torquelab;
using namespace torquelab::testing;

namespace {

double now_s() { return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count(); }

double percentile(std::vector<double> v, double p) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<size_t>(p * (v.size() - 1) + 0.5))];
}

void set_fifo(int priority) {
  if (priority <= 0) return;
  sched_param sp{};
  sp.sched_priority = priority;
  if (pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp) != 0)
    std::fprintf(stderr, "raw ping-pong: SCHED_FIFO %d refused, ordinary scheduling\n", priority);
}

// The same protocol as the stack, without the stack: the pinger (HAL side) publishes a wrench
// and then a joint state of the stack's sizes and waits for the command that answers the
// state's seq; the ponger (supervisor side) keeps the newest wrench and answers each state.
// Each side's LCM is created and subscribed in its own thread after its priority is set, so
// LCM's receive threads inherit it (as in torquelab-hal and torquelab-supervisor). A third
// LCM instance listens on the group, as the benchmark's own status listener does during the
// stack run: every socket on the group costs the sender a delivery, so both runs have three.
// How the pinger waits out the rest of each 1 ms period.
enum class Pacing {
  kHal,    // hal::Pacer's absolute deadline, as the HAL's loop (the fair twin of the stack)
  kSteps,  // 50 µs sleeps until the period is over (this benchmark's pacing before 2026-12-21)
};

std::vector<double> raw_pingpong(int64_t n, int ping_priority, int pong_priority, Pacing pacing) {
  const std::string url = "udpm://239.255.76.67:7899?ttl=0";
  std::atomic<bool> stop{false}, pong_ready{false};
  lcm::LCM observer(url);
  observer.subscribeFunction(
      "PING_STATUS", +[](const lcm::ReceiveBuffer*, const std::string&, const hal_status_t*, int*) {}, (int*)nullptr);
  std::thread observe([&] {
    while (!stop) observer.handleTimeout(20);
  });
  std::thread pong([&] {
    set_fifo(pong_priority);
    lcm::LCM b(url);
    struct Ctx {
      lcm::LCM* l;
      wrench_t ft;
      joint_command_t cmd;
    } ctx{&b, {}, {}};
    ctx.cmd.num_joints = 7;
    ctx.cmd.torque.assign(7, 0.0);
    b.subscribeFunction(
        "PING_FT", +[](const lcm::ReceiveBuffer*, const std::string&, const wrench_t* m, Ctx* c) { c->ft = *m; }, &ctx);
    b.subscribeFunction(
        "PING_STATE",
        +[](const lcm::ReceiveBuffer*, const std::string&, const joint_state_t* m, Ctx* c) {
          c->cmd.state_seq = m->seq;
          for (int i = 0; i < 7; ++i) c->cmd.torque[i] = m->torque_applied[i] + c->ft.force[i % 3];
          c->l->publish("PING_COMMAND", &c->cmd);
        },
        &ctx);
    pong_ready = true;
    while (!stop) b.handleTimeout(10);
  });
  while (!pong_ready) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  std::vector<double> rtt;
  std::thread ping([&] {
    set_fifo(ping_priority);
    lcm::LCM a(url);
    joint_state_t st{};
    st.num_joints = 7;
    for (auto* v : {&st.position, &st.velocity, &st.torque_measured, &st.torque_applied}) v->assign(7, 0.1);
    wrench_t ft{};
    ft.frame = "ft_sensor";
    int64_t answered = -1;
    a.subscribeFunction(
        "PING_COMMAND",
        +[](const lcm::ReceiveBuffer*, const std::string&, const joint_command_t* m, int64_t* s) { *s = m->state_seq; },
        &answered);
    rtt.reserve(n);
    // kHal: paced as the HAL paces its cycles, hal::Pacer's absolute deadlines, timer slack
    // 1 ns. kSteps: eleven wake-ups per period, which keep this core out of its idle state (the
    // HAL's loop sleeps through the period once).
    prctl(PR_SET_TIMERSLACK, 1UL, 0, 0, 0);
    hal::Pacer pacer(1'000'000);
    pacer.start();
    double last = now_s();
    for (int64_t k = 0; k < n; ++k) {
      if (pacing == Pacing::kHal)
        pacer.wait();
      else
        while (now_s() - last < 1e-3) std::this_thread::sleep_for(std::chrono::microseconds(50));
      last = now_s();
      st.seq = ft.seq = k;
      const double t0 = now_s();
      a.publish("PING_FT", &ft);  // wrench first, then the state: the HAL's order
      a.publish("PING_STATE", &st);
      while (answered != k && now_s() - t0 < 0.1) a.handleTimeout(100);
      rtt.push_back((now_s() - t0) * 1e6);
    }
  });
  ping.join();
  stop = true;
  pong.join();
  observe.join();
  return rtt;
}

}  // namespace

int main(int argc, char** argv) {
  double seconds = 60.0;
  int blocks = 12;
  int sup_priority = 0;  // torquelab-supervisor's default (ordinary); the HAL runs at SCHED_FIFO 80
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--sup-rt" && i + 1 < argc)
      sup_priority = std::atoi(argv[++i]);
    else if (a == "--blocks" && i + 1 < argc)
      blocks = std::max(1, std::atoi(argv[++i]));
    else if (a.empty() || a[0] == '-' || std::atof(a.c_str()) <= 0) {
      std::fprintf(stderr, "usage: bench_latency [seconds > 0] [--blocks B] [--sup-rt PRIORITY]; got '%s'\n",
                   a.c_str());
      return 2;
    } else {
      seconds = std::atof(a.c_str());
    }
  }
  std::vector<std::string> sup_extra = sup_priority > 0
                                           ? std::vector<std::string>{"--rt-priority", std::to_string(sup_priority)}
                                           : std::vector<std::string>{"--no-rt"};
  std::printf("supervisor control thread: %s; HAL: SCHED_FIFO 80 (when permitted); %d blocks of %.0f s of each\n",
              sup_priority > 0 ? ("SCHED_FIFO " + std::to_string(sup_priority)).c_str() : "ordinary scheduling", blocks,
              seconds / blocks);
  std::vector<double> p50, p99, sup_p50, sup_compute_p50, raw_all[2], raw_windows[2];
  double worst = 0;
  int64_t cycles_all = 0, overruns_all = 0, trips_all = 0;
  int64_t overruns_after_switch = -1, overruns_after_reload = -1;
  const double block_s = seconds / blocks;
  for (int b = 0; b < blocks; ++b) {
    int64_t cycles = 0;
    std::vector<double> block_p50;
    {
      Stack stack("robots/iiwa14/robot.yaml", 7898, "realtime", /*record=*/false, sup_extra);
      if (!stack.enable().ok || !stack.switch_to("joint_pd").ok) {
        std::fprintf(stderr, "stack did not come up:\n%s", stack.logs().c_str());
        return 1;
      }
      int64_t last_cycles = -1;
      const double t_start = now_s();
      const hal_status_t h0 = stack.hal_status();
      bool acted = false;
      while (now_s() - t_start < block_s) {
        std::this_thread::sleep_for(std::chrono::milliseconds(25));
        const hal_status_t h = stack.hal_status();
        if (h.cycles != last_cycles && h.cmd_latency_p50_us > 0) {
          block_p50.push_back(h.cmd_latency_p50_us);
          p99.push_back(h.cmd_latency_p99_us);
          worst = std::max(worst, h.cmd_latency_max_us);
          last_cycles = h.cycles;
          const supervisor_status_t ss = stack.supervisor_status();
          sup_p50.push_back(ss.latency_p50_us);
          sup_compute_p50.push_back(ss.compute_p50_us);
        }
        if (!acted && now_s() - t_start > block_s / 2 && (b == 1 || b == 3)) {
          const int64_t before = h.overruns;
          if (b == 1) {
            stack.switch_to("hold", 0.1);
            stack.switch_to("joint_pd", 0.1);
          } else {
            stack.request(supervisor_request_t::RELOAD, "joint_pd", 0.1);
          }
          std::this_thread::sleep_for(std::chrono::milliseconds(500));
          (b == 1 ? overruns_after_switch : overruns_after_reload) = stack.hal_status().overruns - before;
          acted = true;
        }
      }
      const hal_status_t h1 = stack.hal_status();
      cycles = h1.cycles - h0.cycles;
      cycles_all += cycles;
      overruns_all += h1.overruns - h0.overruns;
      trips_all += h1.watchdog_trips;
      if (h1.state != hal_status_t::STATE_ENABLED)
        std::printf("block %d: the HAL ended in state %d (%s)\n", b + 1, h1.state, h1.state_reason.c_str());
    }  // the stack stops: the ping-pong runs on the same, otherwise idle machine
    // Both raw pacings after each stack block, their order alternating from block to block. The
    // stack's figure is the median of the HAL status windows' p50; each raw run is cut into
    // windows of as many cycles, so both sides are the same statistic.
    const int64_t n_raw = std::min<int64_t>(cycles, 60000);
    const size_t window = std::max<size_t>(1, static_cast<size_t>(cycles) / std::max<size_t>(1, block_p50.size()));
    double block_raw[2] = {0, 0};
    for (int j = 0; j < 2; ++j) {
      const int which = (b % 2 == 0) ? j : 1 - j;
      const std::vector<double> raw =
          raw_pingpong(n_raw, 80, sup_priority, which == 0 ? Pacing::kHal : Pacing::kSteps);
      for (size_t at = 0; at + window <= raw.size(); at += window)
        raw_windows[which].push_back(
            percentile(std::vector<double>(raw.begin() + static_cast<long>(at), raw.begin() + static_cast<long>(at + window)), 0.5));
      raw_all[which].insert(raw_all[which].end(), raw.begin(), raw.end());
      block_raw[which] = percentile(raw, 0.5);
    }
    p50.insert(p50.end(), block_p50.begin(), block_p50.end());
    const double sp = percentile(block_p50, 0.5);
    std::printf("block %d: stack p50 %.1f us; raw, paced as the HAL: p50 %.1f us, ratio %.2f; raw, 50 us steps: %.1f us, ratio %.2f\n",
                b + 1, sp, block_raw[0], sp / block_raw[0], block_raw[1], sp / block_raw[1]);
    std::fflush(stdout);
  }
  const double stack_p50 = percentile(p50, 0.5);
  std::printf("stack: %.0f s realtime 1 kHz in %d blocks, %lld HAL cycles, watchdog trips %lld\n", seconds, blocks,
              (long long)cycles_all, (long long)trips_all);
  std::printf(
      "  state->command latency at the HAL: p50 %.1f us (median of %zu status windows), p99 %.1f us "
      "(median window; worst window %.1f), max %.1f us\n",
      stack_p50, p50.size(), percentile(p99, 0.5), percentile(p99, 1.0), worst);
  std::printf(
      "  inside the supervisor: state received -> command published p50 %.1f us, of which the cycle "
      "computes p50 %.1f us\n",
      percentile(sup_p50, 0.5), percentile(sup_compute_p50, 0.5));
  std::printf(
      "  HAL overruns: %lld in the run (%.2f per 0.5 s on average); %lld in the 0.5 s after a switch (hold "
      "and back), %lld in the 0.5 s after a reload\n",
      (long long)overruns_all, 0.5 * static_cast<double>(overruns_all) / seconds, (long long)overruns_after_switch,
      (long long)overruns_after_reload);
  const char* pacing_name[2] = {"paced as the HAL (hal::Pacer)", "paced in 50 us sleep steps"};
  double raw_p50[2];
  for (int w = 0; w < 2; ++w) {
    const std::vector<double>& all = raw_all[w];
    raw_p50[w] = percentile(raw_windows[w], 0.5);
    std::printf(
        "raw LCM ping-pong, %s (wrench+state -> command, same sizes, priorities and listeners, 1 kHz): p50 %.1f us "
        "(median of %zu windows; of all cycles %.1f), p99 %.1f us, max %.1f us\n",
        pacing_name[w], raw_p50[w], raw_windows[w].size(), percentile(all, 0.5), percentile(all, 0.99),
        all.empty() ? 0.0 : *std::max_element(all.begin(), all.end()));
  }
  std::printf("ratio p50 stack/raw: %.2f (raw paced as the HAL); %.2f (raw in 50 us steps)\n", stack_p50 / raw_p50[0],
              stack_p50 / raw_p50[1]);
  return 0;
}
