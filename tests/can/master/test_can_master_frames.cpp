// CanMaster on an in-process port and virtual time, with the fake node wired frame by frame:
// deterministic heartbeat timing, the full-TX-queue path (docs/canopen.md §6, §11), and the
// tie of each TPDO1 to the SYNC it answers (the port echoes the master's own frames, in bus
// order, as the hub and SocketCAN with CAN_RAW_RECV_OWN_MSGS do).
#include <gtest/gtest.h>

#include <deque>

#include "can/canopen/frame_text.h"
#include "can/master/fake_cst_node.h"
#include "hal/can/master/can_master.h"

namespace torquelab::can::master {
namespace {

using canopen::test::parse_frame;
using test::FakeCstNode;

// A CanPort whose other end is the test: sent frames are collected, received ones queued.
// It can behave as the kernel's CAN layer does on faults (net/can af_can.c, raw.c and the CAN
// device layer, drivers/net/can/dev), for the master's fault tests:
//   carrier_off   bus-off until restart: write() still succeeds (returns 16) but the frame
//                 never reaches the bus — no echo, nobody receives it;
//   lose_sync_echoes  the echo of a frame in flight is lost (can_restart() flushes the echo skb
//                 of the frame in flight on a bus-off restart): that many next SYNC echoes vanish;
//   enetdown_once the first write after the interface came up fails once with ENETDOWN (bind
//                 on a down interface succeeds; the error is consumed by that write);
//   error frames  controller problems arrive as CAN_ERR_FLAG frames (push_error()).
class WirePort final : public CanPort {
 public:
  const std::string& name() const override { return name_; }
  SendStatus send(const can_frame& f) override {
    if (full) return {SendResult::tx_queue_full, 0, "send"};
    if (enetdown_once) {
      enetdown_once = false;
      return {SendResult::error, ENETDOWN, "write"};
    }
    if (carrier_off) return {};  // "sent": the controller is off the bus
    tx.push_back(f);
    if (lose_sync_echoes > 0 && (f.can_id & CAN_SFF_MASK) == 0x080) {
      --lose_sync_echoes;
      return {};
    }
    if (echo && recv_own) own.push_back(rx.size());  // the echo goes where the frame stands
    if (echo && recv_own) rx.push_back(f);
    return {};
  }
  void push_error(canid_t cls, uint8_t d1 = 0) {
    can_frame e{};
    e.can_id = CAN_ERR_FLAG | cls;
    e.len = CAN_ERR_DLC;
    e.data[1] = d1;
    rx.push_back(e);
  }
  bool carrier_off = false;
  int lose_sync_echoes = 0;
  bool enetdown_once = false;
  ReceiveStatus receive(ReceivedFrame& out) override {
    if (rx.empty()) return {ReceiveResult::empty, 0, ""};
    out.frame = rx.front();
    out.own = !own.empty() && own.front() == 0;
    if (out.own) own.pop_front();
    for (auto& o : own) --o;
    rx.pop_front();
    return {ReceiveResult::frame, 0, ""};
  }
  int fd() const override { return -1; }
  void set_filters(const std::vector<can_filter>&, FilterMode) override {}
  void set_error_mask(can_err_mask_t) override {}
  void set_recv_own(bool on) override { recv_own = on; }

  std::string name_ = "wire";
  std::vector<can_frame> tx;
  std::deque<can_frame> rx;
  std::deque<size_t> own;  // positions in rx of the echoes
  bool full = false;
  bool echo = false;  // deliver own frames back (the master turns recv-own on)
  bool recv_own = false;
};

constexpr int64_t kMs = 1'000'000;

struct Bench {
  WirePort* port;
  FakeCstNode node{5};
  std::unique_ptr<CanMaster> master;
  int64_t now = 0;
  bool heartbeats = true;

