// Cia402Drive on frames: the §8.6 worked example (TPDO1 / RPDO1 golden frames), torque
// saturation, command mapping and fault reporting (reference/can.md §7, §8).
#include <gtest/gtest.h>

#include <cmath>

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
  ASSERT_TRUE(d.on_tpdo(parse_frame("185#3702C01DFEFFD6FF")));
  EXPECT_EQ(d.state(), hal::DriveState::Enabled);  // sw 0x0237
  // q = −123456 · 2π / (65536 · 100); τ_joint = −42 ‰ · 0.640 N·m · 100.
  EXPECT_NEAR(d.read().position, -123456 * 2 * M_PI / (65536.0 * 100), 1e-12);
  EXPECT_NEAR(d.read().position, -0.118362, 1e-6);
  EXPECT_NEAR(d.read().torque, -0.042 * 0.640 * 100, 1e-12);
  EXPECT_FALSE(d.on_tpdo(parse_frame("185#3702C01D")));  // shorter than the mapping: ignored
}

TEST(Cia402Drive, VelocityIsTheBackwardDifferenceOverTheCyclesBetweenSamples) {
  Cia402Drive d(example());
  d.on_tpdo(parse_frame("185#3702000000000000"));   // 0 inc
  d.cycle_sent();
  d.on_tpdo(parse_frame("185#3702E80300000000"));  // 1000 inc
  const double rad_per_inc = 2 * M_PI / (65536.0 * 100);
  EXPECT_NEAR(d.read().velocity, 1000 * rad_per_inc / 1e-3, 1e-9);
  d.cycle_sent();
  d.cycle_sent();  // one TPDO1 lost: the difference spans two cycles
  d.on_tpdo(parse_frame("185#3702D00700000000"));  // 2000 inc
  EXPECT_NEAR(d.read().velocity, 1000 * rad_per_inc / 2e-3, 1e-9);
}

// Constant acceleration, positions 1000·k² increments at SYNC k: the true velocity at SYNC k is
// 2000·k increments per cycle. The backward difference gives the last interval's mean, 1000
// increments per cycle (a·T/2) behind; the second-order estimate gives it exactly, also across
// a lost TPDO1 (unequal intervals).
TEST(Cia402Drive, SecondOrderVelocityHasNoLagUnderConstantAcceleration) {
  auto tpdo = [](int32_t inc) {
    can_frame f{};
    f.can_id = 0x185;
    f.len = 8;
    f.data[0] = 0x37;
    f.data[1] = 0x02;
    for (int b = 0; b < 4; ++b) f.data[2 + b] = static_cast<uint8_t>(static_cast<uint32_t>(inc) >> (8 * b));
    return f;
  };
  const double rad_per_inc = 2 * M_PI / (65536.0 * 100), T = 1e-3;
  Cia402DriveConfig second = example();
  second.velocity = Cia402DriveConfig::Velocity::SecondOrder;
  Cia402Drive bd(example()), so(second);
  for (int k = 0; k <= 10; ++k) {
    if (k == 7) {  // SYNC 7's TPDO1 is lost: the next sample spans two cycles
      bd.cycle_sent();
      so.cycle_sent();
      continue;
    }
    for (Cia402Drive* d : {&bd, &so}) {
      d->on_tpdo(tpdo(1000 * k * k));
      d->cycle_sent();
    }
    const double truth = 2000.0 * k * rad_per_inc / T;
    if (k >= 2 && k != 8) EXPECT_NEAR(bd.read().velocity, truth - 1000 * rad_per_inc / T, 1e-9) << k;
    if (k >= 2) EXPECT_NEAR(so.read().velocity, truth, 1e-9) << k;
  }
}

TEST(Cia402Drive, WorkedExampleRpdoAndSaturation) {
  Cia402Drive d(example());
  d.set_bus_state(0x000F, 0x0237);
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
  EXPECT_FRAME(d.rpdo_frame(), "205#02000000");  // §8.1 quick stop, torque 0
  d.on_tpdo(parse_frame("185#1702000000000000"));  // quick stop active 0x0217
  EXPECT_EQ(d.state(), hal::DriveState::QuickStop);
  d.disable();
  EXPECT_FRAME(d.rpdo_frame(), "205#00000000");  // disable voltage
  d.on_tpdo(parse_frame("185#5002000000000000"));  // switch on disabled 0x0250
  EXPECT_EQ(d.state(), hal::DriveState::Disabled);
  d.enable();
  d.write_torque(10);
  EXPECT_FRAME(d.rpdo_frame(), "205#06000000");  // shutdown; no torque until enabled
  d.on_tpdo(parse_frame("185#3102000000000000"));
  EXPECT_FRAME(d.rpdo_frame(), "205#07000000");
  d.on_tpdo(parse_frame("185#3302000000000000"));
  EXPECT_FRAME(d.rpdo_frame(), "205#0F000000");
  d.on_tpdo(parse_frame("185#3712000000000000"));  // 0x1237 operation enabled
  EXPECT_FRAME(d.rpdo_frame(), "205#0F009C00");    // 10 N·m joint = 0.1 N·m motor = 156 ‰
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
  d.on_tpdo(parse_frame("185#1802000000000000"));
  d.enable();
  EXPECT_EQ(d.state(), hal::DriveState::Fault);  // still in 402 Fault
  EXPECT_EQ(d.fault_code(), 0x2310);             // the last EMCY code, as 0x603F
  EXPECT_FRAME(d.rpdo_frame(), "205#80000000");  // bit 7 rising after 0x0002
  d.on_tpdo(parse_frame("185#5002000000000000"));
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
