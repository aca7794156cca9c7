// The ATI Net CAN OEM emulator against the reference's protocol (docs/canopen.md §10): its
// replies decoded by the host-side codecs of hal/can/canopen/ati_ft.h give back the wrench that
// was set, within one gauge count.
#include <gtest/gtest.h>

#include "can/canopen/frame_text.h"
#include "hal/can/canopen/ati_ft.h"
#include "sim/can/ati_node.h"

namespace torquelab::can::emulator::test {
namespace {

using canopen::test::frame_text;
using canopen::test::parse_frame;

struct AtiBench {
  AtiBench() : node(AtiConfig{}, sink) {}
  std::vector<can_frame> ask(const can_frame& rq) {
    node.on_frame(rq);
    return sink.take();
  }
  /// Host side: counts, the six matrix rows, then the calibration.
  canopen::AtiCalibration read_calibration() {
    canopen::AtiCalibration cal;
    const auto counts = ask(canopen::ati_counts_request(0x68));
    EXPECT_EQ(counts.size(), 1u);
    const auto c = canopen::decode_ati_counts(0x68, counts.at(0));
    EXPECT_TRUE(c.ok()) << c.error();
    cal.counts_per_force = c->counts_per_force;
    cal.counts_per_torque = c->counts_per_torque;
    for (uint8_t r = 0; r < 6; ++r) {
      const auto rows = ask(canopen::ati_matrix_row_request(0x68, r));
      EXPECT_EQ(rows.size(), 3u);
      const auto row = canopen::decode_ati_matrix_row(0x68, std::span<const can_frame, 3>(rows.data(), 3));
      EXPECT_TRUE(row.ok()) << row.error();
      cal.matrix[r] = *row;
    }
    return cal;
  }
  FrameBuffer sink;
  AtiNode node;
};

TEST(AtiNode, SgRequestGivesTwoFramesThatDecodeToTheSetWrench) {
  AtiBench b;
  const Wrench w{12.5, -3.25, 100.0, 0.5, -1.234, 2.0};
  b.node.set_wrench(w);
  const auto cal = b.read_calibration();
  const auto frames = b.ask(parse_frame("680#"));
  ASSERT_EQ(frames.size(), 2u);
  EXPECT_EQ(frames[0].can_id, 0x680u);
  EXPECT_EQ(frames[0].len, 8);
  EXPECT_EQ(frames[1].can_id, 0x681u);
  EXPECT_EQ(frames[1].len, 6);
  canopen::AtiSampleAssembler assembler(0x68);
  EXPECT_EQ(assembler.on_request(), canopen::AtiSampleAssembler::Event::None);
  EXPECT_EQ(assembler.on_frame(frames[0]), canopen::AtiSampleAssembler::Event::None);
  ASSERT_EQ(assembler.on_frame(frames[1]), canopen::AtiSampleAssembler::Event::Sample);
  EXPECT_EQ(assembler.sample().status, 0);
  const auto got = canopen::ati_wrench(cal, assembler.sample(), {});
  for (int i = 0; i < 6; ++i) EXPECT_NEAR(got[i], w[i], i < 3 ? 1.0 / 64 : 1.0 / 2000) << "axis " << i;
}

TEST(AtiNode, StatusSourceAndOffsetAreReported) {
  AtiBench b;
  const auto cal = b.read_calibration();
  int calls = 0;
  b.node.set_wrench_source([&calls] {
    ++calls;
    return Wrench{0, 0, -9.81, 0, 0, 0};
  });
  b.node.set_status(0x8002);
  b.node.set_gauge_offset({100, 0, 0, 0, 0, -50});
  const auto frames = b.ask(canopen::ati_sg_request(0x68));
  ASSERT_EQ(frames.size(), 2u);
  EXPECT_EQ(calls, 1);
  const auto first = canopen::decode_ati_sg_first(0x68, frames[0]);
  const auto second = canopen::decode_ati_sg_second(0x68, frames[1]);
  ASSERT_TRUE(first.ok() && second.ok());
  EXPECT_EQ(first->status, 0x8002);
  EXPECT_TRUE(canopen::ati_status_critical(first->status));
  canopen::AtiSample s;
  s.sg = {first->sg0, second->sg1, first->sg2, second->sg3, first->sg4, second->sg5};
  EXPECT_EQ(s.sg[0], 100);
  EXPECT_EQ(s.sg[5], -50);
  const auto tared = canopen::ati_wrench(cal, s, {100, 0, 0, 0, 0, -50});  // software tare
  EXPECT_NEAR(tared[2], -9.81, 1.0 / 64);
  EXPECT_NEAR(tared[0], 0.0, 1e-12);
}

TEST(AtiNode, ConfigurationRepliesMatchTheReferenceLayout) {
  AtiBench b;
  EXPECT_EQ(frame_text(b.ask(parse_frame("687#")).at(0)), "687#000F4240000F4240");
  EXPECT_EQ(frame_text(b.ask(parse_frame("688#")).at(0)), "688#0203");
  EXPECT_EQ(frame_text(b.ask(parse_frame("686#03")).at(0)), "686#03");
  EXPECT_EQ(b.node.active_calibration(), 3);
  EXPECT_EQ(frame_text(b.ask(parse_frame("685#")).at(0)), "685#4654303030303031");  // "FT000001"
  EXPECT_TRUE(b.ask(parse_frame("68C#")).empty());                                  // reset: no reply
  EXPECT_TRUE(b.ask(parse_frame("690#")).empty());                                  // another base
  EXPECT_TRUE(b.ask(parse_frame("680#0000")).empty());                              // a reply, not a request
  // matrix row 0 = [31250, 0, 0, 0, 0, 0]: float32 31250 = 0x46F42400
  const auto row = b.ask(parse_frame("682#00"));
  ASSERT_EQ(row.size(), 3u);
  EXPECT_EQ(frame_text(row[0]), "682#46F4240000000000");
  EXPECT_EQ(frame_text(row[1]), "683#0000000000000000");
  EXPECT_EQ(frame_text(row[2]), "684#0000000000000000");
}

TEST(AtiNode, SaturatesAtGaugeRange) {
  AtiBench b;
  b.node.set_wrench({1e6, -1e6, 0, 0, 0, 0});
  const auto frames = b.ask(parse_frame("680#"));
  ASSERT_EQ(frames.size(), 2u);
  EXPECT_EQ(frame_text(frames[0]), "680#00007FFF00000000");
  EXPECT_EQ(frame_text(frames[1]), "681#800000000000");
}

}  // namespace
}  // namespace torquelab::can::emulator::test
