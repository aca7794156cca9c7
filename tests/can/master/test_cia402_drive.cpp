// Cia402Drive on frames: the §8.6 worked example (TPDO1 / RPDO1 golden frames), torque
// saturation, command mapping and fault reporting (docs/canopen.md §7, §8).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "can/canopen/frame_text.h"
#include "hal/can/master/cia402_drive.h"

namespace torquelab::can::master {
namespace {

using canopen::test::parse_frame;

Cia402DriveConfig example() {  // §8.6: 0x6076 = 640 mNm, 0x608F = {65536, 1}, 0x6091 = {100, 1}
  Cia402DriveConfig c;
  c.name = "joint_a1";
  c.node = 5;
  c.inc_per_rev = 65536;
  c.gear_ratio = 100;
  c.rated_torque_mNm = 640;
  return c;
}

TEST(Cia402Drive, WorkedExampleTpdoInSiUnits) {
  Cia402Drive d(example());
  ASSERT_TRUE(d.on_tpdo(parse_frame("185#3702C01DFEFFD6FF"), 0));
  EXPECT_EQ(d.state(), hal::DriveState::Enabled);  // sw 0x0237
  // q = −123456 · 2π / (65536 · 100); τ_joint = −42 ‰ · 0.640 N·m · 100.
  EXPECT_NEAR(d.read().position, -123456 * 2 * M_PI / (65536.0 * 100), 1e-12);
  EXPECT_NEAR(d.read().position, -0.118362, 1e-6);
  EXPECT_NEAR(d.read().torque, -0.042 * 0.640 * 100, 1e-12);
  EXPECT_FALSE(d.on_tpdo(parse_frame("185#3702C01D"), 0));  // shorter than the mapping: ignored
}

constexpr int64_t kMs = 1'000'000;

// q̇ is divided by the time between the SYNCs the samples answer (the master's send times),
// not by a nominal period: a SYNC sent 0.3 ms late, or one whose answer was lost.
TEST(Cia402Drive, VelocityIsTheBackwardDifferenceOverTheRealSyncInterval) {
  Cia402Drive d(example());
  const double rad_per_inc = 2 * M_PI / (65536.0 * 100);
  d.on_tpdo(parse_frame("185#3702000000000000"), 0);        // 0 inc at SYNC t = 0
  EXPECT_EQ(d.read().velocity, 0.0);                        // one sample: no velocity yet
  d.on_tpdo(parse_frame("185#3702E80300000000"), 1 * kMs);  // 1000 inc at 1 ms
  EXPECT_NEAR(d.read().velocity, 1000 * rad_per_inc / 1e-3, 1e-9);
  d.on_tpdo(parse_frame("185#3702D00700000000"), 2'300'000);  // 2000 inc at 2.3 ms (late SYNC)
  EXPECT_NEAR(d.read().velocity, 1000 * rad_per_inc / 1.3e-3, 1e-9);
  d.on_tpdo(parse_frame("185#3702A00F00000000"), 4'300'000);  // 4000 inc; the 3.3 ms answer lost
  EXPECT_NEAR(d.read().velocity, 2000 * rad_per_inc / 2e-3, 1e-9);
  d.on_tpdo(parse_frame("185#3702A80F00000000"), 4'300'000);  // the same SYNC again: position only
  EXPECT_NEAR(d.read().position, 4008 * rad_per_inc, 1e-12);
  EXPECT_NEAR(d.read().velocity, 2000 * rad_per_inc / 2e-3, 1e-9);
}

// The master could not tell which SYNC an answer followed (hold_velocity): the position is
// taken, the velocity kept; once the next answer shows the first was for the SYNC before,
// reattribute() fixes its time and the velocity comes out over the right interval — not the
// half velocity of dividing one cycle's motion by two cycles.
TEST(Cia402Drive, AnAnswerReattributedToTheEarlierSyncGivesTheRightVelocity) {
  Cia402Drive d(example());
  const double rad_per_inc = 2 * M_PI / (65536.0 * 100);
  d.on_tpdo(parse_frame("185#3702000000000000"), 0);
  d.on_tpdo(parse_frame("185#3702E80300000000"), 1 * kMs);  // 1000 inc/ms
  const double v = d.read().velocity;
  d.on_tpdo(parse_frame("185#3702D00700000000"), 3 * kMs, /*hold_velocity=*/true);  // SYNC 2's, late
  EXPECT_EQ(d.read().velocity, v);
  EXPECT_NEAR(d.read().position, 2000 * rad_per_inc, 1e-12);
  d.reattribute(2 * kMs);
  d.on_tpdo(parse_frame("185#3702B80B00000000"), 3 * kMs);  // SYNC 3's: 3000 inc
  EXPECT_NEAR(d.read().velocity, 1000 * rad_per_inc / 1e-3, 1e-9);
  EXPECT_EQ(d.sample_sync_ns(), 3 * kMs);
}

// A TPDO1 of node 5 (statusword 0x0237, torque 0) at `inc` encoder increments.
can_frame tpdo_at(int32_t inc) {
  const auto u = static_cast<uint32_t>(inc);
  char text[40];
  std::snprintf(text, sizeof text, "185#3702%02X%02X%02X%02X0000", u & 0xFF, u >> 8 & 0xFF, u >> 16 & 0xFF,
                u >> 24 & 0xFF);
  return parse_frame(text);
}

Cia402DriveConfig observed(double hz) {
  Cia402DriveConfig c = example();
  c.velocity = Cia402DriveConfig::Velocity::TrackingObserver;
  c.observer_hz = hz;
  return c;
}

// The tracking observer's closed forms (cia402_drive.h): three error poles at p = exp(−ω h), a
// type-3 loop, so neither a constant velocity nor a constant acceleration leaves a velocity
// error once the start has died out (p^k → 0).
TEST(Cia402Drive, TrackingObserverHasNoErrorAtConstantVelocityOrAcceleration) {
  const double c = 2 * M_PI / (65536.0 * 100), h = 1e-3, hz = 40;
  {
    Cia402Drive d(observed(hz));
    for (int k = 0; k <= 400; ++k) d.on_tpdo(tpdo_at(1000 * k), k * kMs);  // 1000 inc per ms
    EXPECT_NEAR(d.read().velocity, 1000 * c / h, 1e-9 * 1000 * c / h);
  }
  {
    Cia402Drive d(observed(hz));
    const double a = 2 * c / (h * h);  // q_k = k² increments: a = 2 inc / h², v(t_k) = a k h
    const int K = 600;
    for (int k = 0; k <= K; ++k) d.on_tpdo(tpdo_at(k * k), k * kMs);
    EXPECT_NEAR(d.read().velocity, a * K * h, 1e-9 * a * K * h);
  }
}

// Count noise: a position that flips between two increments every cycle (±c/2 about its mean, at
// the Nyquist rate) moves the backward difference by ±c/h; the observer's velocity by
// ±2 (1 − p)² (2p + 1) c / (h (1 + p)³), the loop's gain at z = −1 (x̂ = (I − L C) A x̂ + L y with
// y = ±c/2 solved at z = −1): 1/22 of the backward difference's at 40 Hz and 1 kHz.
TEST(Cia402Drive, TrackingObserverCutsCountNoiseAtTheNyquistRateByItsClosedForm) {
  const double c = 2 * M_PI / (65536.0 * 100), h = 1e-3, hz = 40, p = std::exp(-2 * M_PI * hz * h);
  Cia402Drive d(observed(hz));
  double amplitude = 0;
  for (int k = 0; k <= 2000; ++k) {
    d.on_tpdo(tpdo_at(k % 2), k * kMs);
    if (k > 1500) amplitude = std::max(amplitude, std::abs(d.read().velocity));
  }
  const double expected = 2 * (1 - p) * (1 - p) * (2 * p + 1) * c / (h * (1 + p) * (1 + p) * (1 + p));
  EXPECT_NEAR(amplitude, expected, 1e-6 * expected);
  EXPECT_LT(amplitude, c / h / 20);
}

// A late answer the master first attributed to the newer SYNC (then reattribute()) gives the
// velocity of the right intervals, as an observer fed the right times from the start does.
TEST(Cia402Drive, TrackingObserverRedoesAStepWhenTheSampleIsReattributed) {
  Cia402Drive ref(observed(40)), d(observed(40));
  for (int k = 0; k <= 50; ++k) ref.on_tpdo(tpdo_at(1000 * k), k * kMs);
  for (int k = 0; k <= 50; ++k) {
    if (k == 20) {
      d.on_tpdo(tpdo_at(1000 * k), (k + 1) * kMs);  // taken for SYNC 21's answer …
      d.reattribute(k * kMs);                       // … it was SYNC 20's
    } else if (k == 30) {
      d.on_tpdo(tpdo_at(1000 * k), (k + 1) * kMs, /*hold_velocity=*/true);  // SYNC unknown yet
      d.reattribute(k * kMs);
    } else {
      d.on_tpdo(tpdo_at(1000 * k), k * kMs);
    }
  }
  EXPECT_NEAR(d.read().velocity, ref.read().velocity, 1e-12);
}

TEST(Cia402Drive, TrackingObserverBandwidthOutOfRangeIsRefusedByName) {
  for (double hz : {0.0, -5.0, 500.0, std::nan("")}) {
    try {
      Cia402Drive d(observed(hz));
      ADD_FAILURE() << hz << " Hz accepted";
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find("velocity observer bandwidth"), std::string::npos) << e.what();
    }
  }
}

TEST(Cia402Drive, WorkedExampleRpdoAndSaturation) {
  Cia402Drive d(example());
  d.set_bus_state(0x000F, 0x0237);
  d.enable();
  d.write_torque(0.160 * 100);  // τ_motor 0.160 N·m = 250 ‰
  EXPECT_FRAME(d.rpdo_frame(), "205#0F00FA00");
  d.write_torque(1e9);
  EXPECT_FRAME(d.rpdo_frame(), "205#0F00FF7F");  // +32767 ‰
  d.write_torque(-1e9);
  EXPECT_FRAME(d.rpdo_frame(), "205#0F000180");  // −32767 ‰
  Cia402DriveConfig limited = example();
  limited.max_torque_permille = 3000;
  Cia402Drive l(limited);
  l.set_bus_state(0x000F, 0x0237);
  l.enable();
  l.write_torque(1e9);
  EXPECT_FRAME(l.rpdo_frame(), "205#0F00B80B");  // 3000 ‰ (0x6072)
  l.write_torque(std::nan(""));
  EXPECT_FRAME(l.rpdo_frame(), "205#0F000000");
}

// Error feedback: a torque between two ‰ steps is sent as a sequence of the two whose mean is
// the command; over N cycles the sum of the sent ‰ is within one ‰ of N times the exact value.
TEST(Cia402Drive, TorqueRoundingCarriesItsResidualSoTheMeanIsExact) {
  Cia402Drive d(example());
  d.set_bus_state(0x000F, 0x0237);
  d.enable();
  const double exact_permille = 250.3;  // τ_joint = 250.3 ‰ · 0.640 N·m · 100
  const double tau = exact_permille / 1000 * 0.640 * 100;
  double sum = 0;
  int low = 0, high = 0;
  for (int k = 1; k <= 1000; ++k) {
    d.write_torque(tau);
    const can_frame f = d.rpdo_frame();  // controlword, target torque: INT16 little-endian
    const int t = static_cast<int16_t>(f.data[2] | (f.data[3] << 8));
    ASSERT_TRUE(t == 250 || t == 251) << t;
    (t == 250 ? low : high) += 1;
    sum += t;
    ASSERT_NEAR(sum, k * exact_permille, 1.0) << "cycle " << k;
  }
  EXPECT_EQ(high, 300);  // 0.3 of the cycles one ‰ up
  EXPECT_EQ(low, 700);
  d.disable();  // nothing carried across a disable
  d.set_bus_state(0x000F, 0x0237);
  d.enable();
  d.write_torque(0.160 * 100);
  EXPECT_FRAME(d.rpdo_frame(), "205#0F00FA00");
}

TEST(Cia402Drive, CommandsMapToControlwordTargets) {
  Cia402Drive d(example());
  d.set_bus_state(0x000F, 0x0237);
  d.write_torque(10);
  d.quick_stop();
  EXPECT_FRAME(d.rpdo_frame(), "205#02000000");              // §8.1 quick stop, torque 0
  d.on_tpdo(parse_frame("185#1702000000000000"), 11 * kMs);  // quick stop active 0x0217
  EXPECT_EQ(d.state(), hal::DriveState::QuickStop);
  d.disable();
  EXPECT_FRAME(d.rpdo_frame(), "205#00000000");              // disable voltage
  d.on_tpdo(parse_frame("185#5002000000000000"), 12 * kMs);  // switch on disabled 0x0250
  EXPECT_EQ(d.state(), hal::DriveState::Disabled);
  d.enable();
  d.write_torque(10);
  EXPECT_FRAME(d.rpdo_frame(), "205#06000000");  // shutdown; no torque until enabled
  d.on_tpdo(parse_frame("185#3102000000000000"), 13 * kMs);
  EXPECT_FRAME(d.rpdo_frame(), "205#07000000");
  d.on_tpdo(parse_frame("185#3302000000000000"), 14 * kMs);
  // Switched on → enable operation (transition 4): the staged torque rides with 0x000F, so the
  // drive that opens its brake on entering Operation enabled applies it at that SYNC (docs/canopen.md
  // §9 step 6; ros2_canopen and CANopenNode's 402 examples likewise write 0x6071 before or
  // with the enabling controlword).
  EXPECT_FRAME(d.rpdo_frame(), "205#0F009C00");              // 10 N·m joint = 0.1 N·m motor = 156 ‰
  d.on_tpdo(parse_frame("185#3712000000000000"), 15 * kMs);  // 0x1237 operation enabled
  EXPECT_FRAME(d.rpdo_frame(), "205#0F009C00");
  // Disable from Operation enabled: Disable operation 0x0007 (transition 5, the drive stops and
  // closes its brake powered), never Disable voltage 0x0000 (transition 9: power off at once).
  d.disable();
  EXPECT_FRAME(d.rpdo_frame(), "205#07000000");
  d.on_tpdo(parse_frame("185#3302000000000000"), 16 * kMs);
  EXPECT_EQ(d.state(), hal::DriveState::Disabled);
  EXPECT_FRAME(d.rpdo_frame(), "205#07000000");  // stays in Switched on
}

// Fault reset (CiA 402 transition 15 on the rising edge of bit 7): the bit is held until the
// statusword leaves Fault, up to fault_reset_hold_ns (python-canopen's reset_from_fault keeps
// 0x0080 and polls the statusword up to 0.4 s), not pulsed for one cycle; after the hold a
// 0x0000 gives a new edge.
TEST(Cia402Drive, FaultResetHoldsBit7UntilTheStatuswordLeavesFault) {
  Cia402DriveConfig c = example();
  c.fault_reset_hold_ns = 5 * kMs;  // 5 cycles
  Cia402Drive d(c);
  d.set_bus_state(0x0000, 0x0218);  // Fault
  d.enable();
  std::vector<std::string> sent;
  for (int k = 0; k < 7; ++k) sent.push_back(canopen::test::frame_text(d.rpdo_frame()));
  const std::vector<std::string> held = {"205#80000000", "205#80000000", "205#80000000", "205#80000000",
                                         "205#80000000", "205#00000000", "205#80000000"};
  EXPECT_EQ(sent, held);
  d.on_tpdo(parse_frame("185#5002000000000000"), 20 * kMs);  // left Fault: Switch on disabled
  EXPECT_FRAME(d.rpdo_frame(), "205#06000000");              // on toward Operation enabled
}

TEST(Cia402Drive, EmcyLatchesFaultWithItsTextAndEnableResets) {
  Cia402Drive d(example());
  d.set_bus_state(0x000F, 0x0237);
  canopen::Emcy e;
  e.node = 5;
  e.error_code = 0x2310;
  e.error_register = 0x03;
  d.on_emcy(e);
  EXPECT_EQ(d.state(), hal::DriveState::Fault);
  EXPECT_EQ(d.fault_code(), 0x2310);
  EXPECT_NE(d.fault_message().find("node 5: EMCY 0x2310"), std::string::npos) << d.fault_message();
  EXPECT_NE(d.fault_message().find("over-current"), std::string::npos) << d.fault_message();
  EXPECT_NE(d.fault_message().find("error register 0x03"), std::string::npos) << d.fault_message();
  d.write_torque(10);
  EXPECT_FRAME(d.rpdo_frame(), "205#02000000");  // latched fault → quick stop, zero torque
  // The drive reports Fault (0x0218): enable() walks through the fault-reset edge.
  d.on_tpdo(parse_frame("185#1802000000000000"), 16 * kMs);
  d.enable();
  EXPECT_EQ(d.state(), hal::DriveState::Fault);  // still in 402 Fault
  EXPECT_EQ(d.fault_code(), 0x2310);             // the last EMCY code, as 0x603F
  EXPECT_FRAME(d.rpdo_frame(), "205#80000000");  // bit 7 rising after 0x0002
  d.on_tpdo(parse_frame("185#5002000000000000"), 17 * kMs);
  EXPECT_EQ(d.state(), hal::DriveState::Disabled);
  EXPECT_EQ(d.fault_code(), 0);
}

TEST(Cia402Drive, BadConfigurationNamesTheValue) {
  Cia402DriveConfig c = example();
  c.rated_torque_mNm = 0;
  try {
    Cia402Drive d(c);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("'joint_a1' (node 5): rated torque [mNm] must be > 0, got 0"),
              std::string::npos)
        << e.what();
  }
}

}  // namespace
}  // namespace torquelab::can::master
