// The SocketCAN filter rule (docs/canopen.md §11) against hand-worked cases. Every expected
// value below was worked out from (id & mask) == (f.id & mask), OR / JOIN and CAN_INV_FILTER,
// not taken from the code.
#include <gtest/gtest.h>

#include <vector>

#include "hal/can/port/filter.h"

namespace torquelab::can {
namespace {

can_frame with_id(canid_t id) {
  can_frame f{};
  f.can_id = id;
  return f;
}

bool any_of(const std::vector<can_filter>& filters, canid_t id) {
  return accepts(filters, FilterMode::any, with_id(id));
}
bool all_of(const std::vector<can_filter>& filters, canid_t id) {
  return accepts(filters, FilterMode::join, with_id(id));
}

TEST(FilterRule, DefaultFilterAcceptsEveryDataFrame) {
  const auto filters = default_filters();
  ASSERT_EQ(filters.size(), 1u);
  EXPECT_TRUE(any_of(filters, 0x000));
  EXPECT_TRUE(any_of(filters, 0x7FF));
  EXPECT_TRUE(any_of(filters, 0x1ABCDEF0 | CAN_EFF_FLAG));
  EXPECT_TRUE(any_of(filters, 0x123 | CAN_RTR_FLAG));
  EXPECT_TRUE(all_of(filters, 0x555));
}

TEST(FilterRule, EmptyListReceivesNothing) {
  const std::vector<can_filter> none;
  EXPECT_FALSE(any_of(none, 0x000));
  EXPECT_FALSE(any_of(none, 0x123));
  EXPECT_FALSE(any_of(none, 0x1ABCDEF0 | CAN_EFF_FLAG));
  EXPECT_FALSE(all_of(none, 0x123));
}

TEST(FilterRule, ReferenceExampleIsAnOrOfExactAndRange) {
  // §11: {0x080, CAN_SFF_MASK} = 0x080 exactly; {0x180, 0x780} = 0x180..0x1FF.
  const std::vector<can_filter> f = {{0x080, CAN_SFF_MASK}, {0x180, 0x780}};
  EXPECT_TRUE(any_of(f, 0x080));
  EXPECT_FALSE(any_of(f, 0x081));
  EXPECT_FALSE(any_of(f, 0x000));
  EXPECT_FALSE(any_of(f, 0x17F));
  EXPECT_TRUE(any_of(f, 0x180));
  EXPECT_TRUE(any_of(f, 0x1C3));
  EXPECT_TRUE(any_of(f, 0x1FF));
  EXPECT_FALSE(any_of(f, 0x200));
  EXPECT_FALSE(any_of(f, 0x580));  // 0x580 & 0x780 = 0x580 != 0x180
}

TEST(FilterRule, JoinRequiresEveryFilter) {
  // {0x100, 0x700}: 0x100..0x1FF; {0x001, 0x001}: odd IDs.
  const std::vector<can_filter> f = {{0x100, 0x700}, {0x001, 0x001}};
  // AND: odd IDs in 0x100..0x1FF.
  EXPECT_TRUE(all_of(f, 0x101));
  EXPECT_TRUE(all_of(f, 0x1FF));
  EXPECT_FALSE(all_of(f, 0x102));  // in range, even
  EXPECT_FALSE(all_of(f, 0x201));  // odd, out of range
  // OR: either.
  EXPECT_TRUE(any_of(f, 0x102));
  EXPECT_TRUE(any_of(f, 0x201));
  EXPECT_FALSE(any_of(f, 0x200));
}

TEST(FilterRule, InvFilterInvertsOneFilter) {
  const std::vector<can_filter> all_but_0x123 = {{0x123 | CAN_INV_FILTER, CAN_SFF_MASK}};
  EXPECT_FALSE(any_of(all_but_0x123, 0x123));
  EXPECT_TRUE(any_of(all_but_0x123, 0x124));
  EXPECT_TRUE(any_of(all_but_0x123, 0x000));

  // JOIN of a range and an inverted exact ID: 0x100..0x1FF without 0x155.
  const std::vector<can_filter> range_without = {{0x100, 0x700}, {0x155 | CAN_INV_FILTER, CAN_SFF_MASK}};
  EXPECT_TRUE(all_of(range_without, 0x154));
  EXPECT_FALSE(all_of(range_without, 0x155));
  EXPECT_TRUE(all_of(range_without, 0x156));
  EXPECT_FALSE(all_of(range_without, 0x255));
  // The same pair ORed: the inverted filter alone lets everything but 0x155 through, and the
  // range lets 0x155 through, so every ID passes.
  EXPECT_TRUE(any_of(range_without, 0x155));
  EXPECT_TRUE(any_of(range_without, 0x255));
}

TEST(FilterRule, EffFlagInMaskSeparatesStandardFromExtended) {
  // Without CAN_EFF_FLAG in the mask only the low 11 bits are compared: an extended frame
  // whose low 11 bits are 0x123 passes too (0x1800123 & 0x7FF = 0x123).
  const std::vector<can_filter> loose = {{0x123, CAN_SFF_MASK}};
  EXPECT_TRUE(any_of(loose, 0x123));
  EXPECT_TRUE(any_of(loose, 0x123 | CAN_EFF_FLAG));
  EXPECT_TRUE(any_of(loose, 0x1800123 | CAN_EFF_FLAG));

  const std::vector<can_filter> sff_only = {{0x123, CAN_SFF_MASK | CAN_EFF_FLAG}};
  EXPECT_TRUE(any_of(sff_only, 0x123));
  EXPECT_FALSE(any_of(sff_only, 0x123 | CAN_EFF_FLAG));
  EXPECT_FALSE(any_of(sff_only, 0x1800123 | CAN_EFF_FLAG));

  const std::vector<can_filter> eff_exact = {{0x12345678 | CAN_EFF_FLAG, CAN_EFF_MASK | CAN_EFF_FLAG}};
  EXPECT_TRUE(any_of(eff_exact, 0x12345678 | CAN_EFF_FLAG));
  EXPECT_FALSE(any_of(eff_exact, 0x12345679 | CAN_EFF_FLAG));
  EXPECT_FALSE(any_of(eff_exact, 0x678));  // same low bits, standard frame
}

TEST(FilterRule, RtrFlagInMaskSeparatesRemoteFromData) {
  const canid_t exact = CAN_SFF_MASK | CAN_EFF_FLAG | CAN_RTR_FLAG;
  const std::vector<can_filter> data_only = {{0x123, exact}};
  EXPECT_TRUE(any_of(data_only, 0x123));
  EXPECT_FALSE(any_of(data_only, 0x123 | CAN_RTR_FLAG));

  const std::vector<can_filter> rtr_only = {{0x123 | CAN_RTR_FLAG, exact}};
  EXPECT_FALSE(any_of(rtr_only, 0x123));
  EXPECT_TRUE(any_of(rtr_only, 0x123 | CAN_RTR_FLAG));

  const std::vector<can_filter> either = {{0x123, CAN_SFF_MASK}};
  EXPECT_TRUE(any_of(either, 0x123 | CAN_RTR_FLAG));
}

TEST(FilterRule, ErrorFramesIgnoreFiltersAndFollowTheErrorMask) {
  const can_frame busoff = with_id(CAN_ERR_FLAG | CAN_ERR_BUSOFF);
  const can_frame crtl = with_id(CAN_ERR_FLAG | CAN_ERR_CRTL);
  // The accept-all filter does not let error frames through: only the error mask does.
  EXPECT_FALSE(accepts(default_filters(), FilterMode::any, busoff));
  EXPECT_FALSE(accepts_error(0, busoff));  // default mask: none
  EXPECT_TRUE(accepts_error(CAN_ERR_BUSOFF, busoff));
  EXPECT_FALSE(accepts_error(CAN_ERR_BUSOFF, crtl));
  EXPECT_TRUE(accepts_error(CAN_ERR_MASK, busoff));
  EXPECT_TRUE(accepts_error(CAN_ERR_MASK, crtl));
  EXPECT_TRUE(accepts_error(CAN_ERR_BUSOFF | CAN_ERR_CRTL, crtl));
  // The mask never makes a data frame an error frame.
  EXPECT_FALSE(accepts_error(CAN_ERR_MASK, with_id(0x040)));

  // The combined decision: no data filters, but busoff subscribed.
  EXPECT_TRUE(delivers({}, FilterMode::any, CAN_ERR_BUSOFF, busoff));
  EXPECT_FALSE(delivers({}, FilterMode::any, CAN_ERR_BUSOFF, with_id(0x123)));
  EXPECT_TRUE(delivers(default_filters(), FilterMode::any, 0, with_id(0x123)));
  EXPECT_FALSE(delivers(default_filters(), FilterMode::any, 0, busoff));
}

TEST(FilterRule, ErrFlagInAFilterMaskNeverMatchesDataFrames) {
  // In the kernel a CAN_RAW_FILTER entry whose mask has CAN_ERR_FLAG is an error-frame
  // subscription; it matches no data frame, so it blocks a JOIN.
  const std::vector<can_filter> f = {{0, CAN_ERR_FLAG | CAN_ERR_BUSOFF}};
  EXPECT_FALSE(any_of(f, 0x000));
  const std::vector<can_filter> joined = {{0x100, 0x700}, {0, CAN_ERR_FLAG}};
  EXPECT_FALSE(all_of(joined, 0x100));
  EXPECT_TRUE(any_of(joined, 0x100));
}

}  // namespace
}  // namespace torquelab::can
