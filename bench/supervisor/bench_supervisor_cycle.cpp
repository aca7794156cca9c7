// Supervisor cycle compute time (model + joint_pd + safety shell) on iiwa14, per cycle, p50/p99/max
// over N cycles of a moving state, side by side: the model's joint-space part alone (what the
// supervisor computes while joint_pd runs: it declares kJointSpaceModelOnly) and the full set
// (Options::full_model_every_cycle, what every task-space controller gets), alternating in
// blocks of 1000 cycles. Run: build/bench/supervisor/bench_supervisor_cycle [N]
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <future>
#include <memory>
#include <thread>
#include <vector>

#include "controllers/supervisor/supervisor.h"

int main(int argc, char** argv) {
  using namespace torquelab;
  const int N = argc > 1 ? std::atoi(argv[1]) : 20000;
  if (N < 1000) {
    std::fprintf(stderr, "usage: bench_supervisor_cycle [N >= 1000]\n");
    return 2;
  }
  const RobotDescription robot = load_robot(std::string(TORQUELAB_SOURCE_DIR) + "/robots/iiwa14/robot.yaml");
  const int n = robot.config.num_joints();
  struct Run {
    std::unique_ptr<supervisor::Supervisor> sup;
    std::vector<double> us;
  };
  Run runs[2];
  for (int m = 0; m < 2; ++m) {
    supervisor::Options o;
    o.full_model_every_cycle = m == 1;
    runs[m].sup = std::make_unique<supervisor::Supervisor>(robot, o);
    if (!runs[m].sup->load(std::string(TORQUELAB_BINARY_DIR) + "/plugins/libjoint_pd.so").ok) return 1;
    runs[m].us.reserve(N);
  }
  std::vector<double> q(robot.config.home), qd(n, 0.0), tau(n, 0.0);
  auto state = [&](int64_t k) {
    for (int i = 0; i < n; ++i) {
      q[i] = robot.config.home[i] + 0.2 * std::sin(1e-3 * k + i);
      qd[i] = 0.2e-3 * std::cos(1e-3 * k + i) * 1e3;
    }
    return supervisor::JointStateView{1000 * k, k, n, q.data(), qd.data(), tau.data(), tau.data()};
  };
  for (Run& r : runs) {  // switch to joint_pd while the cycle runs (a service call waits for it)
    auto service = std::async(std::launch::async, [&] {
      while (!r.sup->running()) std::this_thread::sleep_for(std::chrono::milliseconds(1));
      return r.sup->switch_to("joint_pd", 0).ok;
    });
    for (int64_t k = 0; k < 200 || service.wait_for(std::chrono::seconds(0)) != std::future_status::ready; ++k) {
      r.sup->cycle(state(k), nullptr, false);
      std::this_thread::sleep_for(std::chrono::microseconds(500));
    }
    if (!service.get() || r.sup->status().active != "joint_pd") return 1;
  }
  for (int64_t k = 0; k < N; ++k) {
    Run& r = runs[(k / 1000) % 2];
    const supervisor::JointStateView v = state(k);
    const auto t0 = std::chrono::steady_clock::now();
    r.sup->cycle(v, nullptr, false);
    r.us.push_back(std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count());
  }
  const char* names[2] = {"joint-space model (as joint_pd runs)", "full model set (as a task-space controller gets)"};
  double p50[2];
  for (int m = 0; m < 2; ++m) {
    std::vector<double>& us = runs[m].us;
    std::sort(us.begin(), us.end());
    p50[m] = us[us.size() / 2];
    std::printf("supervisor cycle, iiwa14, joint_pd, %s, %zu cycles: p50 %.2f us  p99 %.2f us  max %.2f us\n",
                names[m], us.size(), p50[m], us[us.size() * 99 / 100], us.back());
  }
  std::printf("joint-space / full: %.2f\n", p50[0] / p50[1]);
  return 0;
}
