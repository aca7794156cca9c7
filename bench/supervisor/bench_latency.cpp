// State-to-command latency measured at the HAL (realtime, 1 kHz, SCHED_FIFO when permitted)
// with the real torquelab-supervisor running joint_pd, for D seconds, with a switch to hold and
// back and a hot reload in the middle; then, in the same run, a raw LCM ping-pong of the same
// message sizes (joint state + wrench out, joint command back) for the same number of cycles.
//   build/bench/supervisor/bench_latency [seconds=60]
#include <algorithm>
#include <cstdio>
#include <vector>

#include "controllers/stack.h"

using namespace torquelab;
using namespace torquelab::testing;

namespace {

double now_s() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

double percentile(std::vector<double> v, double p) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<size_t>(p * (v.size() - 1) + 0.5))];
}

struct RawStats {
  double p50, p99, max;
};

RawStats raw_pingpong(int64_t n) {
  const std::string url = "udpm://239.255.76.67:7899?ttl=0";
  lcm::LCM a(url), b(url);
  joint_state_t st{};
  st.num_joints = 7;
  for (auto* v : {&st.position, &st.velocity, &st.torque_measured, &st.torque_applied}) v->assign(7, 0.1);
  wrench_t ft{};
  ft.frame = "ft_sensor";
  std::atomic<bool> stop{false};
  b.subscribeFunction(
      "PING_STATE",
      +[](const lcm::ReceiveBuffer*, const std::string&, const joint_state_t* m, lcm::LCM* l) {
        joint_command_t c{};
        c.state_seq = m->seq;
        c.num_joints = 7;
        c.torque = m->torque_applied;
        l->publish("PING_COMMAND", &c);
      },
      &b);
  std::thread th([&] {
    while (!stop) b.handleTimeout(10);
  });
  int64_t answered = -1;
  a.subscribeFunction(
      "PING_COMMAND", +[](const lcm::ReceiveBuffer*, const std::string&, const joint_command_t* m, int64_t* s) { *s = m->state_seq; },
      &answered);
  std::vector<double> rtt;
  rtt.reserve(n);
  for (int64_t k = 0; k < n; ++k) {
    st.seq = k;
    const double t0 = now_s();
    a.publish("PING_STATE", &st);
    a.publish("PING_FT", &ft);
    while (answered != k) a.handleTimeout(100);
    rtt.push_back((now_s() - t0) * 1e6);
    // pace at ~1 kHz like the HAL
    while (now_s() - t0 < 1e-3) std::this_thread::sleep_for(std::chrono::microseconds(50));
  }
  stop = true;
  th.join();
  return {percentile(rtt, 0.5), percentile(rtt, 0.99), *std::max_element(rtt.begin(), rtt.end())};
}

}  // namespace

int main(int argc, char** argv) {
  const double seconds = argc > 1 ? std::atof(argv[1]) : 60.0;
  Stack stack("robots/iiwa14/robot.yaml", 7898, "realtime");
  if (!stack.enable().ok || !stack.switch_to("joint_pd").ok) {
    std::fprintf(stderr, "stack did not come up:\n%s", stack.logs().c_str());
    return 1;
  }
  std::vector<double> p50, p99;
  double worst = 0;
  int64_t last_cycles = -1;
  const double t_start = now_s();
  const hal_status_t h0 = stack.hal_status();
  bool switched = false, reloaded = false;
  int64_t overruns_at_switch = 0, overruns_after_switch = 0, overruns_at_reload = 0, overruns_after_reload = 0;
  while (now_s() - t_start < seconds) {
    std::this_thread::sleep_for(std::chrono::milliseconds(25));
    const hal_status_t h = stack.hal_status();
    if (h.cycles != last_cycles && h.cmd_latency_p50_us > 0) {
      p50.push_back(h.cmd_latency_p50_us);
      p99.push_back(h.cmd_latency_p99_us);
      worst = std::max(worst, h.cmd_latency_max_us);
      last_cycles = h.cycles;
    }
    const double t = now_s() - t_start;
    if (!switched && t > seconds / 3) {
      overruns_at_switch = h.overruns;
      stack.switch_to("hold", 0.1);
      stack.switch_to("joint_pd", 0.1);
      std::this_thread::sleep_for(std::chrono::milliseconds(500));
      overruns_after_switch = stack.hal_status().overruns;
      switched = true;
    }
    if (!reloaded && t > 2 * seconds / 3) {
      overruns_at_reload = h.overruns;
      stack.request(supervisor_request_t::RELOAD, "joint_pd", 0.1);
      std::this_thread::sleep_for(std::chrono::milliseconds(500));
      overruns_after_reload = stack.hal_status().overruns;
      reloaded = true;
    }
  }
  const hal_status_t h1 = stack.hal_status();
  const int64_t cycles = h1.cycles - h0.cycles;
  std::printf("stack: %.0f s realtime 1 kHz, %lld HAL cycles, state %d (%s), watchdog trips %lld\n", seconds,
              (long long)cycles, h1.state, h1.state_reason.c_str(), (long long)h1.watchdog_trips);
  std::printf("  state->command latency at the HAL: p50 %.1f us (median of %zu status windows), p99 %.1f us "
              "(median window; worst window %.1f), max %.1f us\n",
              percentile(p50, 0.5), p50.size(), percentile(p99, 0.5), percentile(p99, 1.0), worst);
  std::printf("  HAL overruns: %lld in the run; %lld in the 0.5 s after a switch (hold and back), %lld after a reload\n",
              (long long)(h1.overruns - h0.overruns), (long long)(overruns_after_switch - overruns_at_switch),
              (long long)(overruns_after_reload - overruns_at_reload));
  const RawStats raw = raw_pingpong(std::min<int64_t>(cycles, 60000));
  std::printf("raw LCM ping-pong (state+ft -> command, same sizes, 1 kHz): p50 %.1f us, p99 %.1f us, max %.1f us\n",
              raw.p50, raw.p99, raw.max);
  std::printf("ratio p50 stack/raw: %.2f\n", percentile(p50, 0.5) / raw.p50);
  return 0;
}
