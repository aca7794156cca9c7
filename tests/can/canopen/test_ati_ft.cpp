// ATI Net CAN OEM codec against the decode vectors of docs/canopen.md §10 (base 0x68).
#include <gtest/gtest.h>

#include <array>
#include <string>

#include "can/canopen/frame_text.h"
#include "hal/can/canopen/ati_ft.h"

namespace torquelab::canopen {
namespace {

using test::parse_frame;
constexpr uint8_t kBase = 0x68;

TEST(AtiFt, IdsAndRequests) {
  EXPECT_EQ(ati_id(kBase, 0), 0x680);
  EXPECT_EQ(ati_id(kBase, 0xF), 0x68F);
  EXPECT_EQ(ati_id(0x20, 0), 0x200);  // the collision with RPDO1 the reference warns about
  EXPECT_FRAME(ati_sg_request(kBase), "680#");
  EXPECT_FRAME(ati_matrix_row_request(kBase, 2), "682#02");
  EXPECT_FRAME(ati_counts_request(kBase), "687#");
  EXPECT_FRAME(ati_units_request(kBase), "688#");
  EXPECT_FRAME(ati_set_calibration_request(kBase, 0), "686#00");
}

TEST(AtiFt, GoldenSgFramesBigEndian) {
  const auto a = decode_ati_sg_first(kBase, parse_frame("680#00000123FFFE03E8"));
  ASSERT_TRUE(a.ok()) << a.error();
  EXPECT_EQ(a->status, 0x0000);
  EXPECT_EQ(a->sg0, 291);
  EXPECT_EQ(a->sg2, -2);
  EXPECT_EQ(a->sg4, 1000);
  const auto b = decode_ati_sg_second(kBase, parse_frame("681#FB2E00007FFF"));
  ASSERT_TRUE(b.ok()) << b.error();
  EXPECT_EQ(b->sg1, -1234);
  EXPECT_EQ(b->sg3, 0);
  EXPECT_EQ(b->sg5, 32767);
}

TEST(AtiFt, GoldenMatrixRowCountsAndUnits) {
  const std::array<can_frame, 3> row_frames{parse_frame("682#3F800000BF800000"), parse_frame("683#3F0000003E800000"),
                                            parse_frame("684#C00000003A83126F")};
  const auto row = decode_ati_matrix_row(kBase, row_frames);
  ASSERT_TRUE(row.ok()) << row.error();
  const std::array<float, 6> expected{1.0f, -1.0f, 0.5f, 0.25f, -2.0f, 0.001f};
  for (int i = 0; i < 6; ++i) EXPECT_FLOAT_EQ((*row)[i], expected[i]) << i;

  const auto counts = decode_ati_counts(kBase, parse_frame("687#000F4240000F4240"));
  ASSERT_TRUE(counts.ok()) << counts.error();
  EXPECT_EQ(counts->counts_per_force, 1000000u);
  EXPECT_EQ(counts->counts_per_torque, 1000000u);

  const auto units = decode_ati_units(kBase, parse_frame("688#0203"));
  ASSERT_TRUE(units.ok()) << units.error();
  EXPECT_STREQ(ati_force_unit_name(units->force), "N");
  EXPECT_STREQ(ati_torque_unit_name(units->torque), "N·m");
}

TEST(AtiFt, DecodersRejectWrongIdAndLength) {
  const auto short2 = decode_ati_sg_second(kBase, parse_frame("681#FB2E0000"));
  ASSERT_FALSE(short2.ok());
  EXPECT_NE(short2.error().find("DLC 4, expected 6"), std::string::npos) << short2.error();
  const auto wrong = decode_ati_sg_first(kBase, parse_frame("690#00000123FFFE03E8"));
  ASSERT_FALSE(wrong.ok());
  EXPECT_NE(wrong.error().find("expected ID 0x680"), std::string::npos) << wrong.error();
  const std::array<can_frame, 3> swapped{parse_frame("683#3F0000003E800000"), parse_frame("682#3F800000BF800000"),
                                         parse_frame("684#C00000003A83126F")};
  EXPECT_FALSE(decode_ati_matrix_row(kBase, swapped).ok());
}

TEST(AtiFt, AssemblerPairsTheTwoFramesInIndexOrder) {
  AtiSampleAssembler a(kBase);
  EXPECT_EQ(a.on_request(), AtiSampleAssembler::Event::None);
  EXPECT_EQ(a.on_frame(parse_frame("680#")), AtiSampleAssembler::Event::None);  // own request
  EXPECT_EQ(a.on_frame(parse_frame("185#3702C01DFEFFD6FF")), AtiSampleAssembler::Event::None);
  EXPECT_EQ(a.on_frame(parse_frame("680#00000123FFFE03E8")), AtiSampleAssembler::Event::None);
  EXPECT_EQ(a.on_frame(parse_frame("681#FB2E00007FFF")), AtiSampleAssembler::Event::Sample);
  EXPECT_EQ(a.sample().status, 0);
  EXPECT_EQ(a.sample().sg, (std::array<int16_t, 6>{291, -1234, -2, 0, 1000, 32767}));
}

TEST(AtiFt, AssemblerReportsMissingAndOutOfOrderFrames) {
  using E = AtiSampleAssembler::Event;
  AtiSampleAssembler a(kBase);
  EXPECT_EQ(a.on_frame(parse_frame("681#FB2E00007FFF")), E::OutOfOrder);
  EXPECT_EQ(a.on_frame(parse_frame("680#00000123FFFE03E8")), E::None);
  EXPECT_EQ(a.on_frame(parse_frame("680#00000124FFFE03E8")), E::MissingSecond);
  EXPECT_EQ(a.on_frame(parse_frame("681#FB2E00007FFF")), E::Sample);
  EXPECT_EQ(a.sample().sg[0], 292) << "the newer first frame is paired";
  EXPECT_EQ(a.on_frame(parse_frame("680#00000123FFFE03E8")), E::None);
  EXPECT_EQ(a.on_request(), E::MissingSecond);
  EXPECT_EQ(a.on_frame(parse_frame("681#FB2E00007FFF")), E::OutOfOrder);
  EXPECT_EQ(a.on_frame(parse_frame("680#0000")), E::Malformed);
}

TEST(AtiFt, WrenchFromMatrixBiasAndCounts) {  // §10 conversion, computed by hand
  AtiCalibration cal;
  cal.matrix[2] = {1.0f, -1.0f, 0.5f, 0.25f, -2.0f, 0.001f};  // Fz row of the golden vector
  cal.matrix[3][0] = 2.0f;                                    // Tx = 2 · (SG0 − bias0)
  cal.counts_per_force = 1000000;
  cal.counts_per_torque = 1000;
  AtiSample s;
  s.sg = {291, -1234, -2, 0, 1000, 32767};
  const std::array<double, 6> bias{1, 0, 0, 0, 0, 0};
  const auto w = ati_wrench(cal, s, bias);
  // Fz = (290 + 1234 − 1 + 0 − 2000 + 32.767) / 1e6
  EXPECT_NEAR(w[2], -444.233e-6, 1e-10);
  EXPECT_NEAR(w[3], 2.0 * 290 / 1000, 1e-12);
  EXPECT_EQ(w[0], 0.0);
}

TEST(AtiFt, CriticalStatusBits) {  // §10: bits 1–7, 11, 12
  for (int bit : {1, 2, 3, 4, 5, 6, 7, 11, 12}) EXPECT_TRUE(ati_status_critical(1u << bit)) << bit;
  for (int bit : {0, 8, 9, 10, 13, 14, 15}) EXPECT_FALSE(ati_status_critical(1u << bit)) << bit;
}

}  // namespace
}  // namespace torquelab::canopen
