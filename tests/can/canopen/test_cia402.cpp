// CiA 402 state machine against docs/canopen.md §8.1 (controlword commands), §8.2 (statusword
// decode table), §8.3 (transitions), §9 step 6 (enable order), and the SI conversion of §8.6.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <vector>

#include "hal/can/canopen/cia402.h"
#include "hal/can/canopen/cia402_slave.h"
#include "hal/can/canopen/cst_units.h"

namespace torquelab::canopen {
namespace {

using S = DriveState;

// §8.2 state-decode table, as written: mask, value, state, example statuswords.
struct StateRow {
  uint16_t mask, value;
  S state;
  std::vector<uint16_t> examples;
};
const std::vector<StateRow> kStateTable = {
    {0x4F, 0x00, S::NotReadyToSwitchOn, {0x0000}},       {0x4F, 0x40, S::SwitchOnDisabled, {0x0250}},
    {0x6F, 0x21, S::ReadyToSwitchOn, {0x0231}},          {0x6F, 0x23, S::SwitchedOn, {0x0233}},
    {0x6F, 0x27, S::OperationEnabled, {0x0237, 0x1237}}, {0x6F, 0x07, S::QuickStopActive, {0x0217}},
    {0x4F, 0x0F, S::FaultReactionActive, {0x021F}},      {0x4F, 0x08, S::Fault, {0x0218, 0x0208}},
};

TEST(Cia402, StatuswordExamplesDecode) {
  for (const StateRow& r : kStateTable)
    for (uint16_t sw : r.examples) EXPECT_EQ(decode_statusword(sw), r.state) << std::hex << sw;
}

TEST(Cia402, StatuswordDecodeFollowsTheMaskTableForEveryWord) {
  for (uint32_t sw = 0; sw <= 0xFFFF; ++sw) {
    int matches = 0;
    S expected = S::Unknown;
    for (const StateRow& r : kStateTable)
      if ((sw & r.mask) == r.value) {
        ++matches;
        expected = r.state;
      }
    ASSERT_LE(matches, 1) << "table rows overlap at " << std::hex << sw;
    ASSERT_EQ(decode_statusword(static_cast<uint16_t>(sw)), expected) << std::hex << sw;
  }
}

TEST(Cia402, ControlwordCommandsOfTheTable) {  // §8.1 "Send" column
  EXPECT_EQ(controlword(DriveCommand::Shutdown), 0x0006);
  EXPECT_EQ(controlword(DriveCommand::SwitchOn), 0x0007);
  EXPECT_EQ(controlword(DriveCommand::EnableOperation), 0x000F);
  EXPECT_EQ(controlword(DriveCommand::DisableOperation), 0x0007);
  EXPECT_EQ(controlword(DriveCommand::DisableVoltage), 0x0000);
  EXPECT_EQ(controlword(DriveCommand::QuickStop), 0x0002);
  EXPECT_EQ(controlword(DriveCommand::FaultReset), 0x0080);
}

// Brings a fresh slave into `s` with raw controlwords written from §8.3 (not next_controlword).
Cia402Slave slave_in(S s, int quick_stop_option = 2) {
  Cia402Slave d(Cia402Slave::Options{quick_stop_option, 1});
  d.step(0x0000);  // 1: not ready → switch on disabled
  if (s == S::SwitchOnDisabled) return d;
  if (s == S::Fault || s == S::FaultReactionActive) {
    d.inject_fault(0x2310);
    if (s == S::Fault) d.step(0x0000);
    return d;
  }
  d.step(0x0006);  // 2
  if (s == S::ReadyToSwitchOn) return d;
  d.step(0x0007);  // 3
  if (s == S::SwitchedOn) return d;
  d.step(0x000F);  // 4
  if (s == S::OperationEnabled) return d;
  d.step(0x0002);  // 11
  return d;        // quick stop active
}

TEST(Cia402, EveryCommandedTransitionOfTheTable) {  // §8.3 with controlword_for_transition
  struct Row {
    int number;
    S from, to;
    int qs_option;
  };
  const Row rows[] = {
      {2, S::SwitchOnDisabled, S::ReadyToSwitchOn, 2},
      {3, S::ReadyToSwitchOn, S::SwitchedOn, 2},
      {4, S::SwitchedOn, S::OperationEnabled, 2},
      {5, S::OperationEnabled, S::SwitchedOn, 2},
      {6, S::SwitchedOn, S::ReadyToSwitchOn, 2},
      {7, S::ReadyToSwitchOn, S::SwitchOnDisabled, 2},
      {8, S::OperationEnabled, S::ReadyToSwitchOn, 2},
      {9, S::OperationEnabled, S::SwitchOnDisabled, 2},
      {10, S::SwitchedOn, S::SwitchOnDisabled, 2},
      {11, S::OperationEnabled, S::QuickStopActive, 2},
      {12, S::QuickStopActive, S::SwitchOnDisabled, 6},  // disable voltage, drive stays in QS
      {15, S::Fault, S::SwitchOnDisabled, 2},
      {16, S::QuickStopActive, S::OperationEnabled, 6},  // only with 0x605A = 5..8
  };
  for (const Row& r : rows) {
    Cia402Slave d = slave_in(r.from, r.qs_option);
    ASSERT_EQ(d.state(), r.from) << "setup of transition " << r.number;
    const auto cw = controlword_for_transition(r.number);
    ASSERT_TRUE(cw.has_value()) << r.number;
    const uint16_t sw = d.step(*cw);
    EXPECT_EQ(d.state(), r.to) << "transition " << r.number << " with cw " << std::hex << *cw;
    EXPECT_EQ(decode_statusword(sw), r.to) << "transition " << r.number;
    ASSERT_EQ(d.last_transitions().size(), 1u) << r.number;
    EXPECT_EQ(d.last_transitions()[0], r.number);
  }
  for (int automatic : {0, 1, 13, 14}) EXPECT_FALSE(controlword_for_transition(automatic).has_value());
}

TEST(Cia402, QuickStopTriggersOfTransitions7And10) {  // "Disable voltage or Quick stop"
  for (S from : {S::ReadyToSwitchOn, S::SwitchedOn}) {
    Cia402Slave d = slave_in(from);
    d.step(0x0002);
    EXPECT_EQ(d.state(), S::SwitchOnDisabled);
    EXPECT_EQ(d.last_transitions()[0], from == S::ReadyToSwitchOn ? 7 : 10);
  }
}

TEST(Cia402, AutomaticTransitions) {
  Cia402Slave d;
  EXPECT_EQ(d.state(), S::NotReadyToSwitchOn);
  d.step(0x0000);
  EXPECT_EQ(d.last_transitions()[0], 1);
  d = slave_in(S::OperationEnabled);
  d.inject_fault(0x3210);  // 13: any → fault reaction active
  EXPECT_EQ(d.state(), S::FaultReactionActive);
  EXPECT_EQ(decode_statusword(d.statusword()), S::FaultReactionActive);
  EXPECT_EQ(d.last_transitions()[0], 13);
  EXPECT_FALSE(d.torque_enabled());
  d.step(0x000F);  // 14: automatic, whatever the master sends
  EXPECT_EQ(d.state(), S::Fault);
  EXPECT_EQ(d.last_transitions()[0], 14);
  EXPECT_EQ(d.error_code(), 0x3210);
  // 12 automatic with 0x605A = 0..4: the stop completes.
  d = slave_in(S::QuickStopActive, 2);
  d.step(0x0002);
  EXPECT_EQ(d.state(), S::SwitchOnDisabled);
  EXPECT_EQ(d.last_transitions()[0], 12);
  // With 0x605A = 5..8 the drive stays in quick stop active.
  d = slave_in(S::QuickStopActive, 6);
  d.step(0x0002);
  EXPECT_EQ(d.state(), S::QuickStopActive);
}

TEST(Cia402, SwitchOnPlusEnableOperationIsThreeThenFour) {  // §8.1 row "3 then 4"
  Cia402Slave d = slave_in(S::ReadyToSwitchOn);
  d.step(0x000F);
  EXPECT_EQ(d.state(), S::OperationEnabled);
  ASSERT_EQ(d.last_transitions().size(), 2u);
  EXPECT_EQ(d.last_transitions()[0], 3);
  EXPECT_EQ(d.last_transitions()[1], 4);
}

TEST(Cia402, FaultResetActsOnlyOnTheRisingEdge) {  // §8.1 bit 7
  Cia402Slave d = slave_in(S::SwitchOnDisabled);
  d.step(0x0080);  // bit 7 already high when the fault comes
  d.inject_fault(0x2310);
  d.step(0x0080);  // → fault (14); bit 7 stayed high: no edge
  EXPECT_EQ(d.state(), S::Fault);
  d.step(0x0080);
  EXPECT_EQ(d.state(), S::Fault) << "level, not edge, must not reset";
  d.step(0x0000);
  d.step(0x0080);
  EXPECT_EQ(d.state(), S::SwitchOnDisabled);
  EXPECT_EQ(d.last_transitions()[0], 15);
}

// Walks the slave with next_controlword until `target_state` (max 12 cycles), returns the
// controlwords sent. `last` carries the previous cycle's controlword.
std::vector<uint16_t> walk(Cia402Slave& d, DriveTarget target, S target_state, uint16_t& last) {
  std::vector<uint16_t> sent;
  for (int cycle = 0; cycle < 12 && d.state() != target_state; ++cycle) {
    last = next_controlword(decode_statusword(d.statusword()), target, last);
    sent.push_back(last);
    d.step(last);
  }
  EXPECT_EQ(d.state(), target_state);
  return sent;
}

TEST(Cia402, NextControlwordWalksEnableQuickStopFaultAndBack) {
  Cia402Slave d = slave_in(S::SwitchOnDisabled);
  uint16_t last = 0;
  // §9 step 6: 0x0006 → ready, 0x0007 → switched on, 0x000F → operation enabled.
  EXPECT_EQ(walk(d, DriveTarget::OperationEnabled, S::OperationEnabled, last),
            (std::vector<uint16_t>{0x0006, 0x0007, 0x000F}));
  EXPECT_TRUE(d.torque_enabled());
  // Steady state: keep sending enable operation.
  EXPECT_EQ(next_controlword(S::OperationEnabled, DriveTarget::OperationEnabled, last), 0x000F);
  // Emergency: quick stop (11), the stop completes (12, 0x605A = 2) → switch on disabled.
  EXPECT_EQ(walk(d, DriveTarget::QuickStop, S::SwitchOnDisabled, last), (std::vector<uint16_t>{0x0002, 0x0002}));
  EXPECT_EQ(walk(d, DriveTarget::OperationEnabled, S::OperationEnabled, last),
            (std::vector<uint16_t>{0x0006, 0x0007, 0x000F}));
  // Fault while enabled: wait out the reaction, then 0x0000 before 0x0080 (§9), then enable.
  d.inject_fault(0x8130);
  EXPECT_EQ(walk(d, DriveTarget::OperationEnabled, S::OperationEnabled, last),
            (std::vector<uint16_t>{0x0000, 0x0080, 0x0006, 0x0007, 0x000F}));
  // Disable.
  EXPECT_EQ(walk(d, DriveTarget::SwitchOnDisabled, S::SwitchOnDisabled, last), (std::vector<uint16_t>{0x0000}));
}

TEST(Cia402, PersistentFaultGetsARepeatedRisingEdge) {
  Cia402Slave d = slave_in(S::OperationEnabled);
  d.inject_fault(0x4210, /*persists=*/true);
  uint16_t last = 0x000F;
  std::vector<uint16_t> sent;
  for (int i = 0; i < 4; ++i) {
    last = next_controlword(decode_statusword(d.statusword()), DriveTarget::OperationEnabled, last);
    sent.push_back(last);
    d.step(last);
  }
  EXPECT_EQ(sent, (std::vector<uint16_t>{0x0000, 0x0080, 0x0000, 0x0080}));
  EXPECT_EQ(d.state(), S::Fault);
  d.clear_fault_condition();
  EXPECT_EQ(walk(d, DriveTarget::OperationEnabled, S::OperationEnabled, last),
            (std::vector<uint16_t>{0x0000, 0x0080, 0x0006, 0x0007, 0x000F}));
}

TEST(Cia402, QuickStopActiveIsLeftThroughSwitchOnDisabled) {
  Cia402Slave d = slave_in(S::QuickStopActive, 6);
  uint16_t last = 0x0002;
  EXPECT_EQ(walk(d, DriveTarget::OperationEnabled, S::OperationEnabled, last),
            (std::vector<uint16_t>{0x0000, 0x0006, 0x0007, 0x000F}));
}

// §8.6 worked example: 0x6076 = 640 mNm, 0x608F = {65536, 1}, 0x6091 = {100, 1}.
constexpr double kRated = 640, kIncPerRev = 65536, kGear = 100;

TEST(Cia402, SiConversionWorkedExample) {
  EXPECT_NEAR(position_inc_to_rad(-123456, kIncPerRev, kGear), -0.118362, 5e-7);
  EXPECT_NEAR(torque_permille_to_Nm(-42, kRated), -0.02688, 1e-12);
  EXPECT_NEAR(torque_permille_to_Nm(250, kRated), 0.160, 1e-12);
  EXPECT_NEAR(torque_permille_to_Nm(1, kRated), 0.00064, 1e-15);  // resolution 0.64 mNm
  EXPECT_EQ(torque_Nm_to_permille(0.160, kRated), 250);
  EXPECT_EQ(torque_Nm_to_permille(-0.02688, kRated), -42);
  // One joint revolution = inc_per_rev · N increments.
  EXPECT_EQ(position_rad_to_inc(2 * std::numbers::pi, kIncPerRev, kGear), 6553600);
  EXPECT_NEAR(position_inc_to_rad(6553600 + 1000, kIncPerRev, kGear, 1000), 2 * std::numbers::pi, 1e-12);
}

TEST(Cia402, TorqueCommandIsClampedAndSafe) {                  // §8.6 command formula
  EXPECT_EQ(torque_Nm_to_permille(10.0, kRated, 1000), 1000);  // 0x6072 = 100 %
  EXPECT_EQ(torque_Nm_to_permille(-10.0, kRated, 1000), -1000);
  EXPECT_EQ(torque_Nm_to_permille(1e9, kRated), 32767);
  EXPECT_EQ(torque_Nm_to_permille(-1e9, kRated, 40000), -32767);
  EXPECT_EQ(torque_Nm_to_permille(std::nan(""), kRated), 0);
  EXPECT_EQ(torque_Nm_to_permille(INFINITY, kRated), 0);
  EXPECT_EQ(torque_Nm_to_permille(0.1, 0.0), 0);
  EXPECT_EQ(torque_Nm_to_permille(0.00033, kRated), 1);  // nearest count
  EXPECT_EQ(torque_Nm_to_permille(-0.00031, kRated), 0);
  // A positive but denormal rated torque (rated · 1e-3 underflows to 0): no torque is 0 ‰, any
  // torque saturates — no NaN cast to int16 (UBSan reported one; found by tests/fuzz/fuzz_canopen).
  EXPECT_EQ(torque_Nm_to_permille(0.0, 1e-322), 0);
  EXPECT_EQ(torque_Nm_to_permille(1.0, 1e-322), 32767);
  EXPECT_EQ(torque_Nm_to_permille(-1.0, 1e-322, 1000), -1000);
}

TEST(Cia402, VelocityUnits) {  // §8.5 0x60A9, §8.6 velocity rules
  const auto rpm = velocity_scale_from_si_unit(0x00B44700);
  ASSERT_TRUE(rpm.has_value());
  EXPECT_EQ(rpm->unit, VelocityUnit::Rpm);
  EXPECT_EQ(rpm->prefix, 0);
  const auto milli_rpm = velocity_scale_from_si_unit(0xFDB44700);
  ASSERT_TRUE(milli_rpm.has_value());
  EXPECT_EQ(milli_rpm->prefix, -3);
  EXPECT_FALSE(velocity_scale_from_si_unit(0x00B40300).has_value());
  // 6000 motor rpm = 100 motor rev/s = 1 joint rev/s at N = 100.
  EXPECT_NEAR(velocity_to_rad_s(6000, *rpm, kIncPerRev, kGear), 2 * std::numbers::pi, 1e-12);
  EXPECT_NEAR(velocity_to_rad_s(6'000'000, *milli_rpm, kIncPerRev, kGear), 2 * std::numbers::pi, 1e-9);
  EXPECT_NEAR(velocity_to_rad_s(6553600, {VelocityUnit::IncrementsPerSecond, 0}, kIncPerRev, kGear),
              2 * std::numbers::pi, 1e-12);
}

}  // namespace
}  // namespace torquelab::canopen
