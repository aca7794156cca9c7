// SafetyCore alone: every rule of docs/architecture.md §3 with synthetic time and a closed-form gravity.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <vector>

#include "hal/safety.h"

using namespace torquelab::hal;

namespace {

// g(q) = [3 sin q0, 0.5 cos q1]: a closed form the expectations are computed from.
struct FormulaGravity : GravitySource {
  void gravity(std::span<const double> q, std::span<double> g) override {
    g[0] = 3.0 * std::sin(q[0]);
    g[1] = 0.5 * std::cos(q[1]);
  }
};

SafetyConfig two_joints() {
  SafetyConfig c;
  c.joint_names = {"j1", "j2"};
  c.torque_limit = {10, 5};
  c.velocity_limit = {2, 3};
  c.soft_min = {-1, -2};
  c.soft_max = {1, 2};
  c.hold_damping = {2, 4};
  c.torque_rate_limit = 1000;  // N·m/s at 1 ms: 1 N·m per cycle
  c.period = 1e-3;
  c.watchdog_timeout = 0.02;
  return c;
}

struct Fixture : ::testing::Test {
  FormulaGravity gravity;
  SafetyCore core;
  std::vector<JointSample> s{2};
  std::vector<DriveState> drives{2, DriveState::Enabled};
  std::vector<double> tau{0, 0};
  double t = 0;
  int64_t seq = 0;
  // g(q) = [0, 0] at s: hold torque 0 until a test moves q.
  explicit Fixture(SafetyConfig config = two_joints()) : core(std::move(config), &gravity, 42) {
    s[1].position = M_PI / 2;
  }

