// PDO mapping, remap sequence and packing against docs/canopen.md §4 (mapping entries,
// remap golden frames §4.1) and the TPDO1 / RPDO1 worked example of §8.6.
#include <gtest/gtest.h>

#include <array>
#include <stdexcept>
#include <string>

#include "can/canopen/frame_text.h"
#include "hal/can/canopen/cia402.h"
#include "hal/can/canopen/cob_id.h"
#include "hal/can/canopen/pdo.h"

namespace torquelab::canopen {
namespace {

using test::parse_frame;

TEST(CanopenPdo, Cia402MappingEntriesOfTheReference) {  // §4 list
  EXPECT_EQ(map402::kControlword.value(), 0x60400010u);
  EXPECT_EQ(map402::kStatusword.value(), 0x60410010u);
  EXPECT_EQ(map402::kModesOfOperation.value(), 0x60600008u);
  EXPECT_EQ(map402::kModesOfOperationDisplay.value(), 0x60610008u);
  EXPECT_EQ(map402::kTargetTorque.value(), 0x60710010u);
  EXPECT_EQ(map402::kTorqueActual.value(), 0x60770010u);
  EXPECT_EQ(map402::kPositionActual.value(), 0x60640020u);
  EXPECT_EQ(map402::kVelocityActual.value(), 0x606C0020u);
  EXPECT_EQ(map402::kErrorCode.value(), 0x603F0010u);
  EXPECT_EQ(map402::kTorqueOffset.value(), 0x60B20010u);
  const PdoMapEntry e = PdoMapEntry::from_value(0x60640020);
  EXPECT_EQ(e.index, 0x6064);
  EXPECT_EQ(e.subindex, 0);
  EXPECT_EQ(e.bits, 32);
}

TEST(CanopenPdo, ObjectIndicesAndDefaultCobIds) {  // §4 objects, §1
  EXPECT_EQ((PdoId{PdoKind::Rpdo, 1}.communication_index()), 0x1400);
  EXPECT_EQ((PdoId{PdoKind::Rpdo, 4}.mapping_index()), 0x1603);
  EXPECT_EQ((PdoId{PdoKind::Tpdo, 2}.communication_index()), 0x1801);
  EXPECT_EQ((PdoId{PdoKind::Tpdo, 1}.mapping_index()), 0x1A00);
  EXPECT_EQ(default_pdo_cob_id({PdoKind::Tpdo, 1}, 5), 0x185);
  EXPECT_EQ(default_pdo_cob_id({PdoKind::Rpdo, 1}, 5), 0x205);
}

const PdoLayout kTpdo1{{map402::kStatusword, Signedness::Unsigned},
                       {map402::kPositionActual, Signedness::Signed},
                       {map402::kTorqueActual, Signedness::Signed}};
const PdoLayout kRpdo1{{map402::kControlword, Signedness::Unsigned}, {map402::kTargetTorque, Signedness::Signed}};

void expect_sequence(const std::vector<SdoRequest>& seq, const std::vector<const char*>& golden) {
  ASSERT_EQ(seq.size(), golden.size());
  for (size_t i = 0; i < seq.size(); ++i) EXPECT_FRAME(encode(seq[i]), golden[i]) << "step " << i + 1;
}

TEST(CanopenPdo, RemapTpdo1GoldenSequence) {  // §4.1 left column
  expect_sequence(pdo_remap_sequence(5, {PdoKind::Tpdo, 1}, kTpdo1, 1, 0x00000185),
                  {"605#2300180185010080", "605#2F001A0000000000", "605#23001A0110004160", "605#23001A0220006460",
                   "605#23001A0310007760", "605#2F001A0003000000", "605#2F00180201000000", "605#2300180185010000"});
}

TEST(CanopenPdo, RemapRpdo1GoldenSequence) {  // §4.1 right column
  expect_sequence(pdo_remap_sequence(5, {PdoKind::Rpdo, 1}, kRpdo1, 1, 0x00000205),
                  {"605#2300140105020080", "605#2F00160000000000", "605#2300160110004060", "605#2300160210007160",
                   "605#2F00160002000000", "605#2F00140201000000", "605#2300140105020000"});
}

TEST(CanopenPdo, RemapChangesOnlyBit31OfTheCurrentCobId) {  // §4.1: keep bit 30 as read
  const auto seq = pdo_remap_sequence(5, {PdoKind::Tpdo, 1}, kTpdo1, 1, 0x40000185);
  EXPECT_FRAME(encode(seq.front()), "605#23001801850100C0");
  EXPECT_FRAME(encode(seq.back()), "605#2300180185010040");
}

TEST(CanopenPdo, UnpacksTheWorkedTpdo1) {  // §8.6: sw 0x0237, pos −123456, torque −42 ‰
  std::array<int64_t, 3> v{};
  ASSERT_EQ(unpack_pdo(kTpdo1, parse_frame("185#3702C01DFEFFD6FF"), v), PdoStatus::Ok);
  EXPECT_EQ(v[0], 0x0237);
  EXPECT_EQ(v[1], -123456);
  EXPECT_EQ(v[2], -42);
}

TEST(CanopenPdo, PacksTheWorkedRpdo1) {  // §8.6: cw 0x000F, target 250 ‰
  can_frame f{};
  f.can_id = rpdo_id(1, 5);
  const std::array<int64_t, 2> v{0x000F, 250};
  ASSERT_EQ(pack_pdo(kRpdo1, v, f), PdoStatus::Ok);
  EXPECT_FRAME(f, "205#0F00FA00");
}

TEST(CanopenPdo, SignednessDecidesTheSameBytes) {
  const PdoLayout u{{{0x2000, 1, 16}, Signedness::Unsigned}, {{0x2000, 2, 8}, Signedness::Unsigned}};
  const PdoLayout s{{{0x2000, 1, 16}, Signedness::Signed}, {{0x2000, 2, 8}, Signedness::Signed}};
  std::array<int64_t, 2> vu{}, vs{};
  ASSERT_EQ(unpack_pdo(u, parse_frame("181#FFFF80"), vu), PdoStatus::Ok);
  ASSERT_EQ(unpack_pdo(s, parse_frame("181#FFFF80"), vs), PdoStatus::Ok);
  EXPECT_EQ(vu[0], 65535);
  EXPECT_EQ(vu[1], 128);
  EXPECT_EQ(vs[0], -1);
  EXPECT_EQ(vs[1], -128);
  can_frame f{};
  EXPECT_EQ(pack_pdo(s, std::array<int64_t, 2>{-1, -128}, f), PdoStatus::Ok);
  EXPECT_FRAME(f, "000#FFFF80");
}

TEST(CanopenPdo, PackRejectsValuesOutsideTheirObject) {
  can_frame f{};
  f.len = 3;
  EXPECT_EQ(pack_pdo(kRpdo1, std::array<int64_t, 2>{0x000F, 40000}, f), PdoStatus::OutOfRange);
  EXPECT_EQ(pack_pdo(kRpdo1, std::array<int64_t, 2>{-1, 0}, f), PdoStatus::OutOfRange);
  EXPECT_EQ(pack_pdo(kRpdo1, std::array<int64_t, 2>{0x10000, 0}, f), PdoStatus::OutOfRange);
  EXPECT_EQ(pack_pdo(kRpdo1, std::array<int64_t, 1>{0}, f), PdoStatus::WrongCount);
  EXPECT_EQ(f.len, 3) << "frame untouched on failure";
  EXPECT_EQ(pack_pdo(kRpdo1, std::array<int64_t, 2>{0xFFFF, -32768}, f), PdoStatus::Ok);
  EXPECT_FRAME(f, "000#FFFF0080");
}

TEST(CanopenPdo, UnpackChecksTheLength) {  // §4 / §7: 0x8210 too short, 0x8220 too long
  std::array<int64_t, 3> v{};
  EXPECT_EQ(unpack_pdo(kTpdo1, parse_frame("185#3702C01D"), v), PdoStatus::TooShort);
  std::array<int64_t, 2> w{};
  EXPECT_EQ(unpack_pdo(kRpdo1, parse_frame("205#0F00FA0000"), w), PdoStatus::TooLong);
  EXPECT_EQ(w[1], 250);
}

TEST(CanopenPdo, LayoutRefusesMappingsAbove64Bit) {  // §4: sum ≤ 64 bit (abort 0x06040042)
  try {
    PdoLayout bad{{map402::kPositionActual}, {map402::kVelocityActual}, {map402::kStatusword}};
    FAIL() << "80 bit accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("64 bit"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("0x60410010"), std::string::npos) << e.what();
  }
  try {
    PdoLayout bad{{{0x2000, 1, 12}}};
    FAIL() << "12-bit entry accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("bit length 12"), std::string::npos) << e.what();
  }
  std::array<PdoField, 9> nine{};
  for (auto& f : nine) f.entry = {0x2000, 1, 8};
  EXPECT_THROW(PdoLayout{std::span<const PdoField>(nine)}, std::invalid_argument);
  EXPECT_EQ(kTpdo1.byte_length(), 8);
  EXPECT_EQ(kRpdo1.byte_length(), 4);
}

}  // namespace
}  // namespace torquelab::canopen
