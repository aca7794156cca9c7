// Supervisor cycle compute time (model set + joint_pd + safety shell) on iiwa14, per cycle,
// p50/p99/max over N cycles of a moving state. Run: build/bench/supervisor/bench_supervisor_cycle [N]
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <future>
#include <thread>
#include <vector>

#include "controllers/supervisor/supervisor.h"

int main(int argc, char** argv) {
  using namespace torquelab;
  const int N = argc > 1 ? std::atoi(argv[1]) : 20000;
  const RobotDescription robot = load_robot(std::string(TORQUELAB_SOURCE_DIR) + "/robots/iiwa14/robot.yaml");
  supervisor::Supervisor sup(robot);
  if (!sup.load(std::string(TORQUELAB_BINARY_DIR) + "/plugins/libjoint_pd.so").ok) return 1;
  const int n = robot.config.num_joints();
  std::vector<double> q(robot.config.home), qd(n, 0.0), tau(n, 0.0);
  auto service = std::async(std::launch::async, [&] {
    while (!sup.running()) std::this_thread::sleep_for(std::chrono::milliseconds(1));
    return sup.switch_to("joint_pd", 0).ok;
  });
  std::vector<double> us;
  us.reserve(N);
  for (int64_t k = 0; k < N + 200; ++k) {
    for (int i = 0; i < n; ++i) {
      q[i] = robot.config.home[i] + 0.2 * std::sin(1e-3 * k + i);
      qd[i] = 0.2e-3 * std::cos(1e-3 * k + i) * 1e3;
    }
    supervisor::JointStateView v{1000 * k, k, n, q.data(), qd.data(), tau.data(), tau.data()};
    const auto t0 = std::chrono::steady_clock::now();
    sup.cycle(v, nullptr, false);
    const double dt = std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count();
    if (k >= 200) us.push_back(dt);
    if (k < 200) std::this_thread::sleep_for(std::chrono::microseconds(500));
  }
  if (!service.get() || sup.status().active != "joint_pd") return 1;
  std::sort(us.begin(), us.end());
  std::printf(
      "supervisor cycle (iiwa14, joint_pd, model set incl.), %d cycles: p50 %.2f us  p99 %.2f us  max %.2f us\n", N,
      us[us.size() / 2], us[us.size() * 99 / 100], us.back());
  return 0;
}
