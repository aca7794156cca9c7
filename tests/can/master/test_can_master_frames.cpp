// CanMaster on an in-process port and virtual time, with the fake node wired frame by frame:
// deterministic heartbeat timing and the full-TX-queue path (reference/can.md §6, §11).
#include <gtest/gtest.h>

#include <deque>

#include "can/master/fake_cst_node.h"
#include "hal/can/master/can_master.h"

namespace torquelab::can::master {
namespace {

using test::FakeCstNode;

// A CanPort whose other end is the test: sent frames are collected, received ones queued.
class WirePort final : public CanPort {
 public:
  const std::string& name() const override { return name_; }
  SendStatus send(const can_frame& f) override {
    if (full) return {SendResult::tx_queue_full, 0, "send"};
    tx.push_back(f);
    return {};
  }
  ReceiveStatus receive(ReceivedFrame& out) override {
    if (rx.empty()) return {ReceiveResult::empty, 0, ""};
    out.frame = rx.front();
    rx.pop_front();
    return {ReceiveResult::frame, 0, ""};
  }
  int fd() const override { return -1; }
  void set_filters(const std::vector<can_filter>&, FilterMode) override {}
  void set_error_mask(can_err_mask_t) override {}
  void set_recv_own(bool) override {}

  std::string name_ = "wire";
  std::vector<can_frame> tx;
  std::deque<can_frame> rx;
  bool full = false;
};

constexpr int64_t kMs = 1'000'000;

struct Bench {
  WirePort* port;
  FakeCstNode node{5};
  std::unique_ptr<CanMaster> master;
  int64_t now = 0;
  bool heartbeats = true;

  Bench() {
    CanMasterConfig c;
    c.buses.push_back({"wire", 1'000'000});
    CanMasterConfig::DriveEntry e;
    e.drive.name = "j1";
    e.drive.node = 5;
    e.drive.inc_per_rev = 65536;
    e.drive.gear_ratio = 100;
    e.drive.rated_torque_mNm = 640;
    c.drives.push_back(e);
    auto p = std::make_unique<WirePort>();
    port = p.get();
    std::vector<std::unique_ptr<CanPort>> ports;
    ports.push_back(std::move(p));
    master = std::make_unique<CanMaster>(c, std::move(ports));
  }
  // Delivers what the master sent to the node, the node's replies (and its heartbeat on
  // virtual time) back to the master.
  void pump() {
    std::vector<can_frame> sent;
    sent.swap(port->tx);
    for (const can_frame& f : sent)
      for (const can_frame& r : node.on_frame(f)) port->rx.push_back(r);
    if (heartbeats)
      if (auto hb = node.heartbeat(now * 1e-9)) port->rx.push_back(*hb);
  }
  void bring_up() {
    master->start_bringup(now);
    for (int i = 0; i < 1000; ++i) {
      pump();
      const auto s = master->step_bringup(now);
      ASSERT_NE(s, CanMaster::BringupStatus::Failed) << master->bringup_error();
      if (s == CanMaster::BringupStatus::Done) return;
      now += kMs;
    }
    FAIL() << "bring-up did not finish";
  }
  void cycle() {
    master->read(now);
    master->write(now);
    pump();
    now += kMs;
  }
};

TEST(CanMasterFrames, HeartbeatTimeoutOnVirtualTime) {
  Bench b;
  b.bring_up();
  for (int i = 0; i < 500; ++i) b.cycle();
  ASSERT_EQ(b.master->drive(0).state(), hal::DriveState::Enabled) << b.master->drive(0).fault_message();
  b.heartbeats = false;
  const int64_t silent_from = b.now;
  while (b.master->drive(0).state() != hal::DriveState::Fault && b.now - silent_from < 1000 * kMs) b.cycle();
  // The last heartbeat came ≤ 100 ms before silence; the fault comes once 250 ms have passed
  // since it, at the first read() after.
  EXPECT_GT(b.now - silent_from, 150 * kMs);
  EXPECT_LE(b.now - silent_from, 252 * kMs);
  EXPECT_EQ(b.master->drive(0).fault_code(), 0x8130);
  EXPECT_NE(b.master->drive(0).fault_message().find("silent for 251 ms (consumer timeout 250 ms)"), std::string::npos)
      << b.master->drive(0).fault_message();
}

TEST(CanMasterFrames, FullTxQueueDropsFramesCountsThemAndTheWatchdogFires) {
  Bench b;
  b.bring_up();
  for (int i = 0; i < 10; ++i) b.cycle();
  EXPECT_EQ(b.master->stats().tx_dropped[0], 0u);
  b.port->full = true;
  for (int i = 0; i < 4; ++i) b.cycle();
  EXPECT_GE(b.master->stats().tx_dropped[0], 8u);  // RPDO1 + SYNC each cycle, never queued
  EXPECT_EQ(b.master->drive(0).state(), hal::DriveState::Fault);  // no SYNC → no TPDO1 > 2 cycles
  EXPECT_NE(b.master->drive(0).fault_message().find("no TPDO1 for 3 cycles"), std::string::npos)
      << b.master->drive(0).fault_message();
}

}  // namespace
}  // namespace torquelab::can::master
