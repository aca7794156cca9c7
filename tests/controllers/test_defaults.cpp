// Safe by default (issue 12): every shipped plugin on every shipped robot, with the parameters
// it ships with — no `param` call — through the real HAL (lockstep, 1 kHz) and supervisor, on a
// standard goal set: a joint move (joint_pd), a pose step (task-space plugins), a posture move
// (nullspace) and a 10 N press on the table (hybrid_force_position). Asserted on the recorded
// channels: no fallback, the share of cycles whose command step the torque-rate limit cut
// (counted from the commands themselves: a step of exactly the per-cycle bound), and for the
// press the contact force (F/T minus the tool's weight, by the test's own model) in a ±30 % band
// around the goal once the force ramp is over. A combination the plugin refuses (the robot lacks
// what it needs) must be refused with a reason, and is reported as such. And smooth (issue 21): the
// largest joint's torque change per cycle has p99 ≤ 0.2 N·m and exceeds 0.5 N·m in at most 1 % of
// the cycles, the 50 ms after the press's contact began left out. On the simulation's exact q̇;
// the CAN path's figures are LockstepTour's (docs/velocity.md).
#include "controllers/defaults_rig.h"

namespace torquelab::testing {
namespace {

class Defaults : public ::testing::TestWithParam<Case> {};

TEST_P(Defaults, StableWithShippedParameters) {
  const Case c = GetParam();
  const std::string plugin = c.plugin;
  CaseResult r;
  run_case(c, c.robot, r);
  if (HasFatalFailure()) return;
  ASSERT_EQ(r.goal_refused, "") << "a goal of the set was refused";
  if (r.refused) {
    std::printf("DEFAULTS %-12s %-22s n/a: %s\n", c.robot, c.plugin, r.message.c_str());
    return;
  }
  std::printf(
      "DEFAULTS %-12s %-22s %-3s fallbacks %lld  rate-limited %.2f %% of %.0f cycles (supervisor counter %lld)  "
      "|dtau| p99 %.3f N·m, above 0.5 N·m %.2f %% of %d, >100 Hz %.4f N·m",
      c.robot, c.plugin, c.can ? "can" : "sim", r.fallbacks, 100 * r.rate_limited, (r.t1 - r.t0) * 1e3,
      r.rate_limited_cycles, r.smooth.p99, 100 * r.smooth.above, r.smooth.cycles, r.smooth.hf_rms);
  if (r.press.contact_t >= 0)
    std::printf("  press: force %.2f..%.2f N after the ramp, first-impact peak %.2f N", r.press.band_min,
                r.press.band_max, r.press.peak);
  std::printf("\n");
  EXPECT_EQ(r.fallbacks, 0) << r.fallback_reason;
  EXPECT_EQ(r.fallback_reason, "");
  EXPECT_EQ(r.active, plugin);
  EXPECT_EQ(r.hal_state, int(hal_status_t::STATE_ENABLED)) << r.hal_reason;
  EXPECT_LT(r.rate_limited, kRateLimitedShareBound);
  ASSERT_GT(r.smooth.cycles, 1000) << "commands under the plugin";
  EXPECT_LE(r.smooth.p99, kSmoothP99) << "p99 of the largest joint's |Δτ| per cycle, N·m";
  EXPECT_LE(r.smooth.above, kSmoothAboveShare) << "share of cycles changing a torque by more than 0.5 N·m";
  if (plugin == "hybrid_force_position") {
    ASSERT_GE(r.press.contact_t, 0) << "no contact within 2 s of the press";
    EXPECT_GE(r.press.band_min, 10 * (1 - kForceBand));
    EXPECT_LE(r.press.band_max, 10 * (1 + kForceBand));
    EXPECT_LE(r.press.peak, kImpactPeakBound);
  }
}

INSTANTIATE_TEST_SUITE_P(
    EveryPluginEveryRobot, Defaults,
    ::testing::Values(
        Case{"iiwa14", "joint_pd", 7950, nullptr}, Case{"iiwa14", "computed_torque", 7951, nullptr},
        Case{"iiwa14", "nullspace", 7952, nullptr}, Case{"iiwa14", "hybrid_force_position", 7953, nullptr},
        Case{"iiwa14_6dof", "joint_pd", 7954, nullptr}, Case{"iiwa14_6dof", "computed_torque", 7955, nullptr},
        Case{"iiwa14_6dof", "nullspace", 7956, "needs a redundant arm"},
        Case{"iiwa14_6dof", "hybrid_force_position", 7957, nullptr}, Case{"planar2", "joint_pd", 7958, nullptr},
        Case{"planar2", "computed_torque", 7959, nullptr}, Case{"planar2", "nullspace", 7960, "needs a redundant arm"},
        Case{"planar2", "hybrid_force_position", 7961, "needs a wrist F/T sensor"},
        Case{"planar3", "joint_pd", 7966, nullptr}, Case{"planar3", "computed_torque", 7967, nullptr},
        Case{"planar3", "nullspace", 7968, nullptr},
        Case{"planar3", "hybrid_force_position", 7969, "needs a wrist F/T sensor"},
        // The robot with a can.yaml, on the CAN backend over the emulated arm (lockstep): encoder
        // counts, the drives' torque resolution, the F/T board's counts, the supervisor's observer.
        Case{"iiwa14", "joint_pd", 7935, nullptr, true}, Case{"iiwa14", "computed_torque", 7936, nullptr, true},
        Case{"iiwa14", "nullspace", 7937, nullptr, true},
        Case{"iiwa14", "hybrid_force_position", 7938, nullptr, true}),
    [](const auto& info) {
      std::string s = std::string(info.param.robot) + "_" + info.param.plugin;
      if (info.param.can) s += "_can";
      for (char& ch : s)
        if (!std::isalnum(static_cast<unsigned char>(ch))) ch = '_';
      return s;
    });

}  // namespace
}  // namespace torquelab::testing