  int64_t acquire(const char* who = "sup") {
    auto r = core.on_request({1, int8_t(RequestKind::Acquire), who, 0}, t);
    EXPECT_TRUE(r.ok) << r.message;
    return core.lease();
  }
  void enable() {
    auto r = core.on_request({2, int8_t(RequestKind::Enable), "sup", core.lease()}, t);
    ASSERT_TRUE(r.ok) << r.message;
  }
  // One cycle 1 ms later: state `seq` published, returns the drive mode.
  DriveMode step() {
    t += 1e-3;
    core.on_state_published(++seq);
    return core.cycle(s, drives, t, tau);
  }
  Rejection send(std::vector<double> torque, int64_t lease, int64_t state_seq, int32_t n = -1) {
    CommandView c{state_seq, lease, n < 0 ? int32_t(torque.size()) : n, torque};
    return core.on_command(c, t);
  }
};

TEST_F(Fixture, StartsDisabledAndRejectsCommandsBeforeEnable) {
  EXPECT_EQ(core.state(), HalState::Disabled);
  const int64_t lease = acquire();
  EXPECT_NE(lease, 0);
  EXPECT_EQ(step(), DriveMode::Off);
  EXPECT_EQ(send({0.5, 0.5}, lease, seq), Rejection::NotEnabled);
  EXPECT_EQ(core.counters().rejected_not_enabled, 1);
  EXPECT_EQ(step(), DriveMode::Off);
  EXPECT_EQ(tau, (std::vector<double>{0, 0}));
  EXPECT_EQ(core.counters().commands_accepted, 0);
}

TEST_F(Fixture, AcceptedCommandIsAppliedExactly) {
  const int64_t lease = acquire();
  enable();
  step();
  EXPECT_EQ(send({0.25, -0.75}, lease, seq), Rejection::None);
  EXPECT_EQ(step(), DriveMode::Torque);
  EXPECT_EQ(tau, (std::vector<double>{0.25, -0.75}));
  EXPECT_EQ(core.counters().commands_accepted, 1);
}

// Each rejection reason: not applied (the output stays the previous command) and its own
// counter rises, no other counter moves.
TEST_F(Fixture, EveryRejectionReasonIsNotAppliedAndCounted) {
  const int64_t lease = acquire();
  enable();
  step();
  ASSERT_EQ(send({0.5, 0.5}, lease, seq), Rejection::None);
  step();
  const std::vector<double> applied = tau;
  const double nan = std::numeric_limits<double>::quiet_NaN(), inf = std::numeric_limits<double>::infinity();

  EXPECT_EQ(send({0.9, 0.9}, lease + 1, seq), Rejection::ForeignLease);
  EXPECT_EQ(send({0.9, 0.9, 0.9}, lease, seq), Rejection::JointCount);
  EXPECT_EQ(send({0.9, 0.9}, lease, seq, 3), Rejection::JointCount);  // header says 3, array has 2
  EXPECT_EQ(send({0.9, nan}, lease, seq), Rejection::NonFinite);
  EXPECT_EQ(send({-inf, 0.9}, lease, seq), Rejection::NonFinite);
  EXPECT_EQ(send({0.9, 0.9}, lease, seq - 2), Rejection::Stale);  // older than last accepted
  EXPECT_EQ(send({0.9, 0.9}, lease, seq + 5), Rejection::Stale);  // a state never published
  step();
  EXPECT_EQ(tau, applied);
  const auto& c = core.counters();
  EXPECT_EQ(c.rejected_foreign_lease, 1);
  EXPECT_EQ(c.rejected_joint_count, 2);
  EXPECT_EQ(c.rejected_non_finite, 2);
  EXPECT_EQ(c.rejected_stale, 2);
  EXPECT_EQ(c.rejected_not_enabled, 0);
  EXPECT_EQ(c.commands_accepted, 1);
  EXPECT_EQ(core.state(), HalState::Enabled);
}

TEST_F(Fixture, LeaseProtocol) {
  const int64_t lease = acquire("sup");
  EXPECT_EQ(core.lease_holder(), "sup");
  // The holder asking again gets the same lease; another requester is refused.
  EXPECT_TRUE(core.on_request({3, int8_t(RequestKind::Acquire), "sup", 0}, t).ok);
  EXPECT_EQ(core.lease(), lease);
  auto r = core.on_request({4, int8_t(RequestKind::Acquire), "cli", 0}, t);
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.message.find("sup"), std::string::npos) << r.message;
  // ENABLE and RELEASE need the current lease.
  EXPECT_FALSE(core.on_request({5, int8_t(RequestKind::Enable), "cli", 0}, t).ok);
  EXPECT_FALSE(core.on_request({6, int8_t(RequestKind::Release), "cli", lease + 1}, t).ok);
  enable();
  EXPECT_TRUE(core.on_request({7, int8_t(RequestKind::Release), "sup", lease}, t).ok);
  EXPECT_EQ(core.lease(), 0);
  EXPECT_EQ(core.state(), HalState::Hold);  // nobody may command any more
  EXPECT_EQ(send({0.1, 0.1}, lease, seq), Rejection::ForeignLease);
  // A fresh grant is a different id.
  EXPECT_TRUE(core.on_request({8, int8_t(RequestKind::Acquire), "cli", 0}, t).ok);
  EXPECT_NE(core.lease(), lease);
}

TEST_F(Fixture, TorqueIsSaturatedAtTheLimit) {
  const int64_t lease = acquire();
  enable();
  step();
  ASSERT_EQ(send({50, -50}, lease, seq), Rejection::None);
  for (int k = 0; k < 15; ++k) step();  // past the rate-limited ramp (10 cycles to 10 N·m)
  EXPECT_EQ(tau, (std::vector<double>{10, -5}));
  EXPECT_EQ(core.counters().torque_saturations, 2 * 15);  // both joints, every cycle
}

