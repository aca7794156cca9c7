// Bring-up of one drive (docs/canopen.md §9) driven frame by frame against the fake node.
// Expected frames are copied as text from the reference (§2, §3.1, §4.1, §8.1), not produced
// by the codecs under test.
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "can/canopen/frame_text.h"
#include "hal/can/master/bringup.h"
#include "can/master/fake_cst_node.h"

namespace torquelab::can::master {
namespace {

using canopen::test::frame_text;
using canopen::test::parse_frame;
using test::FakeCstNode;

constexpr int64_t kMs = 1'000'000;

// Master and node wired directly: every master frame goes to the node, every node frame to
// the master. `sent` logs the master's frames (SYNC included), in order.
struct Wire {
  Bringup& master;
  FakeCstNode& node;
  std::vector<can_frame> sent;
  int64_t now = 0;
  bool node_alive = true;

  Wire(Bringup& m, FakeCstNode& n) : master(m), node(n) {}

  void deliver(const std::vector<can_frame>& frames) {
    for (const can_frame& f : frames) {
      sent.push_back(f);
      if (!node_alive) continue;
      for (const can_frame& reply : node.on_frame(f)) deliver(master.on_frame(reply, now));
    }
  }
  // Runs cycles of 1 ms until the bring-up ends or `max_cycles` pass.
  void run(int max_cycles) {
    deliver(master.start(now));
    for (int k = 0; k < max_cycles && master.status() == Bringup::Status::Running; ++k) {
      now += kMs;
      deliver(master.on_cycle(now));
      if (master.wants_sync() && master.status() == Bringup::Status::Running) deliver({parse_frame("080#")});
    }
  }
  std::vector<std::string> sent_text(bool with_sync = false) const {
    std::vector<std::string> s;
    for (const can_frame& f : sent)
      if (with_sync || (f.can_id & CAN_SFF_MASK) != 0x080) s.push_back(frame_text(f));
    return s;
  }
};

BringupConfig config_node5() {
  BringupConfig c;
  c.node = 5;
  c.rated_torque_mNm = 640;
  c.inc_per_rev = 65536;
  c.gear_ratio = 100;
  return c;
}

TEST(Bringup, SendsExactlyTheReferenceSequenceAndStopsInSwitchedOn) {
  FakeCstNode node(5);
  Bringup b(config_node5());
  Wire w{b, node};
  w.run(100);
  ASSERT_TRUE(b.done()) << b.error() << " at " << b.step_name();

  const std::vector<std::string> expected = {
      "000#8205",              // §2 reset communication
      "605#4000100000000000",  // §3.1 read 0x1000
      "605#4018100100000000",
      "605#4018100200000000",
      "605#4018100300000000",
      "605#4018100400000000",
      "605#4002650000000000",  // 0x6502
      "605#4076600000000000",  // §3.1 read 0x6076
      "605#408F600100000000",
      "605#408F600200000000",
      "605#4091600100000000",
      "605#4091600200000000",
      "605#4092600100000000",  // 0x6092 feed constant (optional; absent on this node)
      "605#4092600200000000",
      "605#4064600000000000",  // 0x6064 position actual value …
      "605#4063600000000000",  // … against 0x6063, its internal value (factor group identity)
      "605#4072600000000000",
      "605#2F6060000A000000",  // §3.1 0x6060 = 10
      "605#2FC2600101000000",
      "605#2FC26002FD000000",  // §3.1 0x60C2 = {1, -3}
      "605#23061000E8030000",  // CiA 301 0x1006 = 1000 µs (the SYNC period)
      "605#2307100000000000",  // CiA 301 0x1007 = 0 (no sync window)
      "605#2B17100064000000",  // §3.1 0x1017 = 100 ms
      "605#23161001C8000100",  // §3.1 0x1016:1 = node 1, 200 ms
      "605#2B07600003000000",  // §3.1 0x6007 = 3
      "605#4000180100000000",  // read TPDO1 COB-ID
      "605#2300180185010080",
      "605#2F001A0000000000",
      "605#23001A0110004160",
      "605#23001A0220006460",
      "605#23001A0310007760",
      "605#2F001A0003000000",
      "605#2F00180201000000",
      "605#2300180185010000",
      "605#4000140100000000",  // read RPDO1 COB-ID
      "605#2300140105020080",
      "605#2F00160000000000",
      "605#2300160110004060",
      "605#2300160210007160",
      "605#2F00160002000000",
      "605#2F00140201000000",
      "605#2300140105020000",
      "605#4001180100000000",  // TPDO2 COB-ID: absent on this node, nothing to disable
      "605#4001140100000000",  // RPDO2
      "605#4002180100000000",
      "605#4002140100000000",
      "605#4003180100000000",
      "605#4003140100000000",
      "000#0105",              // §2 start node 5
      "205#00000000",          // first cycle: no statusword yet
      "205#06000000",          // Shutdown (SOD → ready)
      "205#07000000",          // Switch on (ready → switched on)
      "605#4061600000000000",  // confirm 0x6061 == 10
      // and no 205#0F…: bring-up stops in Switched on (docs/canopen.md §9 step 6). A drive with
      // automatic brake control (Elmo, Nanotec, Synapticon manuals) opens its brake on
      // Operation enabled; entered at 0 torque, a loaded joint would sag.
  };
  EXPECT_EQ(w.sent_text(), expected);
  EXPECT_EQ(node.state(), canopen::DriveState::SwitchedOn);
  EXPECT_EQ(node.nmt_state(), 0x05);
  // The node's own OD now holds the §4.1 mappings.
  EXPECT_EQ(node.mapping(0x1A00), (std::vector<uint32_t>{0x60410010, 0x60640020, 0x60770010}));
  EXPECT_EQ(node.mapping(0x1600), (std::vector<uint32_t>{0x60400010, 0x60710010}));
  EXPECT_EQ(b.parameters().rated_torque_mNm, 640u);
  EXPECT_DOUBLE_EQ(b.parameters().inc_per_rev(), 65536.0);
  EXPECT_DOUBLE_EQ(b.parameters().gear_ratio(), 100.0);
  EXPECT_EQ(b.parameters().vendor_id, 0xABCDu);
}

TEST(Bringup, SdoAbortStopsWithNodeObjectAndAbortText) {
  FakeCstNode node(5);
  node.abort_on(0x6060, 0, 0x06090030);
  Bringup b(config_node5());
  Wire w{b, node};
  w.run(100);
  ASSERT_TRUE(b.failed());
  const std::string& e = b.error();
  EXPECT_NE(e.find("node 5: writing 0x6060:00 = 10 (CST) refused: abort 0x06090030"), std::string::npos) << e;
  EXPECT_NE(e.find("invalid value"), std::string::npos) << e;
  EXPECT_NE(e.find("sent 605#2F6060000A000000"), std::string::npos) << e;
  EXPECT_NE(e.find("got 585#8060600030000906"), std::string::npos) << e;
  // Nothing after the refused write: no further configuration, no NMT start.
  EXPECT_EQ(w.sent_text().back(), "605#2F6060000A000000");
  EXPECT_FALSE(b.wants_sync());
}

TEST(Bringup, SdoTimeoutStopsAfter300msAndSendsTheClientAbort) {
  FakeCstNode node(5);
  node.silent_on(0x6076, 0);
  Bringup b(config_node5());
  Wire w{b, node};
  w.run(1000);
  ASSERT_TRUE(b.failed());
  EXPECT_EQ(w.now, 300 * kMs);  // ended on the cycle the 300 ms elapsed
  const std::string& e = b.error();
  EXPECT_NE(e.find("node 5: reading 0x6076:00 (rated torque) timed out"), std::string::npos) << e;
  EXPECT_NE(e.find("got nothing"), std::string::npos) << e;
  // §3.1 client abort on timeout, 0x05040000, for 0x6076:00.
  EXPECT_EQ(w.sent_text().back(), "605#8076600000000405");
}

TEST(Bringup, NoBootUpFailsNamingTheFrames) {
  FakeCstNode node(5);
  Bringup b(config_node5());
  Wire w{b, node};
  w.node_alive = false;
  w.run(3000);
  ASSERT_TRUE(b.failed());
  EXPECT_EQ(w.now, 2000 * kMs);
  EXPECT_NE(b.error().find("node 5: no boot-up 705#00 within 2000 ms"), std::string::npos) << b.error();
}

TEST(Bringup, NotA402DeviceIsRefused) {
  FakeCstNode node(5);
  node.set_od(0x1000, 0, 0x00000191, 4);
  Bringup b(config_node5());
  Wire w{b, node};
  w.run(100);
  ASSERT_TRUE(b.failed());
  EXPECT_NE(b.error().find("0x00000191 is not a CiA 402 drive"), std::string::npos) << b.error();
}

TEST(Bringup, RatedTorqueDifferentFromTheConfigurationIsRefused) {
  FakeCstNode node(5, {.inertia = 0.5, .rated_torque_mNm = 500});
  Bringup b(config_node5());
  Wire w{b, node};
  w.run(100);
  ASSERT_TRUE(b.failed());
  EXPECT_NE(b.error().find("rated torque 0x6076 [mNm] is 500 on the drive but 640"), std::string::npos) << b.error();
}

TEST(Bringup, DriveInFaultIsResetOnTheWay) {
  FakeCstNode node(5);
  Bringup b(config_node5());
  Wire w{b, node};
  node.inject_fault(0x2310, 0x03);
  w.run(100);
  ASSERT_TRUE(b.done()) << b.error();
  // The walk starts with the fault-reset edge: 0x0080 after a frame with bit 7 clear.
  std::vector<std::string> rpdos;
  for (const std::string& s : w.sent_text())
    if (s.rfind("205#", 0) == 0) rpdos.push_back(s);
  ASSERT_GE(rpdos.size(), 3u);
  EXPECT_EQ(rpdos[0], "205#00000000");
  EXPECT_EQ(rpdos[1], "205#80000000");
  EXPECT_EQ(rpdos.back(), "205#07000000");
  EXPECT_EQ(node.state(), canopen::DriveState::SwitchedOn);
}

TEST(Bringup, InterpolationPeriod) {
  EXPECT_EQ(interpolation_period(1'000'000), (std::pair<uint8_t, int8_t>{1, -3}));
  EXPECT_EQ(interpolation_period(2'000'000), (std::pair<uint8_t, int8_t>{2, -3}));
  EXPECT_EQ(interpolation_period(500'000), (std::pair<uint8_t, int8_t>{5, -4}));
  EXPECT_EQ(interpolation_period(250'000), (std::pair<uint8_t, int8_t>{25, -5}));
  EXPECT_FALSE(interpolation_period(0).has_value());
}

}  // namespace
}  // namespace torquelab::can::master
