// SmoothnessMeter (tools/torquelab/smoothness.h) on hand-made command sequences whose figures
// are known by construction: the steps are chosen, so p99, shares, the blend's largest step and
// the impact window are counted by hand.
#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <random>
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

// The torque's RMS above 100 Hz against Parseval's closed forms. `signal(j, k)` is joint j's
// torque at command k, sampled every `dt` s (HAL time), in one phase.
SmoothnessPhase one_phase(int joints, int commands, double dt, const std::function<double(int, int)>& signal) {
  SmoothnessMeter m;
  m.on_status("hybrid_force_position", 0, false, 0);
  std::vector<double> tau(static_cast<size_t>(joints));
  for (int k = 0; k < commands; ++k) {
    for (int j = 0; j < joints; ++j) tau[static_cast<size_t>(j)] = signal(j, k);
    m.on_command(k, k * dt, tau);
  }
  const auto ph = m.phases();
  EXPECT_EQ(ph.size(), 1u);
  return ph.empty() ? SmoothnessPhase{} : ph[0];
}

constexpr double kPi = 3.14159265358979323846;

// A·cos(2π·200 Hz·t) on joint 2, riding on large slow torques (gravity-like offset, a ramp, a
// 1 Hz swing of 20 N·m) on every joint: RMS A/√2, and only joint 2's counts (the largest joint).
TEST(Smoothness, ASineAbove100HzGivesItsRmsAndSlowTorqueGivesNone) {
  const double A = 0.3;
  const auto ph = one_phase(3, 5000, 1e-3, [&](int j, int k) {
    const double t = k * 1e-3;
    const double slow = 40.0 - 2.0 * t + 20 * std::sin(2 * kPi * 1.0 * t + j);
    return slow + (j == 1 ? A * std::cos(2 * kPi * 200.0 * t) : 0.0);
  });
  EXPECT_EQ(ph.hf_segments, (5000 - 256) / 128 + 1);
  EXPECT_NEAR(ph.hf_rms, A / std::sqrt(2.0), 0.02 * A / std::sqrt(2.0));

  // 20 Hz at 5 N·m, plus the slow part: nothing above 100 Hz (leakage below 0.1 % of it).
  const auto low = one_phase(2, 5000, 1e-3, [&](int j, int k) {
    const double t = k * 1e-3;
    return 40.0 - 2.0 * t + 20 * std::sin(2 * kPi * t + j) + 5 * std::sin(2 * kPi * 20.0 * t);
  });
  EXPECT_LT(low.hf_rms, 5e-3);
  EXPECT_GE(low.hf_rms, 0.0);
}

// Chatter: τ alternating ±a about its mean every cycle (the buzz the CAN path showed) is all at
// the Nyquist frequency: RMS a. The sample rate is the commands' own: the same samples 10 ms
// apart (fs = 100 Hz) hold nothing above 100 Hz.
TEST(Smoothness, ChatterEveryCycleIsAllAbove100HzAndTheRateIsTheCommandsOwn) {
  const double a = 0.18;
  const auto chatter = one_phase(7, 3000, 1e-3, [&](int j, int k) { return 10.0 * j + (k % 2 ? a : -a); });
  EXPECT_NEAR(chatter.hf_rms, a, 0.01 * a);
  const auto slow = one_phase(7, 3000, 1e-2, [&](int j, int k) { return 10.0 * j + (k % 2 ? a : -a); });
  EXPECT_NEAR(slow.hf_rms, 0.0, 1e-12);
}

// White noise of standard deviation σ at 1 kHz spreads evenly to 500 Hz: 80 % of its power lies
// above 100 Hz, an RMS of σ·√0.8 (20 s: 155 segments, a few % of scatter).
TEST(Smoothness, WhiteNoiseHasFourFifthsOfItsPowerAbove100Hz) {
  std::mt19937 rng(21);
  std::normal_distribution<double> noise(0.0, 0.05);
  std::vector<double> x(20000);
  for (double& v : x) v = noise(rng);
  const auto ph = one_phase(1, 20000, 1e-3, [&](int, int k) { return 5.0 + x[static_cast<size_t>(k)]; });
  EXPECT_NEAR(ph.hf_rms, 0.05 * std::sqrt(0.8), 0.05 * 0.05 * std::sqrt(0.8));
}

// Too short a phase (fewer than 256 consecutive commands), and a run cut by lost commands and an
// impact window into pieces shorter than a segment: no figure, said as < 0, never a zero.
TEST(Smoothness, NoSegmentNoFigure) {
  const auto shortp = one_phase(2, 255, 1e-3, [](int, int k) { return k % 2 ? 1.0 : -1.0; });
  EXPECT_EQ(shortp.hf_segments, 0);
  EXPECT_LT(shortp.hf_rms, 0);

  SmoothnessMeter m;
  m.on_status("computed_torque", 0, false, 0);
  std::vector<double> tau = {0.0};
  for (int k = 0; k < 600; ++k) {
    if (k == 200 || k == 400) continue;  // two lost commands: runs of 200, 199, 199
    tau[0] = k % 2 ? 1.0 : -1.0;
    m.on_command(k, k * 1e-3, tau);
  }
  EXPECT_LT(m.phases().at(0).hf_rms, 0);
  EXPECT_NEAR(m.phases().at(0).t1, 0.599, 1e-12);
}

}  // namespace
}  // namespace torquelab::cli