TEST_F(Fixture, RateLimitSpreadsAStepWithTheExactPerCycleBound) {
  const int64_t lease = acquire();
  enable();
  step();
  ASSERT_EQ(send({0, 0}, lease, seq), Rejection::None);
  step();
  ASSERT_EQ(send({7.5, -2.5}, lease, seq), Rejection::None);
  // bound = torque_rate_limit · period = 1000 N·m/s · 1 ms = 1 N·m per cycle
  const std::vector<std::vector<double>> expected = {{1, -1},   {2, -2},   {3, -2.5},   {4, -2.5},  {5, -2.5},
                                                     {6, -2.5}, {7, -2.5}, {7.5, -2.5}, {7.5, -2.5}};
  for (const auto& e : expected) {
    step();
    EXPECT_NEAR(tau[0], e[0], 1e-12);
    EXPECT_NEAR(tau[1], e[1], 1e-12);
  }
  EXPECT_EQ(core.counters().rate_limited, 7 + 2);
}

TEST_F(Fixture, HoldTorqueIsGravityPlusDamping) {
  acquire();
  s[0] = {0.3, 0.1, 0};
  s[1] = {-0.2, -0.05, 0};
  EXPECT_TRUE(core.on_request({9, int8_t(RequestKind::Hold), "cli", 0}, t).ok);
  EXPECT_EQ(step(), DriveMode::Torque);
  // τ = g(q) − D q̇, both below the 1 N·m per-cycle bound from 0
  EXPECT_NEAR(tau[0], 3.0 * std::sin(0.3) - 2 * 0.1, 1e-12);
  EXPECT_NEAR(tau[1], 0.5 * std::cos(-0.2) + 4 * 0.05, 1e-12);
}

// Drives engaging (here: HOLD from DISABLED) start the rate limit from the holding torque, and
// that seed obeys the torque limit too: joint 1 moving at 10 rad/s asks for a damping torque of
// −20 N·m, twice its ±10 N·m limit; the output is −10 from the first cycle on, never beyond.
// (Found by tests/fuzz/fuzz_hal_messages: the seed was the unsaturated hold torque, so the first
// ten outputs were −19, −18, … N·m.)
TEST_F(Fixture, EngagingDrivesNeverExceedTheTorqueLimit) {
  acquire();
  s[0] = {0, 10, 0};
  EXPECT_TRUE(core.on_request({9, int8_t(RequestKind::Hold), "cli", 0}, t).ok);
  for (int k = 0; k < 15; ++k) {
    ASSERT_EQ(step(), DriveMode::Torque);
    EXPECT_EQ(tau[0], -10) << "cycle " << k;
    EXPECT_LE(std::abs(tau[1]), 5) << "cycle " << k;
  }
}

TEST_F(Fixture, HoldByQuickStopWhenTheBackendCannotHoldByTorque) {
  SafetyConfig c = two_joints();
  c.hold_by_torque = false;
  SafetyCore hw(c, nullptr, 1);
  hw.on_request({1, int8_t(RequestKind::Estop), "x", 0}, 0);
  EXPECT_EQ(hw.cycle(s, drives, 0.001, tau), DriveMode::QuickStop);
  EXPECT_EQ(tau, (std::vector<double>{0, 0}));
}

TEST_F(Fixture, SoftPositionLimitHoldsAndNamesTheJoint) {
  const int64_t lease = acquire();
  enable();
  step();
  ASSERT_EQ(send({0.1, 0.1}, lease, seq), Rejection::None);
  s[1].position = 2.001;  // j2 soft max is 2
  step();
  EXPECT_EQ(core.state(), HalState::Hold);
  EXPECT_EQ(core.limit_joint(), "j2");
  EXPECT_EQ(core.counters().limit_trips, 1);
  EXPECT_NE(core.state_reason().find("j2"), std::string::npos) << core.state_reason();
  EXPECT_EQ(send({0.1, 0.1}, lease, seq), Rejection::NotEnabled);

  // ENABLE again with j2 still outside: allowed; moving back in is fine, further out is not.
  enable();
  step();
  EXPECT_EQ(core.state(), HalState::Enabled);
  s[1].position = 1.995;
  step();
  EXPECT_EQ(core.state(), HalState::Enabled);
  s[1].position = 2.0;  // soft max again: inside
  step();
  EXPECT_EQ(core.state(), HalState::Enabled);
  s[1].position = 2.002;
  step();
  EXPECT_EQ(core.state(), HalState::Hold);
  EXPECT_EQ(core.counters().limit_trips, 2);
}

