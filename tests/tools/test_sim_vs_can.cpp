// DESIGN §4: the same experiment gives the same motion through `--backend sim` and through
// `--backend can` on the drive emulator (torquelab-arm-emulator: CiA 402 drives and the ATI
// sensor on hub buses, backed by the same Simbody plant), up to the one-cycle delay the SYNC
// scheme adds. One experiment file, run twice by `torquelab experiment`, recordings compared.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <lcm/lcm-cpp.hpp>
#include <string>
#include <vector>

#include "lcmtypes/channels.h"
#include "torquelab/hal_status_t.hpp"
#include "torquelab/joint_state_t.hpp"

namespace torquelab::test {
namespace {
namespace fs = std::filesystem;
const std::string kBin = TORQUELAB_BINARY_DIR;
const std::string kSrc = TORQUELAB_SOURCE_DIR;

int run(const std::string& args, std::string* out) {
  const std::string cmd = kBin + "/tools/torquelab " + args + " 2>&1";
  FILE* p = ::popen(cmd.c_str(), "r");
  char buf[512];
  while (std::fgets(buf, sizeof buf, p)) *out += buf;
  const int rc = ::pclose(p);
  return WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
}

struct Recording {
  double goal_t = -1;                                  // s, log clock: the goal set-point went out
  std::vector<std::pair<double, std::vector<double>>> q;  // log clock, joint positions
  std::string backend;
};

Recording read_log(const fs::path& dir) {
  Recording r;
  for (const auto& e : fs::directory_iterator(dir)) {
    if (e.path().extension() != ".lcmlog") continue;
    lcm::LogFile log(e.path().string(), "r");
    while (const lcm::LogEvent* ev = log.readNextEvent()) {
      const double t = ev->timestamp * 1e-6;
      if (ev->channel == channels::setpoint("ARM") && r.goal_t < 0) r.goal_t = t;
      if (ev->channel == channels::joint_state("ARM")) {
        joint_state_t m;
        if (m.decode(ev->data, 0, ev->datalen) == ev->datalen) r.q.emplace_back(t, m.position);
      }
      if (ev->channel == channels::hal_status("ARM") && r.backend.empty()) {
        hal_status_t h;
        if (h.decode(ev->data, 0, ev->datalen) == ev->datalen) r.backend = h.backend;
      }
    }
  }
  return r;
}

const std::vector<double>& at(const Recording& r, double t) {
  auto it = std::lower_bound(r.q.begin(), r.q.end(), t, [](const auto& s, double x) { return s.first < x; });
  if (it == r.q.end()) --it;
  return it->second;
}

TEST(SimVsCan, TheSameExperimentGivesTheSameMotionOnBothBackends) {
  const fs::path d = fs::temp_directory_path() / ("torquelab_sim_vs_can_" + std::to_string(::getpid()));
  fs::create_directories(d);
  const std::vector<double> goal = {0.2, 0.6, 0.0, -1.6, 0.0, 0.8, 0.0};
  const fs::path file = d / "reach.yaml";
  std::ofstream(file) << "name: reach\nrobot: " << kSrc << "/robots/iiwa14/robot.yaml\nbackend: sim\n"
                      << "hal: {watchdog_ms: 100}\n"
                      << "steps:\n  - enable\n  - switch: {to: joint_pd, blend_ms: 100}\n"
                      << "  - goal: {joint: [0.2, 0.6, 0, -1.6, 0, 0.8, 0], duration: 1}\n"
                      << "  - wait: 2\n  - disable\n";
  std::string out_sim, out_can;
  ASSERT_EQ(run("experiment " + file.string() + " --no-rt --runs " + (d / "sim").string() + " --plots " +
                    (d / "plots").string() + " --lcm-url 'udpm://239.255.76.67:7876?ttl=0'",
                &out_sim),
            0)
      << out_sim;
  // The one word: the file is unchanged; --backend can (+ --emulate on a machine without the arm).
  // The CAN HAL is the bus master: it runs at SCHED_FIFO where permitted (a late SYNC is what a
  // drive would fault on), as torquelab-arm-emulator does; the sim run needs no priority.
  ASSERT_EQ(run("experiment " + file.string() + " --backend can --emulate --runs " + (d / "can").string() +
                    " --plots " + (d / "plots").string() + " --lcm-url 'udpm://239.255.76.67:7877?ttl=0'",
                &out_can),
            0)
      << out_can;
  const Recording sim = read_log(d / "sim"), can = read_log(d / "can");
  EXPECT_EQ(sim.backend, "sim");
  ASSERT_EQ(can.backend, "can") << "the second run must go through the CAN backend";
  ASSERT_GT(sim.goal_t, 0);
  ASSERT_GT(can.goal_t, 0);

  double worst = 0, worst_final_sim = 0, worst_final_can = 0;
  for (double tau = 0.1; tau <= 1.9; tau += 0.1) {
    const auto &a = at(sim, sim.goal_t + tau), &b = at(can, can.goal_t + tau);
    for (int i = 0; i < 7; ++i) worst = std::max(worst, std::abs(a[i] - b[i]));
  }
  const auto &fa = at(sim, sim.goal_t + 1.9), &fb = at(can, can.goal_t + 1.9);
  for (int i = 0; i < 7; ++i) {
    worst_final_sim = std::max(worst_final_sim, std::abs(fa[i] - goal[i]));
    worst_final_can = std::max(worst_final_can, std::abs(fb[i] - goal[i]));
  }
  std::printf("sim vs can: largest joint difference over the motion %.2e rad; final error sim %.2e, can %.2e rad\n",
              worst, worst_final_sim, worst_final_can);
  EXPECT_LT(worst_final_sim, 0.01);
  EXPECT_LT(worst_final_can, 0.01);
  // 1 s quintic of 0.2 rad: peak speed 0.375 rad/s, so a few ms of timing between the two runs
  // (goal hand-over, the one-cycle SYNC delay) are ~1e-3 rad. Measured alone: 0.8–3.1e-3 rad.
  EXPECT_LT(worst, 5e-3) << "the two backends should move the arm alike";
  fs::remove_all(d);
}

}  // namespace
}  // namespace torquelab::test
