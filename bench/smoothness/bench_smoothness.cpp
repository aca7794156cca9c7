// Issue 21's smoothness table: every shipped plugin on every shipped robot it supports, with its
// shipped parameters, on the realistic plant (the shipped robot.yaml), through the real HAL and
// supervisor (and for the iiwa14, which has a can.yaml, through `torquelab up --backend can
// --emulate`: the CAN master over the emulated arm), in lockstep and in real time, on the standard
// goal set of tests/controllers/defaults_rig.h (a joint move; a 1.4–1.7 cm pose step; then a
// posture move for nullspace, a 10 N press on the table for hybrid_force_position).
//
// Per run, from the commands the run recorded (the largest joint's |Δτ| between consecutive
// commands, from 0.2 s after the switch, the 50 ms after a contact began left out): p99, the share
// above 0.5 N·m, the share the torque-rate limit cut (also with the impact's 50 ms), the torque's RMS above 100 Hz, and the
// largest step inside the switch's 200 ms blend. Against issue 21's targets: p99 ≤ 0.2 N·m, above
// 0.5 N·m in ≤ 1 % of cycles, rate-limited ≤ 0.5 %, every blend ≤ 0.15 N·m.
//
//   build/bench/smoothness/bench_smoothness [--csv FILE] [--gtest_filter=*realtime*]
//
// Real time depends on the host (a late HAL cycle is a late sample): a benchmark, run by hand,
// its table recorded in bench/README.md with the date and the load. Lockstep rows are
// deterministic and the same runs as test_robustness's realistic rows. A run that falls back,
// trips the HAL or is refused a goal fails; a target missed is reported (MISSES), not failed.
#include <cstring>
#include <fstream>

#include "controllers/defaults_rig.h"