TEST_F(Fixture, VelocityLimitHoldsAndNamesTheJoint) {
  const int64_t lease = acquire();
  enable();
  step();
  ASSERT_EQ(send({0.1, 0.1}, lease, seq), Rejection::None);
  s[0].velocity = -2.01;
  step();
  EXPECT_EQ(core.state(), HalState::Hold);
  EXPECT_EQ(core.limit_joint(), "j1");
  EXPECT_NE(core.state_reason().find("velocity"), std::string::npos) << core.state_reason();
}

TEST_F(Fixture, WatchdogHoldsAfterTheTimeoutAndNeedsEnable) {
  const int64_t lease = acquire();
  enable();
  step();
  ASSERT_EQ(send({0.1, 0.1}, lease, seq), Rejection::None);
  for (int k = 1; k <= 19; ++k) {  // 19 ms without a command: still enabled
    step();
    ASSERT_EQ(core.state(), HalState::Enabled) << "at " << k << " ms";
  }
  step();
  step();  // 21 ms: past the 20 ms timeout, caught by the first cycle after it
  EXPECT_EQ(core.state(), HalState::Hold);
  EXPECT_EQ(core.counters().watchdog_trips, 1);
  EXPECT_NE(core.state_reason().find("watchdog"), std::string::npos);
  EXPECT_EQ(send({0.1, 0.1}, lease, seq), Rejection::NotEnabled);
  for (int k = 0; k < 50; ++k) step();
  EXPECT_EQ(core.state(), HalState::Hold);  // stays until ENABLE
  enable();
  step();
  EXPECT_EQ(core.state(), HalState::Enabled);
  EXPECT_EQ(core.counters().watchdog_trips, 1);
}

TEST_F(Fixture, EstopNeedsReset) {
  const int64_t lease = acquire();
  enable();
  step();
  EXPECT_TRUE(core.on_request({1, int8_t(RequestKind::Estop), "button", 0}, t).ok);
  EXPECT_EQ(step(), DriveMode::Torque);  // hold by torque
  EXPECT_EQ(core.state(), HalState::Estop);
  EXPECT_FALSE(core.on_request({2, int8_t(RequestKind::Enable), "sup", lease}, t).ok);
  EXPECT_FALSE(core.on_request({3, int8_t(RequestKind::Disable), "sup", 0}, t).ok);
  EXPECT_FALSE(core.on_request({4, int8_t(RequestKind::Hold), "sup", 0}, t).ok);
  EXPECT_EQ(send({0.1, 0.1}, lease, seq), Rejection::NotEnabled);
  EXPECT_EQ(core.state(), HalState::Estop);
  EXPECT_TRUE(core.on_request({5, int8_t(RequestKind::Reset), "button", 0}, t).ok);
  EXPECT_EQ(core.state(), HalState::Disabled);
  EXPECT_EQ(core.lease(), lease);  // the lease survives the e-stop
  enable();
  EXPECT_EQ(core.state(), HalState::Enabled);
}

// `torquelab estop` asks the HAL itself, then the supervisor, which forwards one of its own: the
// reason keeps naming the first (before: the HAL named 'torquelab-supervisor', the CLI cli:PID).
TEST_F(Fixture, ASecondEstopKeepsTheFirstRequesterInTheReason) {
  acquire();
  enable();
  step();
  EXPECT_TRUE(core.on_request({1, int8_t(RequestKind::Estop), "cli:123", 0}, t).ok);
  const RequestResult again = core.on_request({2, int8_t(RequestKind::Estop), "torquelab-supervisor", 0}, t);
  EXPECT_TRUE(again.ok);
  EXPECT_EQ(core.state(), HalState::Estop);
  EXPECT_EQ(core.state_reason(), "e-stop by 'cli:123'");
  EXPECT_NE(again.message.find("already in e-stop (e-stop by 'cli:123')"), std::string::npos) << again.message;
}

