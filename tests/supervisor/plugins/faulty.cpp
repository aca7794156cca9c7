// Test plugin `faulty`: holds the pose it started at (like hold), until its parameter `mode`
// makes it misbehave: 1 throws from update(), 2 returns NaN, 3 busy-waits `overrun_ms`.
#include <time.h>

#include <chrono>
#include <thread>
#include <cmath>
#include <stdexcept>

#include "controllers/controller.h"

namespace {
using namespace torquelab;

class Faulty : public Controller {
 public:
  enum { kMode, kOverrunMs };
  ControllerInfo info() const override {
    return {"faulty",
            "test-1",
            {{"mode", 0, 0, 4, "1", "0 ok, 1 throw, 2 NaN, 3 overrun (busy), 4 blocked (sleeps)"},
             {"overrun_ms", 2, 0, 20, "ms", "busy time (mode 3) or sleep (mode 4) per update"}}};
  }
  void configure(const ControllerContext& ctx) override {
    K_ = Eigen::Map<const Eigen::VectorXd>(ctx.robot.config.stiffness.data(), ctx.num_joints);
    D_ = Eigen::Map<const Eigen::VectorXd>(ctx.robot.config.damping.data(), ctx.num_joints);
  }
  void start(const ControlInput& in) override { q0_ = in.q(); }
  static double thread_cpu_s() {
    timespec ts{};
    ::clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
    return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
  }
  void update(const ControlInput& in, ControlOutput& out) override {
    out.tau = in.model->g + K_.cwiseProduct(q0_ - in.q()) - D_.cwiseProduct(in.qd());
    const int mode = static_cast<int>(in.params[kMode]);
    if (mode == 1) throw std::runtime_error("faulty plugin: thrown on purpose");
    if (mode == 2) out.tau[0] = std::nan("");
    // Mode 3 burns `overrun_ms` of this thread's CPU time, the clock the supervisor's deadline
    // judges: a busy wait on the wall clock would count for less whenever a loaded host takes the
    // core away mid-wait (under ctest -j2 three cycles in a row then were not all overruns).
    if (mode == 3) {
      const double start = thread_cpu_s();
      while (thread_cpu_s() - start < in.params[kOverrunMs] * 1e-3) {
      }
    }
    // Mode 4 stands in for a controller thread that is preempted (another process has the
    // core): wall time passes, the thread computes nothing.
    if (mode == 4)
      std::this_thread::sleep_for(std::chrono::microseconds(static_cast<int>(in.params[kOverrunMs] * 1000)));
  }

 private:
  VectorN K_, D_, q0_;
};

}  // namespace

TORQUELAB_CONTROLLER(Faulty)
