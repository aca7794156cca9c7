// SmoothnessMeter (tools/torquelab/smoothness.h) on hand-made command sequences whose figures
// are known by construction: the steps are chosen, so p99, shares, the blend's largest step and
// the impact window are counted by hand.
#include <gtest/gtest.h>

#include <vector>

#include "torquelab/smoothness.h"

namespace torquelab::cli {
namespace {

// 1000 steps on joint 2 of a 3-joint command: 985 of 0.1, 10 of 0.6, 5 at the rate limit 1.0.
// Nearest-rank p99 = the 990th smallest = 0.6; above 0.5: 15; at the limit: 5.
TEST(Smoothness, PercentileSharesAndRateLimitByConstruction) {
  SmoothnessMeter m;
  m.set_rate_step(1.0);
  m.on_status("joint_pd", 0, false, 7);
  std::vector<double> tau = {0, 0, 0};
  m.on_command(0, 0, tau);
  for (int k = 1; k <= 1000; ++k) {
    const double step = k <= 985 ? 0.1 : k <= 995 ? 0.6 : 1.0;
    tau[1] += (k % 2 ? 1 : -1) * step;  // the sign alternates: |Δτ| counts, not Δτ
    tau[0] += 0.01;                     // a smaller change on another joint: the largest joint's counts
    m.on_command(k, k * 1e-3, tau);
    if (k == 500) m.on_status("joint_pd", 0.5, false, 9);
  }
  const auto ph = m.phases();
  ASSERT_EQ(ph.size(), 1u);
  EXPECT_EQ(ph[0].cycles, 1000);
  EXPECT_NEAR(ph[0].p99, 0.6, 1e-12);
  EXPECT_EQ(ph[0].above, 15);
  EXPECT_NEAR(ph[0].above_share(), 0.015, 1e-12);
  EXPECT_EQ(ph[0].limited, 5);
  EXPECT_EQ(ph[0].cut, 2);  // the supervisor's counter went 7 → 9 within the phase
  EXPECT_NEAR(ph[0].max, 1.0, 1e-12);
  EXPECT_LT(ph[0].blend_max, 0);  // no cross-fade
}

// A command the logger lost (state_seq jumps) is no step; steps while a cross-fade runs give the
// blend's largest; the 50 ms after a contact begins (force through 1 N) are counted apart, and a
// force chattering about 1 N (never below 0.5 N) does not begin a second contact.
TEST(Smoothness, GapsBlendAndImpactWindow) {
  SmoothnessMeter m;
  m.on_status("computed_torque", 0, false, 0);
  std::vector<double> tau = {0};
  m.on_command(0, 0.000, tau);
  tau[0] = 0.2;
  m.on_command(1, 0.001, tau);  // step 0.2
  tau[0] = 5.0;
  m.on_command(3, 0.003, tau);  // seq 2 lost: no step
  m.on_status("hybrid_force_position", 0.003, true, 0);
  tau[0] = 5.3;
  m.on_command(4, 0.004, tau);  // step 0.3, during the blend
  m.on_status("hybrid_force_position", 0.005, false, 0);
  tau[0] = 5.35;
  m.on_command(5, 0.005, tau);  // step 0.05, after it
  for (int k = 6; k <= 200; ++k) {
    const double t = k * 1e-3;
    if (k == 10) m.on_contact_force(t, 1.5);  // contact begins: [0.010, 0.060] is the impact window
    if (k == 20) m.on_contact_force(t, 0.8);  // chatter above 0.5 N: the same contact
    if (k == 70) m.on_contact_force(t, 1.2);
    tau[0] += t <= 0.060 && t >= 0.010 ? 0.9 : 0.01;
    m.on_command(k, t, tau);
  }
  const auto ph = m.phases();
  ASSERT_EQ(ph.size(), 2u);
  EXPECT_EQ(ph[0].controller, "computed_torque");
  EXPECT_EQ(ph[0].cycles, 1);
  EXPECT_NEAR(ph[0].max, 0.2, 1e-12);
  EXPECT_EQ(ph[1].impact_cycles, 51);  // k = 10..60
  EXPECT_NEAR(ph[1].impact_max, 0.9, 1e-9);
  EXPECT_EQ(ph[1].cycles, 2 + (9 - 6 + 1) + (200 - 61 + 1));
  EXPECT_EQ(ph[1].above, 0);
  EXPECT_NEAR(ph[1].blend_max, 0.3, 1e-9);
}

}  // namespace
}  // namespace torquelab::cli
