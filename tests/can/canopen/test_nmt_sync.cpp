// NMT, heartbeat, SYNC and COB-IDs against docs/canopen.md §1, §2, §5, §6.
#include <gtest/gtest.h>

#include "can/canopen/frame_text.h"
#include "hal/can/canopen/cob_id.h"
#include "hal/can/canopen/frame.h"
#include "hal/can/canopen/nmt.h"
#include "hal/can/canopen/sync.h"

namespace torquelab::canopen {
namespace {

using test::parse_frame;

TEST(CanopenCobId, PredefinedConnectionSetOfNode5) {  // §1 table
  EXPECT_EQ(emcy_id(5), 0x085);
  EXPECT_EQ(tpdo_id(1, 5), 0x185);
  EXPECT_EQ(tpdo_id(2, 5), 0x285);
  EXPECT_EQ(tpdo_id(3, 5), 0x385);
  EXPECT_EQ(tpdo_id(4, 5), 0x485);
  EXPECT_EQ(rpdo_id(1, 5), 0x205);
  EXPECT_EQ(rpdo_id(2, 5), 0x305);
  EXPECT_EQ(rpdo_id(3, 5), 0x405);
  EXPECT_EQ(rpdo_id(4, 5), 0x505);
  EXPECT_EQ(sdo_response_id(5), 0x585);
  EXPECT_EQ(sdo_request_id(5), 0x605);
  EXPECT_EQ(heartbeat_id(5), 0x705);
  EXPECT_EQ(emcy_id(127), 0x0FF);  // EMCY range 0x081–0x0FF
  EXPECT_FALSE(valid_node_id(0));
  EXPECT_FALSE(valid_node_id(128));
}

TEST(CanopenCobId, ClassifiesReceivedIds) {
  EXPECT_EQ(classify_cob_id(0x000).service, CobService::Nmt);
  EXPECT_EQ(classify_cob_id(0x080).service, CobService::Sync);  // not EMCY of node 0
  const CobInfo emcy = classify_cob_id(0x085);
  EXPECT_EQ(emcy.service, CobService::Emcy);
  EXPECT_EQ(emcy.node, 5);
  const CobInfo tpdo2 = classify_cob_id(0x285);
  EXPECT_EQ(tpdo2.service, CobService::Tpdo);
  EXPECT_EQ(tpdo2.pdo_number, 2);
  EXPECT_EQ(classify_cob_id(0x505).service, CobService::Rpdo);
  EXPECT_EQ(classify_cob_id(0x585).service, CobService::SdoResponse);
  EXPECT_EQ(classify_cob_id(0x605).service, CobService::SdoRequest);
  EXPECT_EQ(classify_cob_id(0x705).service, CobService::Heartbeat);
  EXPECT_EQ(classify_cob_id(0x7E5).service, CobService::Lss);
  EXPECT_EQ(classify_cob_id(0x680).service, CobService::Other);  // free for third parties
}

TEST(CanopenNmt, CommandFramesOfTheReference) {  // §2 examples and cs table
  EXPECT_FRAME(nmt_command(NmtCommand::Start, 5), "000#0105");
  EXPECT_FRAME(nmt_command(NmtCommand::Start, 0), "000#0100");
  EXPECT_FRAME(nmt_command(NmtCommand::ResetCommunication, 5), "000#8205");
  EXPECT_FRAME(nmt_command(NmtCommand::Stop, 5), "000#0205");
  EXPECT_FRAME(nmt_command(NmtCommand::EnterPreOperational, 5), "000#8005");
  EXPECT_FRAME(nmt_command(NmtCommand::ResetNode, 5), "000#8105");
}

TEST(CanopenNmt, HeartbeatDecodeWithStateNames) {  // §2 state bytes, §6
  struct Row {
    const char* frame;
    int node;
    NmtState state;
    const char* name;
  };
  const Row rows[] = {
      {"705#00", 5, NmtState::BootUp, "boot-up"},          {"705#05", 5, NmtState::Operational, "operational"},
      {"704#04", 4, NmtState::Stopped, "stopped"},         {"77F#7F", 127, NmtState::PreOperational, "pre-operational"},
      {"705#85", 5, NmtState::Operational, "operational"},  // bit 7 (guarding toggle) ignored
  };
  for (const Row& r : rows) {
    const auto hb = decode_heartbeat(parse_frame(r.frame));
    ASSERT_TRUE(hb.ok()) << r.frame << ": " << hb.error();
    EXPECT_EQ(hb->node, r.node) << r.frame;
    EXPECT_EQ(hb->state, r.state) << r.frame;
    EXPECT_STREQ(to_string(hb->state), r.name);
  }
  EXPECT_TRUE(decode_heartbeat(parse_frame("705#00"))->boot_up());
  EXPECT_FALSE(decode_heartbeat(parse_frame("705#05"))->boot_up());
}

TEST(CanopenNmt, HeartbeatRejectionsNameTheProblem) {
  const auto bad_state = decode_heartbeat(parse_frame("705#03"));
  ASSERT_FALSE(bad_state.ok());
  EXPECT_NE(bad_state.error().find("0x03"), std::string::npos) << bad_state.error();
  EXPECT_NE(bad_state.error().find("expected 00, 04, 05 or 7F"), std::string::npos) << bad_state.error();
  const auto bad_dlc = decode_heartbeat(parse_frame("705#"));
  ASSERT_FALSE(bad_dlc.ok());
  EXPECT_NE(bad_dlc.error().find("DLC 0, expected 1"), std::string::npos) << bad_dlc.error();
  const auto wrong_id = decode_heartbeat(parse_frame("185#05"));
  ASSERT_FALSE(wrong_id.ok());
  EXPECT_NE(wrong_id.error().find("185#05"), std::string::npos) << wrong_id.error();
  EXPECT_FALSE(decode_heartbeat(parse_frame("700#05")).ok());  // node 0 does not exist
}

TEST(CanopenNmt, MasterHeartbeatAndConsumerEntry) {  // §6, §3.1 row 0x1016:01
  EXPECT_FRAME(heartbeat_frame(1, NmtState::Operational), "701#05");
  EXPECT_FRAME(heartbeat_frame(5, NmtState::BootUp), "705#00");
  EXPECT_EQ(heartbeat_consumer_entry(1, 200), 0x000100C8u);
}

TEST(CanopenSync, FramesAndCounter) {  // §5
  EXPECT_FRAME(sync_frame(), "080#");
  EXPECT_FRAME(sync_frame(7), "080#07");
  SyncCounter c(3);
  EXPECT_EQ(c.next(), 1);
  EXPECT_EQ(c.next(), 2);
  EXPECT_EQ(c.next(), 3);
  EXPECT_EQ(c.next(), 1);
}

TEST(CanopenFrame, LibraryFormatterMatchesNotation) {
  EXPECT_EQ(to_string(parse_frame("605#2F6060000A000000")), "605#2F6060000A000000");
  EXPECT_EQ(to_string(parse_frame("080#")), "080#");
  EXPECT_EQ(to_string(parse_frame("12345678#01")), "12345678#01");
}

}  // namespace
}  // namespace torquelab::canopen