TEST_F(Fixture, DriveFaultLatchesUntilReset) {
  const int64_t lease = acquire();
  enable();
  drives[1] = DriveState::Fault;
  step();
  EXPECT_EQ(core.state(), HalState::Fault);
  EXPECT_NE(core.state_reason().find("j2"), std::string::npos);
  EXPECT_FALSE(core.on_request({2, int8_t(RequestKind::Enable), "sup", lease}, t).ok);
  drives[1] = DriveState::Disabled;
  EXPECT_TRUE(core.on_request({3, int8_t(RequestKind::Reset), "sup", 0}, t).ok);
  EXPECT_EQ(core.state(), HalState::Disabled);
}

TEST_F(Fixture, AnotherHalHeardHoldsAndBlocksEnableForTheWindowThenEnableWorks) {
  const int64_t lease = acquire();
  enable();
  step();
  ASSERT_EQ(send({0.1, 0.1}, lease, seq), Rejection::None);
  core.on_other_owner("robot 'r', backend sim, host h, pid 7", t);
  EXPECT_EQ(core.state(), HalState::Hold);
  EXPECT_EQ(core.state_reason(), "another HAL on these channels: robot 'r', backend sim, host h, pid 7");
  EXPECT_EQ(core.counters().other_owner_heard, 1);
  EXPECT_EQ(step(), DriveMode::Torque);  // holds by torque like every other trip
  // Refused until the rival has been silent for other_owner_window (1 s): just before, refused.
  t += 0.999;
  auto r = core.on_request({3, int8_t(RequestKind::Enable), "sup", lease}, t);
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.message.find("another HAL publishes on these channels (robot 'r', backend sim, host h, pid 7)"),
            std::string::npos)
      << r.message;
  EXPECT_EQ(core.state(), HalState::Hold);
  t += 0.002;
  EXPECT_TRUE(core.on_request({4, int8_t(RequestKind::Enable), "sup", lease}, t).ok);
  EXPECT_EQ(core.state(), HalState::Enabled);
}

TEST_F(Fixture, AnotherHalHeardWhileDisabledLeavesTheStateButStillBlocksEnable) {
  const int64_t lease = acquire();
  core.on_other_owner("x", t);
  EXPECT_EQ(core.state(), HalState::Disabled);
  EXPECT_FALSE(core.on_request({3, int8_t(RequestKind::Enable), "sup", lease}, t + 0.5).ok);
  core.on_other_owner("x", t + 0.9);  // heard again: the window restarts from its last status
  EXPECT_FALSE(core.on_request({4, int8_t(RequestKind::Enable), "sup", lease}, t + 1.5).ok);
  EXPECT_TRUE(core.on_request({5, int8_t(RequestKind::Enable), "sup", lease}, t + 1.91).ok);
}

TEST(SafetyLockstep, OnlyTheCurrentStateMayBeAnswered) {
  SafetyConfig c = two_joints();
  c.lockstep = true;
  FormulaGravity g;
  SafetyCore core(c, &g, 7);
  core.on_request({1, int8_t(RequestKind::Acquire), "sup", 0}, 0);
  core.on_request({2, int8_t(RequestKind::Enable), "sup", core.lease()}, 0);
  core.on_state_published(10);
  const std::vector<double> tq{0.1, 0.1};
  EXPECT_EQ(core.on_command({10, core.lease(), 2, tq}, 0), Rejection::None);
  core.on_state_published(11);
  EXPECT_EQ(core.on_command({10, core.lease(), 2, tq}, 0), Rejection::Stale);  // duplicate answer
  EXPECT_EQ(core.counters().rejected_stale, 1);
}

// ---- contact-force reflex (ft_limits.hal_*) ----

SafetyConfig with_contact_limits() {
  SafetyConfig c = two_joints();
  c.contact_limit = {60, 60, 90, 8, 8, 8};  // fx fy fz (N), tx ty tz (N·m)
  return c;
}

struct ContactFixture : Fixture {
  ContactFixture() : Fixture(with_contact_limits()) {}
  std::vector<double> w = std::vector<double>(6, 0.0);
};

