// Expedited SDO client against docs/canopen.md §3 (layout, command specifiers, abort codes)
// and the golden vectors of §3.1, copied as text.
#include <gtest/gtest.h>

#include <cctype>
#include <string>

#include "can/canopen/frame_text.h"
#include "hal/can/canopen/nmt.h"
#include "hal/can/canopen/sdo.h"

namespace torquelab::canopen {
namespace {

using test::parse_frame;

std::string lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}
bool contains(const std::string& hay, const std::string& needle) {
  return lower(hay).find(lower(needle)) != std::string::npos;
}

struct Golden {
  SdoRequest request;
  const char* request_frame;   // nullptr: not in the table
  const char* response_frame;  // nullptr: not in the table
  SdoOutcome outcome;
  uint32_t value;  // Uploaded: value; Aborted: code
  uint8_t size;
};

// §3.1, row by row.
const Golden kGolden[] = {
    {SdoRequest::upload(2, 0x1018, 1), "602#4018100100000000", "582#4318100104000000", SdoOutcome::Uploaded, 4, 4},
    {SdoRequest::download(2, 0x1017, 0, SdoData::u16(4000)), "602#2B171000A00F0000", "582#6017100000000000",
     SdoOutcome::Downloaded, 0, 0},
    {SdoRequest::download(5, 0x6060, 0, SdoData::i8(10)), "605#2F6060000A000000", "585#6060600000000000",
     SdoOutcome::Downloaded, 0, 0},
    {SdoRequest::download(5, 0x1017, 0, SdoData::u16(100)), "605#2B17100064000000", "585#6017100000000000",
     SdoOutcome::Downloaded, 0, 0},
    {SdoRequest::download(5, 0x1016, 1, SdoData::u32(heartbeat_consumer_entry(1, 200))), "605#23161001C8000100",
     "585#6016100100000000", SdoOutcome::Downloaded, 0, 0},
    {SdoRequest::download(5, 0x60C2, 1, SdoData::u8(1)), "605#2FC2600101000000", nullptr, SdoOutcome::Downloaded, 0, 0},
    {SdoRequest::download(5, 0x60C2, 2, SdoData::i8(-3)), "605#2FC26002FD000000", nullptr, SdoOutcome::Downloaded, 0,
     0},
    {SdoRequest::download(5, 0x6007, 0, SdoData::i16(3)), "605#2B07600003000000", nullptr, SdoOutcome::Downloaded, 0,
     0},
    {SdoRequest::upload(5, 0x6041, 0, 2), "605#4041600000000000", "585#4B41600037020000", SdoOutcome::Uploaded, 0x0237,
     2},
    {SdoRequest::upload(5, 0x6061, 0, 1), "605#4061600000000000", "585#4F6160000A000000", SdoOutcome::Uploaded, 10, 1},
    {SdoRequest::upload(5, 0x1000, 0, 4), "605#4000100000000000", "585#4300100092010200", SdoOutcome::Uploaded,
     0x00020192, 4},
    {SdoRequest::upload(5, 0x6076, 0, 4), "605#4076600000000000", "585#4376600080020000", SdoOutcome::Uploaded, 640, 4},
    {SdoRequest::download(5, 0x6060, 0, SdoData::i8(10)), nullptr, "585#8060600011000906", SdoOutcome::Aborted,
     0x06090011, 0},
    {SdoRequest::download(5, 0x1A00, 1, SdoData::u32(0x60410010)), nullptr, "585#80001A0122000008", SdoOutcome::Aborted,
     0x08000022, 0},
};

TEST(CanopenSdo, GoldenRequestsEncodeByteForByte) {
  for (const Golden& g : kGolden)
    if (g.request_frame) {
      EXPECT_FRAME(encode(g.request), g.request_frame);
    }
}

TEST(CanopenSdo, GoldenResponsesDecode) {
  for (const Golden& g : kGolden) {
    if (!g.response_frame) continue;
    const SdoResult r = decode_sdo_response(g.request, parse_frame(g.response_frame));
    EXPECT_EQ(r.outcome, g.outcome) << g.response_frame << ": " << r.error;
    if (g.outcome == SdoOutcome::Uploaded) {
      EXPECT_EQ(r.value, g.value) << g.response_frame;
      EXPECT_EQ(r.size, g.size) << g.response_frame;
    }
    if (g.outcome == SdoOutcome::Aborted) {
      EXPECT_EQ(r.abort_code, g.value) << g.response_frame;
      EXPECT_FALSE(r.ok());
    }
  }
}

TEST(CanopenSdo, AbortMessagesCarryCodeAndText) {
  const SdoResult r =
      decode_sdo_response(SdoRequest::download(5, 0x1A00, 1, SdoData::u32(0)), parse_frame("585#80001A0122000008"));
  ASSERT_EQ(r.outcome, SdoOutcome::Aborted);
  EXPECT_TRUE(contains(r.error, "0x08000022")) << r.error;
  EXPECT_TRUE(contains(r.error, "present device state")) << r.error;
  EXPECT_EQ(r.index, 0x1A00);
  EXPECT_EQ(r.subindex, 1);
}

TEST(CanopenSdo, DownloadCommandSpecifierFollowsSize) {  // §3 table: 23 / 27 / 2B / 2F
  const struct {
    uint8_t size;
    uint8_t cs;
  } rows[] = {{4, 0x23}, {3, 0x27}, {2, 0x2B}, {1, 0x2F}};
  for (auto row : rows) {
    const can_frame f = encode(SdoRequest::download(5, 0x2000, 0, SdoData{0xFFFFFFFF, row.size}));
    EXPECT_EQ(f.data[0], row.cs) << int(row.size);
    EXPECT_EQ(f.len, 8);
    for (int i = 4 + row.size; i < 8; ++i) EXPECT_EQ(f.data[i], 0) << "unused bytes must be 0";
  }
}

TEST(CanopenSdo, UploadSizeVariants) {  // §3 response parsing rules
  // 3 bytes (0x47).
  SdoResult r = decode_sdo_response(SdoRequest::upload(5, 0x2000, 1), parse_frame("585#4700200101020300"));
  ASSERT_EQ(r.outcome, SdoOutcome::Uploaded) << r.error;
  EXPECT_EQ(r.size, 3);
  EXPECT_EQ(r.value, 0x030201u);
  // Size not indicated (0x42): length from the OD type.
  r = decode_sdo_response(SdoRequest::upload(5, 0x6077, 0, 2), parse_frame("585#42776000D6FF0000"));
  ASSERT_EQ(r.outcome, SdoOutcome::Uploaded) << r.error;
  EXPECT_EQ(r.size, 2);
  EXPECT_EQ(r.as_signed(), -42);
  // Short DLC from some devices: `4F 00 14 02 FE` is accepted (DLC 5 = 4 + 1).
  r = decode_sdo_response(SdoRequest::upload(5, 0x1400, 2), parse_frame("585#4F001402FE"));
  ASSERT_EQ(r.outcome, SdoOutcome::Uploaded) << r.error;
  EXPECT_EQ(r.value, 0xFEu);
  EXPECT_EQ(r.as_signed(), -2);  // as INTEGER8
  // INTEGER8 −3 (§3.1 `FD`) read back.
  r = decode_sdo_response(SdoRequest::upload(5, 0x60C2, 2, 1), parse_frame("585#4FC26002FD000000"));
  EXPECT_EQ(r.as_signed(), -3);
}

TEST(CanopenSdo, EveryAbortCodeOfTheReferenceHasItsText) {  // §3 abort table
  const struct {
    uint32_t code;
    const char* words;
  } rows[] = {
      {0x05030000, "toggle bit not alternated"},
      {0x05040000, "timed out"},
      {0x05040001, "command specifier"},
      {0x05040005, "out of memory"},
      {0x06010000, "unsupported access"},
      {0x06010001, "write-only"},
      {0x06010002, "read-only"},
      {0x06020000, "object does not exist"},
      {0x06040041, "cannot be mapped"},
      {0x06040042, "exceed"},
      {0x06040043, "general parameter incompatibility"},
      {0x06040047, "general internal incompatibility"},
      {0x06060000, "hardware error"},
      {0x06070010, "length mismatch"},
      {0x06070012, "too long"},
      {0x06070013, "too short"},
      {0x06090011, "sub-index does not exist"},
      {0x06090030, "invalid value"},
      {0x06090031, "too high"},
      {0x06090032, "too low"},
      {0x06090036, "minimum"},
      {0x060A0023, "resource not available"},
      {0x08000000, "general error"},
      {0x08000020, "data cannot be transferred or stored"},
      {0x08000021, "local control"},
      {0x08000022, "present device state"},
      {0x08000023, "object dictionary"},
      {0x08000024, "no data available"},
  };
  for (auto row : rows) {
    const char* text = sdo_abort_text(row.code);
    ASSERT_NE(text, nullptr) << std::hex << row.code;
    EXPECT_TRUE(contains(text, row.words)) << std::hex << row.code << ": " << text;
  }
  EXPECT_EQ(sdo_abort_text(0x12345678), nullptr);
}

// Malformed replies: each names what was wrong and what was expected.
struct Bad {
  const char* what;
  SdoRequest request;
  const char* reply;
  const char* must_mention[2];
  uint32_t client_abort;
};
const Bad kBad[] = {
    {"wrong COB-ID", SdoRequest::upload(5, 0x6041, 0, 2), "586#4B41600037020000", {"586#", "0x585"}, 0},
    {"index mismatch",
     SdoRequest::upload(5, 0x6041, 0, 2),
     "585#4B61600037020000",
     {"0x6061:00", "expected 0x6041:00"},
     0x06040043},
    {"sub-index mismatch",
     SdoRequest::download(5, 0x1016, 1, SdoData::u32(0)),
     "585#6016100200000000",
     {"0x1016:02", "expected 0x1016:01"},
     0x06040043},
    {"wrong size: 4 bytes whose high half is not an extension",
     SdoRequest::upload(5, 0x6041, 0, 2),
     "585#4341600037020100",
     {"4 data bytes", "expected 2"},
     0x06070010},
    {"wrong size: shorter than the object",
     SdoRequest::upload(5, 0x6041, 0, 2),
     "585#4F41600037000000",
     {"1 data bytes", "expected 2"},
     0x06070010},
    {"DLC too short for data",
     SdoRequest::upload(5, 0x6041, 0, 2),
     "585#4B416000",
     {"DLC 4", "expected at least 6"},
     0x06070010},
    {"DLC below 4", SdoRequest::upload(5, 0x6041, 0), "585#4B41", {"DLC 2", "at least 4"}, 0x05040001},
    {"download answered by upload response",
     SdoRequest::download(5, 0x6060, 0, SdoData::i8(10)),
     "585#4F6060000A000000",
     {"upload response", "expected 0x60"},
     0x05040001},
    {"upload answered by download response",
     SdoRequest::upload(5, 0x6041, 0),
     "585#6041600000000000",
     {"download response", "expected an upload response"},
     0x05040001},
    {"invalid command specifier",
     SdoRequest::upload(5, 0x6041, 0),
     "585#E041600000000000",
     {"0xE0", "expected"},
     0x05040001},
    {"segmented upload",
     SdoRequest::upload(5, 0x1008, 0),
     "585#4108100010000000",
     {"segmented", "expedited"},
     0x05040001},
    {"truncated abort", SdoRequest::upload(5, 0x6041, 0), "585#80416000", {"abort", "expected 8"}, 0},
    {"29-bit frame",
     SdoRequest::upload(5, 0x6041, 0),
     "00000585#4B41600037020000",
     {"standard data frame", "0x585"},
     0},
};

// Item 5 of issue 25: some devices answer an upload of a 1- or 2-byte object with a 4-byte
// expedited reply (0x43). python-canopen's SdoClient.upload accepts it and truncates to the
// object's size. Here the low bytes are taken when the rest is a plain zero or sign extension
// (a value that does not fit the object is still refused).
TEST(CanopenSdo, LongerReplyForASmallObjectIsTruncatedWhenItsExtraBytesAreAnExtension) {
  const SdoResult mode = decode_sdo_response(SdoRequest::upload(5, 0x6061, 0, 1), parse_frame("585#436160000A000000"));
  ASSERT_EQ(mode.outcome, SdoOutcome::Uploaded) << mode.error;
  EXPECT_EQ(mode.size, 1);
  EXPECT_EQ(mode.as_signed(), 10);
  const SdoResult max = decode_sdo_response(SdoRequest::upload(5, 0x6072, 0, 2), parse_frame("585#43726000B80B0000"));
  ASSERT_EQ(max.outcome, SdoOutcome::Uploaded) << max.error;
  EXPECT_EQ(max.value, 3000u);
  const SdoResult neg = decode_sdo_response(SdoRequest::upload(5, 0x6061, 0, 1), parse_frame("585#43616000FDFFFFFF"));
  ASSERT_EQ(neg.outcome, SdoOutcome::Uploaded) << neg.error;
  EXPECT_EQ(neg.as_signed(), -3);
}

TEST(CanopenSdo, MalformedRepliesAreRejectedWithAReason) {
  for (const Bad& b : kBad) {
    const SdoResult r = decode_sdo_response(b.request, parse_frame(b.reply));
    EXPECT_EQ(r.outcome, SdoOutcome::Malformed) << b.what;
    for (const char* m : b.must_mention) EXPECT_TRUE(contains(r.error, m)) << b.what << ": " << r.error;
    EXPECT_EQ(r.abort_code, b.client_abort) << b.what;
  }
}

TEST(CanopenSdo, TransferTimesOutWithClientAbort) {  // §3.1 last row, §3 client rules
  SdoTransfer t(300'000'000);
  const SdoRequest req = SdoRequest::download(5, 0x6060, 0, SdoData::i8(10));
  EXPECT_FRAME(t.start(req, 1'000'000'000), "605#2F6060000A000000");
  EXPECT_TRUE(t.pending());
  EXPECT_FALSE(t.check_timeout(1'299'999'999).has_value());
  const auto e = t.check_timeout(1'300'000'000);
  ASSERT_TRUE(e.has_value());
  EXPECT_EQ(e->result.outcome, SdoOutcome::TimedOut);
  EXPECT_EQ(e->result.abort_code, 0x05040000u);
  ASSERT_TRUE(e->send.has_value());
  EXPECT_FRAME(*e->send, "605#8060600000000405");
  EXPECT_TRUE(contains(e->result.error, "300 ms")) << e->result.error;
  EXPECT_FALSE(t.pending());
  EXPECT_FALSE(t.check_timeout(2'000'000'000).has_value());  // ends once
}

TEST(CanopenSdo, TransferIgnoresOtherTrafficAndEndsOnItsReply) {
  SdoTransfer t;
  t.start(SdoRequest::upload(5, 0x6041, 0, 2), 0);
  EXPECT_FALSE(t.on_frame(parse_frame("185#3702C01DFEFFD6FF")).has_value());
  EXPECT_FALSE(t.on_frame(parse_frame("586#4B41600037020000")).has_value());  // another server
  EXPECT_TRUE(t.pending());
  const auto e = t.on_frame(parse_frame("585#4B41600037020000"));
  ASSERT_TRUE(e.has_value());
  EXPECT_EQ(e->result.outcome, SdoOutcome::Uploaded);
  EXPECT_EQ(e->result.value, 0x0237u);
  EXPECT_FALSE(e->send.has_value());
  EXPECT_FALSE(t.pending());
  EXPECT_FALSE(t.on_frame(parse_frame("585#4B41600037020000")).has_value());  // nothing pending
}

TEST(CanopenSdo, TransferAbortsAMismatchedReply) {  // §3: mismatch → abort 0x06040043
  SdoTransfer t;
  t.start(SdoRequest::upload(5, 0x6041, 0, 2), 0);
  const auto e = t.on_frame(parse_frame("585#4B61600037020000"));
  ASSERT_TRUE(e.has_value());
  EXPECT_EQ(e->result.outcome, SdoOutcome::Malformed);
  ASSERT_TRUE(e->send.has_value());
  EXPECT_FRAME(*e->send, "605#8041600043000406");  // abort of 0x6041:00, code LE
}

}  // namespace
}  // namespace torquelab::canopen
