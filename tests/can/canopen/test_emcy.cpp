// EMCY decode against docs/canopen.md §7 (layout, golden frames, code classes).
#include <gtest/gtest.h>

#include <string>

#include "can/canopen/frame_text.h"
#include "hal/can/canopen/emcy.h"

namespace torquelab::canopen {
namespace {

using test::parse_frame;

bool contains(const char* hay, const char* needle) { return std::string(hay).find(needle) != std::string::npos; }

TEST(CanopenEmcy, GoldenOverCurrentFrame) {  // `085#1023030000000000`
  const auto e = decode_emcy(parse_frame("085#1023030000000000"));
  ASSERT_TRUE(e.ok()) << e.error();
  EXPECT_EQ(e->node, 5);
  EXPECT_EQ(e->error_code, 0x2310);
  EXPECT_EQ(e->error_register, 0x03);
  EXPECT_FALSE(e->is_reset());
  EXPECT_EQ(error_register_text(e->error_register), "generic, current");
  EXPECT_TRUE(contains(emcy_code_text(e->error_code), "over-current"));
  EXPECT_FRAME(encode_emcy(*e), "085#1023030000000000");
}

TEST(CanopenEmcy, GoldenResetFrame) {
  const auto e = decode_emcy(parse_frame("085#0000000000000000"));
  ASSERT_TRUE(e.ok());
  EXPECT_TRUE(e->is_reset());
  EXPECT_EQ(error_register_text(e->error_register), "none");
}

TEST(CanopenEmcy, ManufacturerBytes) {
  const auto e = decode_emcy(parse_frame("081#3082110A0B0C0D0E"));
  ASSERT_TRUE(e.ok());
  EXPECT_EQ(e->node, 1);
  EXPECT_EQ(e->error_code, 0x8230);
  EXPECT_EQ(e->error_register, 0x11);
  EXPECT_EQ(e->manufacturer, (std::array<uint8_t, 5>{0x0A, 0x0B, 0x0C, 0x0D, 0x0E}));
}

TEST(CanopenEmcy, CodeClassesOfTheReference) {  // §7 class table
  const struct {
    uint16_t code;
    const char* words;
  } rows[] = {
      {0x0000, "no error"},
      {0x1000, "generic"},
      {0x2110, "input side"},
      {0x2200, "inside"},
      {0x2345, "output side"},
      {0x3110, "mains"},
      {0x3300, "output"},
      {0x4100, "ambient"},
      {0x4299, "device"},
      {0x5000, "hardware"},
      {0x6100, "internal"},
      {0x6200, "user"},
      {0x6300, "data set"},
      {0x7000, "additional modules"},
      {0x8110, "CAN overrun"},
      {0x8120, "error passive"},
      {0x8130, "heartbeat"},
      {0x8140, "bus-off"},
      {0x8150, "collision"},
      {0x8210, "length"},
      {0x8220, "exceeded"},
      {0x8240, "SYNC"},
      {0x8250, "RPDO timeout"},
      {0x9000, "external"},
      {0xF000, "additional functions"},
      {0xFF01, "device specific"},
      {0x3210, "over-voltage"},
      {0x3220, "under-voltage"},
      {0x4210, "over-temperature"},
      {0x7121, "motor blocked"},
      {0x7305, "sensor"},
      {0x8611, "following error"},
  };
  for (auto r : rows)
    EXPECT_TRUE(contains(emcy_code_text(r.code), r.words)) << std::hex << r.code << ": " << emcy_code_text(r.code);
}

TEST(CanopenEmcy, RejectionsNameTheProblem) {
  const auto sync = decode_emcy(parse_frame("080#"));
  ASSERT_FALSE(sync.ok());
  EXPECT_NE(sync.error().find("0x081..0x0FF"), std::string::npos) << sync.error();
  const auto shrt = decode_emcy(parse_frame("085#1023"));
  ASSERT_FALSE(shrt.ok());
  EXPECT_NE(shrt.error().find("DLC 2"), std::string::npos) << shrt.error();
}

}  // namespace
}  // namespace torquelab::canopen