TEST_F(ContactFixture, AWrenchAtTheLimitIsNoTripAndJustAboveHoldsNamingAxisValueAndLimit) {
  const int64_t lease = acquire();
  enable();
  step();
  ASSERT_EQ(send({0.1, 0.1}, lease, seq), Rejection::None);
  w[2] = -90.0;  // exactly the fz limit: inside
  core.check_contact(w, FtStatus::Ok);
  EXPECT_EQ(core.state(), HalState::Enabled);
  w[2] = -90.05;
  core.check_contact(w, FtStatus::Ok);
  EXPECT_EQ(core.state(), HalState::Hold);
  EXPECT_EQ(core.counters().contact_trips, 1);
  const std::string& why = core.state_reason();
  EXPECT_NE(why.find("fz = -90.0"), std::string::npos) << why;  // value, to 0.1 N
  EXPECT_NE(why.find("limit 90.0 N"), std::string::npos) << why;
  EXPECT_EQ(send({0.1, 0.1}, lease, seq), Rejection::NotEnabled);
}

TEST_F(ContactFixture, EachAxisHasItsOwnLimit) {
  const char* names[] = {"fx", "fy", "fz", "tx", "ty", "tz"};
  const double limit[] = {60, 60, 90, 8, 8, 8};
  acquire();
  for (int i = 0; i < 6; ++i) {
    enable();
    step();
    std::fill(w.begin(), w.end(), 0.0);
    w[i] = 0.99 * limit[i];
    core.check_contact(w, FtStatus::Ok);
    ASSERT_EQ(core.state(), HalState::Enabled) << names[i];
    w[i] = -1.01 * limit[i];
    core.check_contact(w, FtStatus::Ok);
    ASSERT_EQ(core.state(), HalState::Hold) << names[i];
    EXPECT_NE(core.state_reason().find(names[i]), std::string::npos) << core.state_reason();
  }
  EXPECT_EQ(core.counters().contact_trips, 6);
}

TEST_F(ContactFixture, SaturationHoldsAFaultOrNaNReadingDoesNotPassUnseen) {
  acquire();
  enable();
  step();
  core.check_contact(w, FtStatus::Fault);  // the supervisor judges a faulty sensor (force controllers)
  EXPECT_EQ(core.state(), HalState::Enabled);
  core.check_contact(w, FtStatus::Saturated);
  EXPECT_EQ(core.state(), HalState::Hold);
  EXPECT_NE(core.state_reason().find("saturated"), std::string::npos) << core.state_reason();
  enable();
  step();
  w[4] = std::numeric_limits<double>::quiet_NaN();
  core.check_contact(w, FtStatus::Ok);
  EXPECT_EQ(core.state(), HalState::Hold);
  EXPECT_EQ(core.counters().contact_trips, 2);
}

TEST_F(ContactFixture, OnlyWhileEnabledAndRecoveryIsEnable) {
  acquire();
  w[0] = 500;
  core.check_contact(w, FtStatus::Ok);  // disabled: the arm is not driven, nothing to do
  EXPECT_EQ(core.state(), HalState::Disabled);
  EXPECT_EQ(core.counters().contact_trips, 0);
  enable();
  step();
  core.check_contact(w, FtStatus::Ok);
  ASSERT_EQ(core.state(), HalState::Hold);
  for (int k = 0; k < 20; ++k) step();
  EXPECT_EQ(core.state(), HalState::Hold);  // stays until ENABLE
  w[0] = 0;
  enable();
  step();
  core.check_contact(w, FtStatus::Ok);
  EXPECT_EQ(core.state(), HalState::Enabled);
}

TEST_F(Fixture, NoContactLimitsMeansNoReflex) {
  acquire();
  enable();
  step();
  std::vector<double> w{1e4, 0, 0, 0, 0, 0};
  core.check_contact(w, FtStatus::Saturated);
  EXPECT_EQ(core.state(), HalState::Enabled);
}

}  // namespace
