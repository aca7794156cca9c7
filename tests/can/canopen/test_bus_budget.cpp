// Bus budget against docs/canopen.md §13 (bit-count table, drives-per-bus table, F/T cost).
#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "hal/can/canopen/bus_budget.h"

namespace torquelab::canopen {
namespace {

TEST(BusBudget, BitsPerFrameTable) {
  const struct {
    int n, nominal, worst;
  } rows[] = {{0, 47, 55}, {1, 55, 65}, {2, 63, 75}, {4, 79, 95}, {6, 95, 115}, {8, 111, 135}};
  for (auto r : rows) {
    EXPECT_EQ(frame_bits_nominal(r.n), r.nominal) << r.n;
    EXPECT_EQ(frame_bits_worst(r.n), r.worst) << r.n;
  }
}

TEST(BusBudget, WorstCaseIsNominalPlusStuffBits) {  // stuff bits ⌊(33 + 8n)/4⌋ (11-bit)
  for (int n = 0; n <= 8; ++n) {
    EXPECT_EQ(frame_bits_worst(n), frame_bits_nominal(n) + (33 + 8 * n) / 4) << n;
    EXPECT_EQ(frame_bits_worst(n, true), 80 + 10 * n) << n;  // 29-bit IDs
  }
}

TEST(BusBudget, EightByteFramesPerMillisecond) {  // 9.0 down to 7.4 at 1 Mbit/s
  EXPECT_NEAR(1000.0 / frame_bits_nominal(8), 9.0, 0.05);
  EXPECT_NEAR(1000.0 / frame_bits_worst(8), 7.4, 0.05);
}

struct TableRow {
  DrivePdoSet set;
  int bits_nominal, bits_worst;
  int khz1_nominal, khz1_worst, hz500_nominal, hz500_worst, khz1_full_nominal, khz1_full_worst;
};
const TableRow kTable[] = {
    {{{2}, {8}}, 174, 210, 4, 3, 8, 7, 5, 4},
    {{{4}, {8}}, 190, 230, 3, 3, 8, 6, 5, 4},
    {{{4}, {6, 6}}, 269, 325, 2, 2, 5, 4, 3, 2},
};

TEST(BusBudget, DrivesPerBusTable) {
  constexpr int64_t kMbit = 1'000'000, k1ms = 1'000'000, k2ms = 2'000'000;
  for (const TableRow& r : kTable) {
    const FrameBits rb = frames_bits(r.set.rpdo_bytes), tb = frames_bits(r.set.tpdo_bytes);
    EXPECT_EQ(rb.nominal + tb.nominal, r.bits_nominal);
    EXPECT_EQ(rb.worst + tb.worst, r.bits_worst);
    EXPECT_EQ(max_drives_per_bus(r.set, kMbit, k1ms, 80, false), r.khz1_nominal) << r.bits_nominal;
    EXPECT_EQ(max_drives_per_bus(r.set, kMbit, k1ms, 80, true), r.khz1_worst) << r.bits_worst;
    EXPECT_EQ(max_drives_per_bus(r.set, kMbit, k2ms, 80, false), r.hz500_nominal) << r.bits_nominal;
    EXPECT_EQ(max_drives_per_bus(r.set, kMbit, k2ms, 80, true), r.hz500_worst) << r.bits_worst;
    EXPECT_EQ(max_drives_per_bus(r.set, kMbit, k1ms, 100, false), r.khz1_full_nominal);
    EXPECT_EQ(max_drives_per_bus(r.set, kMbit, k1ms, 100, true), r.khz1_full_worst);
  }
}

TEST(BusBudget, SevenJointArm) {  // §13: 3 buses at 1 kHz (2 only on no-stuffing figures)
  const DrivePdoSet minimal{{2}, {8}};
  const int per_bus_worst = max_drives_per_bus(minimal, 1'000'000, 1'000'000, 80, true);
  const int per_bus_nominal = max_drives_per_bus(minimal, 1'000'000, 1'000'000, 80, false);
  EXPECT_EQ((7 + per_bus_worst - 1) / per_bus_worst, 3);
  EXPECT_EQ((7 + per_bus_nominal - 1) / per_bus_nominal, 2);
  // … or one bus at 500 Hz with the minimal PDO set.
  BusConfig one_bus;
  one_bus.cycle_ns = 2'000'000;
  one_bus.drives.assign(7, minimal);
  EXPECT_TRUE(check_bus_budget(one_bus).ok);
  one_bus.cycle_ns = 1'000'000;
  EXPECT_FALSE(check_bus_budget(one_bus).ok);
}

TEST(BusBudget, ForceTorqueSampleCost) {  // 253 / 305 bits, 25–30 % at 1 kHz
  const FrameBits ft = frames_bits({0, 8, 6});
  EXPECT_EQ(ft.nominal, 253);
  EXPECT_EQ(ft.worst, 305);
  BusConfig c;
  c.ati_ft = true;
  const BusLoad l = bus_load(c);
  EXPECT_EQ(l.bits.nominal, 47 + 253);  // with the SYNC
  EXPECT_EQ(l.bits.worst, 55 + 305);
  EXPECT_EQ(l.capacity_bits, 1000);
}

TEST(BusBudget, RefusesAbove80PercentNamingLoadAndLimit) {
  BusConfig c;
  c.drives.assign(3, DrivePdoSet{{2}, {8}});
  const BusCheck three = check_bus_budget(c);
  EXPECT_TRUE(three.ok) << three.message;
  EXPECT_EQ(three.load.bits.worst, 55 + 3 * 210);
  EXPECT_NEAR(three.load.load_worst, 0.685, 1e-12);
  EXPECT_TRUE(three.message.empty());
  c.drives.assign(4, DrivePdoSet{{2}, {8}});
  const BusCheck four = check_bus_budget(c);
  ASSERT_FALSE(four.ok);
  EXPECT_NE(four.message.find("89.5 %"), std::string::npos) << four.message;
  EXPECT_NE(four.message.find("895 bits"), std::string::npos) << four.message;
  EXPECT_NE(four.message.find("80 %"), std::string::npos) << four.message;
}

TEST(BusBudget, LimitIsInclusiveAndExact) {
  // SYNC 55 + 75 + 135 = 265 worst-case bits; 80 % of 331250 bit/s · 1 ms = 265 bits exactly.
  BusConfig c;
  c.drives = {DrivePdoSet{{2}, {8}}};
  c.bitrate_bps = 331'250;
  EXPECT_TRUE(check_bus_budget(c).ok);
  c.bitrate_bps = 331'249;
  EXPECT_FALSE(check_bus_budget(c).ok);
  c.bitrate_bps = 0;
  const BusCheck zero = check_bus_budget(c);
  EXPECT_FALSE(zero.ok);
  EXPECT_NE(zero.message.find("must be positive"), std::string::npos);
}

TEST(BusBudget, SyncCounterCostsOneByte) {
  BusConfig c;
  c.sync_bytes = 1;
  EXPECT_EQ(bus_load(c).bits.worst, 65);
}

// Any int64 rate and period give an exact answer, not an overflow (UBSan: signed overflow in
// bitrate · T before; found by tests/fuzz/fuzz_canopen). A 1 Mbit/s bus with a 2.5-hour cycle
// (can.yaml cycle_hz: 0.0001) carries three drives easily; the product 1e6 · 9.2e12 · 80 wrapped
// and refused it.
TEST(BusBudget, ExactForAnyRateAndPeriodWithoutOverflow) {
  BusConfig c;
  c.bitrate_bps = 1'000'000;
  c.cycle_ns = 9'200'000'000'000;
  c.drives.assign(3, DrivePdoSet{{2}, {8}});
  BusCheck r = check_bus_budget(c);
  EXPECT_TRUE(r.ok) << r.message;
  EXPECT_LT(r.load.load_worst, 1e-6);
  EXPECT_EQ(r.load.capacity_bits, 9'200'000'000);  // 1e6 bit/s · 9200 s
  c.bitrate_bps = c.cycle_ns = INT64_MAX;
  r = check_bus_budget(c);
  EXPECT_TRUE(r.ok) << r.message;
  EXPECT_EQ(max_drives_per_bus(c.drives[0], INT64_MAX, INT64_MAX, 80, true), INT32_MAX);
  EXPECT_EQ(max_drives_per_bus(c.drives[0], -1, INT64_MAX, 80, true), 0);
  c.bitrate_bps = INT64_MIN;
  r = check_bus_budget(c);
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.message.find("must be positive"), std::string::npos) << r.message;
  c.bitrate_bps = 1'000'000;
  c.load_limit_percent = 1 << 30;
  r = check_bus_budget(c);
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.message.find("expected 0..100"), std::string::npos) << r.message;
}

}  // namespace
}  // namespace torquelab::canopen