namespace torquelab::testing {
namespace {

constexpr double kRateLimitedTarget = 0.005;  // of the cycles under the plugin
constexpr double kBlendTarget = 0.15;         // N·m per cycle inside a blend

struct Row {
  std::string robot, plugin, path, mode;
  CaseResult r;
};
std::vector<Row>& rows() {
  static std::vector<Row> all;
  return all;
}
std::string g_csv;

std::string misses(const CaseResult& r) {
  std::string m;
  auto add = [&](const char* what) { m += (m.empty() ? "" : ", ") + std::string(what); };
  if (r.smooth.p99 > kSmoothP99) add("p99");
  if (r.smooth.above > kSmoothAboveShare) add("above 0.5 N·m");
  if (r.rate_limited_after_impact > kRateLimitedTarget) add("rate-limited");
  if (r.blend_max > kBlendTarget) add("blend");
  return m;
}

class Smooth : public ::testing::TestWithParam<Case> {};

TEST_P(Smooth, OnTheRealisticPlant) {
  const Case c = GetParam();
  CaseResult r;
  run_case(c, c.robot, r);
  if (HasFatalFailure()) return;
  ASSERT_EQ(r.goal_refused, "") << "a goal of the set was refused";
  ASSERT_FALSE(r.refused) << r.message;
  const std::string path = c.can ? "can" : "sim";
  const std::string miss = misses(r);
  std::printf(
      "SMOOTH %-12s %-22s %-3s %-8s p99 %.3f N·m  above 0.5 N·m %.2f %% of %d  rate-limited %.2f %% (%.2f %% with the impact)  blend max %.3f "
      "N·m  >100 Hz %.4f N·m  %s\n",
      c.robot, c.plugin, path.c_str(), c.mode, r.smooth.p99, 100 * r.smooth.above, r.smooth.cycles,
      100 * r.rate_limited_after_impact, 100 * r.rate_limited, r.blend_max, r.smooth.hf_rms, miss.empty() ? "meets" : ("MISSES " + miss).c_str());
  rows().push_back({c.robot, c.plugin, path, c.mode, r});
  EXPECT_EQ(r.fallbacks, 0) << r.fallback_reason;
  EXPECT_EQ(r.active, c.plugin);
  EXPECT_EQ(r.hal_state, int(hal_status_t::STATE_ENABLED)) << r.hal_reason;
}

// The supported combinations (test_defaults.cpp lists the refused ones and their reasons).
std::vector<Case> cases() {
  const std::vector<std::pair<const char*, const char*>> combos = {
      {"iiwa14", "joint_pd"},          {"iiwa14", "computed_torque"},
      {"iiwa14", "nullspace"},         {"iiwa14", "hybrid_force_position"},
      {"iiwa14_6dof", "joint_pd"},     {"iiwa14_6dof", "computed_torque"},
      {"iiwa14_6dof", "hybrid_force_position"}, {"planar2", "joint_pd"},
      {"planar2", "computed_torque"},  {"planar3", "joint_pd"},
      {"planar3", "computed_torque"},  {"planar3", "nullspace"}};
  std::vector<Case> out;
  int port = 8101;
  for (const char* mode : {"lockstep", "realtime"}) {
    for (const auto& [robot, plugin] : combos) out.push_back(Case{robot, plugin, port++, nullptr, false, "realistic", mode});
    for (const auto& [robot, plugin] : combos)
      if (std::strcmp(robot, "iiwa14") == 0) out.push_back(Case{robot, plugin, port++, nullptr, true, "realistic", mode});
  }
  return out;
}

INSTANTIATE_TEST_SUITE_P(EveryPluginEveryRobot, Smooth, ::testing::ValuesIn(cases()), [](const auto& info) {
  std::string s = std::string(info.param.robot) + "_" + info.param.plugin + (info.param.can ? "_can_" : "_sim_") +
                  info.param.mode;
  for (char& ch : s)
    if (!std::isalnum(static_cast<unsigned char>(ch))) ch = '_';
  return s;
});

/// The table, in bench/README.md's form, and the CSV (--csv).
class Report : public ::testing::Environment {
 public:
  void TearDown() override {
    if (rows().empty()) return;
    std::printf("\n| robot | plugin | path | timing | p99 \\|Δτ\\| (N·m) | > 0.5 N·m | rate-limited (with the impact) | blend max (N·m) | "
                ">100 Hz RMS (N·m) | targets |\n|---|---|---|---|---|---|---|---|---|---|\n");
    for (const Row& w : rows()) {
      const std::string m = misses(w.r);
      std::printf("| %s | %s | %s | %s | %.3f | %.2f %% | %.2f %% (%.2f %%) | %.3f | %.4f | %s |\n", w.robot.c_str(),
                  w.plugin.c_str(), w.path.c_str(), w.mode.c_str(), w.r.smooth.p99, 100 * w.r.smooth.above,
                  100 * w.r.rate_limited_after_impact, 100 * w.r.rate_limited, w.r.blend_max, w.r.smooth.hf_rms, m.empty() ? "met" : ("**missed: " + m + "**").c_str());
    }
    if (g_csv.empty()) return;
    std::ofstream f(g_csv);
    f << "robot,plugin,path,timing,p99_dtau_Nm,above_0_5_share,rate_limited_share,rate_limited_share_with_impact,blend_max_Nm,hf_rms_Nm,cycles,misses\n";
    for (const Row& w : rows())
      f << w.robot << ',' << w.plugin << ',' << w.path << ',' << w.mode << ',' << w.r.smooth.p99 << ','
        << w.r.smooth.above << ',' << w.r.rate_limited_after_impact << ',' << w.r.rate_limited << ',' << w.r.blend_max << ',' << w.r.smooth.hf_rms << ','
        << w.r.smooth.cycles << ",\"" << misses(w.r) << "\"\n";
    std::printf("wrote %s\n", g_csv.c_str());
  }
};

}  // namespace
}  // namespace torquelab::testing

int main(int argc, char** argv) {
  ::testing::InitGoogleTest(&argc, argv);
  for (int i = 1; i < argc; ++i) {
    if (std::strcmp(argv[i], "--csv") == 0 && i + 1 < argc) {
      torquelab::testing::g_csv = argv[++i];
    } else {
      std::fprintf(stderr, "bench_smoothness: unknown argument '%s' (expected --csv FILE or --gtest_* flags)\n",
                   argv[i]);
      return 2;
    }
  }
  ::testing::AddGlobalTestEnvironment(new torquelab::testing::Report);
  return RUN_ALL_TESTS();
}