  explicit Bench(bool echo = false, bool emulated = false) {
    CanMasterConfig c;
    c.buses.push_back({"wire", 1'000'000});
    c.emulated = emulated;
    c.date_sync_at_send = false;  // virtual time only: a loaded host's µs in write() are not the bench's
    CanMasterConfig::DriveEntry e;
    e.drive.name = "j1";
    e.drive.node = 5;
    e.drive.inc_per_rev = 65536;
    e.drive.gear_ratio = 100;
    e.drive.rated_torque_mNm = 640;
    c.drives.push_back(e);
    auto p = std::make_unique<WirePort>();
    p->echo = echo;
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
    for (const can_frame& r : held) port->rx.push_back(r);  // a late answer, behind the new echoes
    held.clear();
    for (const can_frame& f : sent)
      for (const can_frame& r : node.on_frame(f)) {
        if (hold)
          held.push_back(r);
        else
          port->rx.push_back(r);
      }
    hold = false;
    if (heartbeats)
      if (auto hb = node.heartbeat(now * 1e-9)) port->rx.push_back(*hb);
  }
  std::vector<can_frame> held;
  bool hold = false;
  bool fresh_at_read = false;  // the next pump's answers arrive one cycle late
  void bring_up() {
    master->start_bringup(now);
    for (int i = 0; i < 1000; ++i) {
      pump();
      const auto s = master->step_bringup(now);
      ASSERT_NE(s, CanMaster::BringupStatus::Failed) << master->bringup_error();
      if (s == CanMaster::BringupStatus::Done) {
        pump();  // the answers to the bring-up's last SYNC, as a bus delivers them
        // Bring-up ends in Switched on; enable as the HAL's ENABLE does (one 0x000F frame).
        master->drive(0).enable();
        for (int k = 0; k < 5 && master->drive(0).state() != hal::DriveState::Enabled; ++k) cycle();
        ASSERT_EQ(master->drive(0).state(), hal::DriveState::Enabled);
        return;
      }
      now += kMs;
    }
    FAIL() << "bring-up did not finish";
  }
  void cycle() {
    master->read(now);
    fresh_at_read = master->fresh(0);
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
  // The fake node's last heartbeat came ≤ 100 ms before silence; the fault comes once the
  // consumer's 60 ms have passed since it, at the first read() after.
  EXPECT_LE(b.now - silent_from, 62 * kMs);
  EXPECT_EQ(b.master->drive(0).fault_code(), 0x8130);
  EXPECT_NE(b.master->drive(0).fault_message().find("silent for 61 ms (consumer timeout 60 ms)"), std::string::npos)
      << b.master->drive(0).fault_message();
}

TEST(CanMasterFrames, FullTxQueueDropsFramesCountsThemAndTheSilenceFaultFires) {
  Bench b;
  b.bring_up();
  for (int i = 0; i < 10; ++i) b.cycle();
  EXPECT_EQ(b.master->stats().tx_dropped[0], 0u);
  b.port->full = true;
  for (int i = 0; i < 10; ++i) b.cycle();           // 10 ms without SYNC going out: not yet a fault
  EXPECT_GE(b.master->stats().tx_dropped[0], 20u);  // RPDO1 + SYNC each cycle, never queued
  EXPECT_EQ(b.master->drive(0).state(), hal::DriveState::Enabled);
  b.cycle();
  b.cycle();
  EXPECT_EQ(b.master->drive(0).state(), hal::DriveState::Fault);  // owed a TPDO1 for > 10 ms
  EXPECT_NE(b.master->drive(0).fault_message().find("no TPDO1 for 11.0 ms (limit 10.0 ms"), std::string::npos)
      << b.master->drive(0).fault_message();
  EXPECT_EQ(b.master->drive(0).fault_message().find("the PC is loaded"), std::string::npos) << "a real bus";
}

// On the emulated arm's hub buses a silent drive is this PC's doing (the emulator is one of its
// processes): the fault says so, and where to measure it.
TEST(CanMasterFrames, OnTheEmulatedArmTheSilenceFaultNamesTheLoadedPc) {
  Bench b(false, true);
  b.bring_up();
  for (int i = 0; i < 10; ++i) b.cycle();
  b.port->full = true;
  for (int i = 0; i < 12; ++i) b.cycle();
  ASSERT_EQ(b.master->drive(0).state(), hal::DriveState::Fault);
  const std::string m = b.master->drive(0).fault_message();
  EXPECT_NE(m.find("no TPDO1 for 11.0 ms (limit 10.0 ms"), std::string::npos) << m;
  EXPECT_NE(m.find("); the emulated arm missed its deadline: the PC is loaded (torquelab doctor --can measures the "
                   "margin), not a drive"),
            std::string::npos)
      << m;
}

// A drive that answers SYNC k only after the master's SYNC k+1 went out (its TPDO1 follows the
// echo of SYNC k+1 on the bus): the answer is counted late, the cycle that missed it counts a
// stale streak, nothing faults, and the velocity is the twin's (an unhindered bench with the
// same node): never half of it, which a nominal "cycles since the last TPDO" would give.
TEST(CanMasterFrames, LateAnswerIsCountedNotAFaultAndTheVelocityStaysRight) {
  Bench late(/*echo=*/true), twin(/*echo=*/true);
  for (Bench* b : {&late, &twin}) {
    b->bring_up();
    b->master->drive(0).write_torque(2.0);  // 2 N·m: the fake joint accelerates
    for (int i = 0; i < 20; ++i) {
      b->master->drive(0).write_torque(2.0);
      b->cycle();
    }
  }
  ASSERT_GT(twin.master->drive(0).read().velocity, 0.01);
  for (int i = 0; i < 40; ++i) {
    if (i == 10 || i == 25) late.hold = true;
    const double v_before = late.master->drive(0).read().velocity;
    for (Bench* b : {&late, &twin}) {
      b->master->drive(0).write_torque(2.0);
      b->cycle();
    }
    const double v = late.master->drive(0).read().velocity, v_twin = twin.master->drive(0).read().velocity;
    if (late.fresh_at_read) {
      EXPECT_NEAR(v, v_twin, 1e-9 * std::abs(v_twin)) << "cycle " << i << ": the twin's, not half of it";
      EXPECT_NEAR(late.master->drive(0).read().position, twin.master->drive(0).read().position, 1e-12) << i;
    } else {
      EXPECT_EQ(v, v_before) << "cycle " << i << ": a stale cycle keeps the last sample";
    }
  }
  const DriveLink& l = late.master->stats().links[0];
  EXPECT_EQ(l.late, 2u);
  EXPECT_EQ(l.missing, 0u);
  EXPECT_EQ(l.longest_streak, 1);
  EXPECT_EQ(late.master->drive(0).state(), hal::DriveState::Enabled) << late.master->drive(0).fault_message();
  EXPECT_EQ(twin.master->stats().links[0].late, 0u);
  EXPECT_EQ(twin.master->stats().links[0].longest_streak, 0);
}

// TPDO silence: 9 cycles owed is counted, the 11th ms faults naming node, joint and bus.
TEST(CanMasterFrames, TpdoSilenceFaultsAfterTheTimeoutNotBefore) {
  Bench b(/*echo=*/true);
  b.bring_up();
  for (int i = 0; i < 10; ++i) b.cycle();
  b.node.set_tpdo(false);
  for (int i = 0; i < 10; ++i) b.cycle();
  EXPECT_EQ(b.master->drive(0).state(), hal::DriveState::Enabled);
  EXPECT_EQ(b.master->stats().links[0].streak, 9);
  b.cycle();
  b.cycle();
  EXPECT_EQ(b.master->drive(0).state(), hal::DriveState::Fault);
  EXPECT_EQ(b.master->drive(0).fault_code(), 0x8100);
  EXPECT_NE(b.master->drive(0).fault_message().find("node 5 (j1) on bus wire: no TPDO1 for 11.0 ms"), std::string::npos)
      << b.master->drive(0).fault_message();
  // RESET: the latch clears; the drive answers again and stays up.
  b.node.set_tpdo(true);
  b.master->reset(b.now);
  for (int i = 0; i < 5; ++i) b.cycle();
  EXPECT_NE(b.master->drive(0).state(), hal::DriveState::Fault) << b.master->drive(0).fault_message();
  EXPECT_TRUE(b.fresh_at_read);
}

// EMCY 0x8250 (RPDO timeout) and 0x8210 (RPDO not processed, length): the drive no longer
// takes 0x6071 and keeps applying the last target torque (CiA 301 §7.2.7.1 codes; docs/canopen.md §9
// step 8), so the master latches a fault naming node and code; 0x8220 (RPDO longer than its
// mapping, leading bytes used) stays a counted warning.
TEST(CanMasterFrames, Emcy8250And8210LatchAFaultWhile8220IsAWarning) {
  for (const char* frame : {"085#5082110000000000", "085#1082110000000000"}) {
    Bench b;
    b.bring_up();
    b.cycle();
    b.port->rx.push_back(parse_frame(frame));
    b.cycle();
    EXPECT_EQ(b.master->drive(0).state(), hal::DriveState::Fault) << frame;
    EXPECT_NE(b.master->drive(0).fault_message().find("node 5: EMCY 0x82"), std::string::npos)
        << b.master->drive(0).fault_message();
  }
  Bench b;
  b.bring_up();
  b.cycle();
  b.port->rx.push_back(parse_frame("085#2082110000000000"));
  b.cycle();
  EXPECT_EQ(b.master->drive(0).state(), hal::DriveState::Enabled);
  EXPECT_EQ(b.master->stats().emcy_warnings, 1u);
}

// A lost SYNC echo (issue 25 item 9): with the echo count one behind, every answer was taken
// for the SYNC before and the link never recovered (1000 cycles: 167 on time, 832 late). The
// master resynchronises once the drive keeps answering while the echoes lag.
TEST(CanMasterFrames, ALostSyncEchoIsResynchronised) {
  Bench b(/*echo=*/true);
  b.bring_up();
  for (int i = 0; i < 20; ++i) b.cycle();
  const auto& link = b.master->stats().links[0];
  b.port->lose_sync_echoes = 1;
  b.cycle();
  const uint64_t on0 = link.on_time;
  for (int i = 0; i < 100; ++i) b.cycle();
  const uint64_t on100 = link.on_time;
  for (int i = 0; i < 100; ++i) b.cycle();
  EXPECT_GE(link.on_time - on100, 99u) << "on time in cycles 100..200 after the lost echo";
  std::printf("lost echo: on time %llu of the first 100 cycles, %llu of the next 100\n",
              static_cast<unsigned long long>(on100 - on0), static_cast<unsigned long long>(link.on_time - on100));
  EXPECT_EQ(b.master->drive(0).state(), hal::DriveState::Enabled) << b.master->drive(0).fault_message();
}

// Bus-off and restart as the kernel does them: BUSOFF error frame, the carrier off (writes
// "succeed", nothing goes out), CAN_ERR_RESTARTED, and the echo of the frame in flight lost at
// the restart. The master faults the bus's drives (a bus error), resynchronises on RESTARTED,
// and within 100 cycles after the restart the on-time share is above 99 %.
TEST(CanMasterFrames, AfterBusOffAndRestartTheOnTimeShareIsBackAbove99PercentWithin100Cycles) {
  Bench b(/*echo=*/true);
  b.bring_up();
  for (int i = 0; i < 20; ++i) b.cycle();
  b.port->push_error(CAN_ERR_BUSOFF);
  b.port->carrier_off = true;
  for (int i = 0; i < 10; ++i) b.cycle();
  EXPECT_EQ(b.master->drive(0).state(), hal::DriveState::Fault);
  b.port->carrier_off = false;
  b.port->lose_sync_echoes = 1;  // can_restart() flushed the echo in flight
  b.port->push_error(CAN_ERR_RESTARTED);
  b.master->reset(b.now);  // the HAL's RESET after the restart
  const auto& link = b.master->stats().links[0];
  for (int i = 0; i < 100; ++i) b.cycle();
  const uint64_t on100 = link.on_time;
  for (int i = 0; i < 100; ++i) b.cycle();
  const uint64_t share = link.on_time - on100;
  std::printf("bus-off + restart: on time %llu of 100 cycles (cycles 100..200 after the restart)\n",
              static_cast<unsigned long long>(share));
  EXPECT_GE(share, 99u);
}

// Controller problems (CAN_ERR_CRTL, data[1], linux/can/error.h): an RX or TX overflow lost
// frames — a fault of the bus's drives; warning / error-passive states are counted and kept as
// the last warning (the bus still carries frames).
TEST(CanMasterFrames, ControllerOverflowFaultsTheBusWhileErrorPassiveIsCounted) {
  {
    Bench b;
    b.bring_up();
    b.cycle();
    b.port->push_error(CAN_ERR_CRTL, CAN_ERR_CRTL_RX_PASSIVE);
    b.cycle();
    EXPECT_EQ(b.master->drive(0).state(), hal::DriveState::Enabled);
    EXPECT_EQ(b.master->stats().controller_warnings[0], 1u);
    EXPECT_NE(b.master->stats().last_warning.find("error passive"), std::string::npos)
        << b.master->stats().last_warning;
  }
  for (uint8_t overflow : {uint8_t{CAN_ERR_CRTL_RX_OVERFLOW}, uint8_t{CAN_ERR_CRTL_TX_OVERFLOW}}) {
    Bench b;
    b.bring_up();
    b.cycle();
    b.port->push_error(CAN_ERR_CRTL, overflow);
    b.cycle();
    EXPECT_EQ(b.master->drive(0).state(), hal::DriveState::Fault);
    EXPECT_NE(b.master->drive(0).fault_message().find("overflow"), std::string::npos)
        << b.master->drive(0).fault_message();
  }
}

// A write that fails with ENETDOWN (the first write on an interface that was down) is counted
// and named, not silent: the master keeps the error text for the operator.
TEST(CanMasterFrames, ASendErrorIsCountedAndNamed) {
  Bench b;
  b.bring_up();
  b.cycle();
  b.port->enetdown_once = true;
  b.cycle();
  EXPECT_EQ(b.master->stats().tx_dropped[0], 1u);
  EXPECT_NE(b.master->stats().last_send_error[0].find("Network is down"), std::string::npos)
      << b.master->stats().last_send_error[0];
}

}  // namespace
}  // namespace torquelab::can::master
