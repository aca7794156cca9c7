// SdoChannel / SdoClient: one pending transfer per node, timeout, and failure messages naming
// node, object, what was sent and what came back (docs/canopen.md §3, golden vectors §3.1).
#include <gtest/gtest.h>

#include <chrono>
#include <thread>

#include "can/canopen/frame_text.h"
#include "hal/can/master/sdo_client.h"
#include "hal/can/port/hub.h"
#include "hal/can/port/hub_port.h"
#include "can/master/fake_cst_node.h"
#include "can/port/port_test_support.h"

namespace torquelab::can::master {
namespace {

using canopen::SdoData;
using canopen::SdoRequest;
using canopen::test::parse_frame;

TEST(SdoChannel, GoldenWriteAndRead) {
  SdoChannel ch;
  EXPECT_FRAME(ch.start(SdoRequest::download(2, 0x1017, 0, SdoData::u16(4000)), 0), "602#2B171000A00F0000");
  auto c = ch.on_frame(parse_frame("582#6017100000000000"));
  ASSERT_TRUE(c && c->ok());
  EXPECT_TRUE(c->error.empty());
  EXPECT_FRAME(ch.start(SdoRequest::upload(5, 0x6076, 0, 4), 0), "605#4076600000000000");
  EXPECT_FALSE(ch.on_frame(parse_frame("586#4376600080020000")));  // another node: not ours
  c = ch.on_frame(parse_frame("585#4376600080020000"));
  ASSERT_TRUE(c && c->ok());
  EXPECT_EQ(c->result.value, 640u);
}

TEST(SdoChannel, AbortMessageNamesNodeObjectValueAndFrames) {
  SdoChannel ch;
  ch.start(SdoRequest::download(5, 0x6060, 0, SdoData::i8(10)), 0, "CST");
  auto c = ch.on_frame(parse_frame("585#8060600011000906"));
  ASSERT_TRUE(c);
  EXPECT_FALSE(c->ok());
  EXPECT_EQ(c->error,
            "node 5: writing 0x6060:00 = 10 (CST) refused: abort 0x06090011 sub-index does not exist "
            "[sent 605#2F6060000A000000, got 585#8060600011000906]");
}

TEST(SdoChannel, MalformedReplyIsAnErrorWithBothFrames) {
  SdoChannel ch;
  ch.start(SdoRequest::upload(5, 0x6041, 0, 2), 0, "statusword");
  auto c = ch.on_frame(parse_frame("585#4B42600037020000"));  // echoes 0x6042, not 0x6041
  ASSERT_TRUE(c);
  EXPECT_EQ(c->result.outcome, canopen::SdoOutcome::Malformed);
  EXPECT_NE(c->error.find("node 5: reading 0x6041:00 (statusword) failed, malformed reply"), std::string::npos)
      << c->error;
  EXPECT_NE(c->error.find("got 585#4B42600037020000"), std::string::npos) << c->error;
  ASSERT_TRUE(c->client_abort);
}

TEST(SdoChannel, TimeoutAtExactly300ms) {
  SdoChannel ch(300'000'000);
  ch.start(SdoRequest::upload(5, 0x6060, 0, 1), 1'000);
  EXPECT_FALSE(ch.check_timeout(1'000 + 299'999'999));
  auto c = ch.check_timeout(1'000 + 300'000'000);
  ASSERT_TRUE(c);
  EXPECT_EQ(c->result.outcome, canopen::SdoOutcome::TimedOut);
  ASSERT_TRUE(c->client_abort);
  EXPECT_FRAME(*c->client_abort, "605#8060600000000405");  // §3.1 client abort on timeout
  EXPECT_NE(c->error.find("node 5: reading 0x6060:00 timed out"), std::string::npos) << c->error;
  EXPECT_NE(c->error.find("got nothing"), std::string::npos) << c->error;
  EXPECT_FALSE(ch.pending());
}

TEST(SdoClient, OnePendingTransferPerNodeOverTheHub) {
  const std::string bus = test::bus_name("sdo");
  Hub hub(bus);
  hub.start();
  HubPort port(bus);
  test::HubNode n5(bus, 5), n6(bus, 6);
  ASSERT_TRUE(test::wait_until([&] { return hub.client_count() == 3; }));
  n5.with([](test::FakeCstNode& n) { return n.on_frame(parse_frame("000#8205")).size(); });
  n6.with([](test::FakeCstNode& n) { return n.on_frame(parse_frame("000#8206")).size(); });

  SdoClient client(port);
  const int64_t t0 = monotonic_now().count();
  EXPECT_FALSE(client.start(SdoRequest::upload(5, 0x6076, 0, 4), t0, "rated torque"));
  EXPECT_FALSE(client.start(SdoRequest::upload(6, 0x1000, 0, 4), t0));  // another node: allowed
  auto again = client.start(SdoRequest::upload(5, 0x1000, 0, 4), t0);
  ASSERT_TRUE(again);
  EXPECT_NE(again->find("still pending"), std::string::npos) << *again;

  int done = 0;
  uint32_t rated = 0, type = 0;
  ASSERT_TRUE(test::wait_until([&] {
    ReceivedFrame rf;
    while (port.receive(rf).has_frame()) {
      if (auto c = client.on_frame(rf.frame)) {
        EXPECT_TRUE(c->ok()) << c->error;
        (c->request.node == 5 ? rated : type) = c->result.value;
        ++done;
      }
    }
    return done == 2;
  }));
  EXPECT_EQ(rated, 640u);
  EXPECT_EQ(type, 0x00020192u);
  EXPECT_FALSE(client.pending(5));
}

}  // namespace
}  // namespace torquelab::can::master
