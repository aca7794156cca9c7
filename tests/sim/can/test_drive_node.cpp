// The drive node's NMT slave, heartbeat, PDOs and CST motion (docs/canopen.md §2, §4–§9),
// checked against the reference's frames and against the closed-form motion of a 1-DOF joint.
#include <cmath>
#include <numbers>

#include "sim/can/emulator_test_support.h"
#include "hal/can/canopen/cst_units.h"
#include "hal/can/canopen/emcy.h"
#include "hal/can/canopen/pdo.h"
#include "support/alloc_guard.h"

namespace torquelab::can::emulator::test {
namespace {

constexpr int64_t kMs = 1'000'000;

TEST(DriveNmt, BootUpOnPowerOnAndOnEveryReset) {
  Bench b(node_config(3));
  EXPECT_EQ(b.boot, std::vector<std::string>{"703#00"});
  EXPECT_EQ(b.node.nmt_state(), canopen::NmtState::PreOperational);
  EXPECT_EQ(b.send("000#0103"), std::vector<std::string>{});
  EXPECT_EQ(b.node.nmt_state(), canopen::NmtState::Operational);
  EXPECT_EQ(b.send("000#8203"), std::vector<std::string>{"703#00"});
  EXPECT_EQ(b.node.nmt_state(), canopen::NmtState::PreOperational);
  EXPECT_EQ(b.send("000#8100"), std::vector<std::string>{"703#00"});  // node 0 = all
  EXPECT_TRUE(b.send("000#8204").empty());                            // another node
  EXPECT_TRUE(b.send("000#8203FF").empty());                          // DLC ≠ 2
}

TEST(DriveNmt, ResetCommunicationRestoresCommunicationObjectsOnly) {
  Bench b(node_config(5));
  EXPECT_EQ(b.sdo("605#2B17100064000000"), "585#6017100000000000");
  EXPECT_EQ(b.sdo("605#2F6060000A000000"), "585#6060600000000000");
  b.send("000#8205");
  EXPECT_EQ(b.node.od().get(0x1017, 0), 0);
  EXPECT_EQ(b.node.od().get(0x6060, 0), 10);
  b.send("000#8105");
  EXPECT_EQ(b.node.od().get(0x6060, 0), 0);
}

TEST(DriveHeartbeat, ProducerSendsStateAtItsPeriod) {
  Bench b(node_config(5));
  b.node.on_time(0);
  EXPECT_EQ(b.sdo("605#2B17100064000000"), "585#6017100000000000");  // 100 ms
  b.node.on_time(99 * kMs);
  EXPECT_TRUE(b.sink.take().empty());
  b.node.on_time(100 * kMs);
  EXPECT_EQ(texts(b.sink.take()), std::vector<std::string>{"705#7F"});
  b.node.on_time(150 * kMs);
  EXPECT_TRUE(b.sink.take().empty());
  b.send("000#0105");
  b.node.on_time(200 * kMs);
  EXPECT_EQ(texts(b.sink.take()), std::vector<std::string>{"705#05"});
  b.send("000#0205");
  b.node.on_time(300 * kMs);
  EXPECT_EQ(texts(b.sink.take()), std::vector<std::string>{"705#04"});
  // after a stall of 1 s: one heartbeat, not a burst
  b.node.on_time(1300 * kMs);
  EXPECT_EQ(b.sink.take().size(), 1u);
}

TEST(DriveHeartbeat, ConsumerTimeoutFaultsTheDriveWithEmcy8130) {
  Bench b(node_config(5));
  b.node.on_time(0);
  EXPECT_EQ(b.sdo("605#23161001C8000100"), "585#6016100100000000");  // watch node 1, 200 ms
  b.node.on_time(1000 * kMs);                                        // not armed before the first heartbeat
  EXPECT_TRUE(b.sink.take().empty());
  b.send("701#05");
  b.node.on_time(1150 * kMs);
  b.send("701#05");
  b.node.on_time(1350 * kMs);
  EXPECT_TRUE(b.sink.take().empty());
  b.node.on_time(1351 * kMs);
  const auto frames = b.sink.take();
  ASSERT_EQ(frames.size(), 1u);
  const auto e = canopen::decode_emcy(frames[0]);
  ASSERT_TRUE(e.ok()) << e.error();
  EXPECT_EQ(e->error_code, 0x8130);
  EXPECT_EQ(e->error_register & canopen::error_register::kCommunication, canopen::error_register::kCommunication);
  b.sync();
  EXPECT_EQ(b.node.statusword() & 0x4F, 0x08);  // Fault (0x6007 = 1 by default)
}

/// A node 5 configured by the §4.1 remap sequence and started, with CST selected: the bench
/// plays the master's part of §9.
struct CstBench : Bench {
  CstBench() : Bench(node_config(5), kInertia, 0.0) {
    for (const char* s :
         {"605#2F6060000A000000", "605#2300180185010080", "605#2F001A0000000000", "605#23001A0110004160",
          "605#23001A0220006460", "605#23001A0310007760", "605#2F001A0003000000", "605#2F00180201000000",
          "605#2300180185010000", "605#2300140105020080", "605#2F00160000000000", "605#2300160110004060",
          "605#2300160210007160", "605#2F00160002000000", "605#2F00140201000000", "605#2300140105020000"})
      EXPECT_EQ(sdo(s).substr(0, 6), "585#60") << s;
    send("000#0105");
  }
  void rpdo(uint16_t cw, int16_t torque_permille) {
    can_frame f{};
    f.can_id = 0x205;
    const int64_t v[] = {cw, torque_permille};
    ASSERT_EQ(canopen::pack_pdo(rx, v, f), canopen::PdoStatus::Ok);
    node.on_frame(f);
  }
  struct Tpdo {
    uint16_t sw = 0;
    int32_t pos = 0;
    int16_t torque = 0;
  };
  /// One SYNC; the TPDO1 it produced.
  Tpdo cycle() {
    const auto frames = sync();
    EXPECT_EQ(frames.size(), 1u);
    Tpdo t;
    if (frames.empty()) return t;
    EXPECT_EQ(frames[0].can_id, 0x185u);
    int64_t v[3] = {};
    EXPECT_EQ(canopen::unpack_pdo(tx, frames[0], v), canopen::PdoStatus::Ok);
    t.sw = static_cast<uint16_t>(v[0]);
    t.pos = static_cast<int32_t>(v[1]);
    t.torque = static_cast<int16_t>(v[2]);
    return t;
  }
  /// §9 step 6: one controlword per cycle, each waiting for its statusword.
  void enable() {
    const struct {
      uint16_t cw;
      uint16_t mask, value;
    } steps[] = {{0x06, 0x6F, 0x21}, {0x07, 0x6F, 0x23}, {0x0F, 0x6F, 0x27}};
    for (const auto& s : steps) {
      rpdo(s.cw, 0);
      const Tpdo t = cycle();
      ASSERT_EQ(t.sw & s.mask, s.value) << "after controlword " << s.cw;
    }
  }

  static constexpr double kInertia = 0.001;  // kg·m²
  canopen::PdoLayout rx{{canopen::map402::kControlword, canopen::Signedness::Unsigned},
                        {canopen::map402::kTargetTorque, canopen::Signedness::Signed}};
  canopen::PdoLayout tx{{canopen::map402::kStatusword, canopen::Signedness::Unsigned},
                        {canopen::map402::kPositionActual, canopen::Signedness::Signed},
                        {canopen::map402::kTorqueActual, canopen::Signedness::Signed}};
};

TEST(DriveCst, PdosFlowOnlyWhenOperational) {
  Bench b(node_config(5));
  EXPECT_TRUE(b.sync().empty());  // pre-operational
  b.send("000#0105");
  EXPECT_EQ(texts(b.sync()), std::vector<std::string>{"185#5002"});  // default TPDO1 = statusword
  EXPECT_TRUE(b.sync().empty());                                     // type 255: only on change
  b.send("205#0600");  // default RPDO1 = controlword, type 255: applied on reception
  EXPECT_EQ(texts(b.sync()), std::vector<std::string>{"185#3102"});
}

TEST(DriveCst, TorqueStepGivesClosedFormMotionWithOneCycleDelay) {
  CstBench b;
  b.enable();
  const CstBench::Tpdo enabled = b.cycle();
  EXPECT_EQ(enabled.sw, 0x1237);  // operation enabled, CST target followed (bit 12)

  const int16_t target = 500;  // ‰ of 640 mNm → 0.32 N·m
  const double tau = 0.5 * 0.640, a = tau / CstBench::kInertia, T = 1e-3;
  const double inc_per_rad = 65536.0 / (2.0 * std::numbers::pi);
  const int32_t p0 = enabled.pos;
  b.rpdo(0x0F, target);  // sent after the TPDOs of SYNC 0
  constexpr int kCycles = 100;
  CstBench::Tpdo t;
  for (int k = 1; k <= kCycles; ++k) {
    t = b.cycle();
    // latched at SYNC 1, acting from then on: q(SYNC k) = ½ a ((k−1) T)²
    const double q = 0.5 * a * std::pow((k - 1) * T, 2);
    ASSERT_NEAR(t.pos - p0, q * inc_per_rad, 1.0) << "SYNC " << k;
    EXPECT_EQ(t.torque, target) << "SYNC " << k;  // torque actual, ‰ of the rated torque
    EXPECT_EQ(t.sw & 0x6F, 0x27);
    b.rpdo(0x0F, target);
  }
  // acceleration from the positions alone: second difference of the last three samples
  const double t_end = (kCycles - 1) * T;
  const double a_measured = 2.0 * (t.pos - p0) / inc_per_rad / (t_end * t_end);
  EXPECT_NEAR(a_measured, a, a * 1e-3);
  // 0x606C (0.001 rpm, 0x60A9 = 0xFDB44700) against a·t
  const auto scale = canopen::velocity_scale_from_si_unit(static_cast<uint32_t>(b.node.od().get(0x60A9, 0)));
  ASSERT_TRUE(scale.has_value());
  EXPECT_NEAR(canopen::velocity_to_rad_s(b.node.od().get(0x606C, 0), *scale, 65536.0, 1.0), a * t_end, 1e-3);
}

// Lockstep: SYNC k latches the RPDO (torque set at once), the answer waits for the owner, who
// advances the joint one period under that torque; the TPDO then shows the state after that
// one step: q(k) = ½ a (k T)² from the SYNC that latched the torque (no extra cycle of delay).
TEST(DriveCst, LockstepAnswersSyncAfterTheOwnersStep) {
  CstBench b;
  b.enable();
  b.node.set_lockstep(true);
  const int16_t target = 500;  // ‰ of 640 mNm
  const double a = 0.5 * 0.640 / CstBench::kInertia, T = 1e-3;
  const double inc_per_rad = 65536.0 / (2.0 * std::numbers::pi);
  const auto p0 = static_cast<int32_t>(b.node.od().get(0x6064, 0));
  for (int k = 1; k <= 50; ++k) {
    b.rpdo(0x0F, target);
    EXPECT_TRUE(b.sync().empty()) << "no answer before the step, SYNC " << k;
    ASSERT_TRUE(b.node.answer_pending());
    EXPECT_DOUBLE_EQ(b.joint.torque(), 0.320) << "the torque is set at the SYNC that latched it";
    b.joint.advance(T);  // the owner's plant step
    b.node.answer_sync();
    const auto frames = b.sink.take();
    ASSERT_EQ(frames.size(), 1u);
    int64_t v[3] = {};
    ASSERT_EQ(canopen::unpack_pdo(b.tx, frames[0], v), canopen::PdoStatus::Ok);
    ASSERT_NEAR(v[1] - p0, 0.5 * a * std::pow(k * T, 2) * inc_per_rad, 1.0) << "SYNC " << k;
    EXPECT_FALSE(b.node.answer_pending());
  }
}

TEST(DriveCst, TorqueIsClampedToMaxTorqueAndScaledByGearRatio) {
  DriveConfig c = node_config(5);
  c.gear_motor_revs = 100;
  Bench b(c, 1.0, 0.0);
  for (const char* s : {"605#2F6060000A000000", "605#2B726000E8030000"})  // CST, 0x6072 = 1000 ‰
    EXPECT_EQ(b.sdo(s).substr(0, 6), "585#60");
  b.send("000#0105");
  for (uint16_t cw : {0x06, 0x07, 0x0F}) {
    b.send("205#" + std::string(cw == 0x06 ? "0600" : cw == 0x07 ? "0700" : "0F00"));
    b.sync();
  }
  EXPECT_EQ(b.sdo("605#2B71600088130000"), "585#6071600000000000");  // 5000 ‰ requested
  b.sync();
  EXPECT_EQ(b.node.od().get(0x6077, 0), 1000);
  EXPECT_NEAR(b.joint.torque(), 0.640 * 100, 1e-9);  // rated torque × N at the joint
}

TEST(DriveCst, QuickStopRemovesTorqueAndEndsPerOption605A) {
  CstBench b;
  b.enable();
  b.rpdo(0x0F, 300);
  b.cycle();
  b.rpdo(0x02, 300);  // quick stop
  CstBench::Tpdo t = b.cycle();
  EXPECT_EQ(t.sw, 0x0217);  // quick stop active
  EXPECT_EQ(t.torque, 0);
  t = b.cycle();
  EXPECT_EQ(t.sw, 0x0250);  // 0x605A = 2: → switch on disabled
  // option 6: stay in quick stop active, Enable operation resumes (transition 16)
  EXPECT_EQ(b.sdo("605#2B5A600006000000"), "585#605A600000000000");
  b.enable();
  b.rpdo(0x02, 0);
  EXPECT_EQ(b.cycle().sw, 0x0217);
  b.rpdo(0x02, 0);
  EXPECT_EQ(b.cycle().sw, 0x0217);
  b.rpdo(0x0F, 0);
  EXPECT_EQ(b.cycle().sw & 0x6F, 0x27);
  // 0x605A is refused outside switch on disabled
  EXPECT_EQ(b.sdo("605#2B5A600002000000"), "585#805A600022000008");
}

TEST(DriveCst, FaultSendsEmcyAndFaultResetClearsIt) {
  CstBench b;
  b.enable();
  b.rpdo(0x0F, 300);
  b.cycle();
  b.node.inject_fault(0x2310);
  EXPECT_EQ(texts(b.sink.take()), std::vector<std::string>{"085#1023030000000000"});
  EXPECT_EQ(b.joint.torque(), 0.0);
  b.rpdo(0x0F, 300);
  CstBench::Tpdo t = b.cycle();
  EXPECT_EQ(t.sw & 0x4F, 0x08);  // Fault
  EXPECT_EQ(t.torque, 0);
  EXPECT_EQ(b.sdo("605#403F600000000000"), "585#4B3F600010230000");
  EXPECT_EQ(b.sdo("605#4001100000000000"), "585#4F01100003000000");
  // fault reset on the rising edge of bit 7: EMCY reset, switch on disabled
  b.rpdo(0x00, 0);
  b.cycle();
  b.rpdo(0x80, 0);
  const auto frames = b.sync();
  const auto all = texts(frames);
  EXPECT_NE(std::find(all.begin(), all.end(), "085#0000000000000000"), all.end());
  EXPECT_EQ(b.node.drive_state(), canopen::DriveState::SwitchOnDisabled);
}

TEST(DriveCst, ShortRpdoIsRejectedWithEmcy8210) {
  CstBench b;
  const auto frames = b.send("205#0F");
  ASSERT_EQ(frames.size(), 1u);
  const auto e = canopen::decode_emcy(parse_frame(frames[0]));
  ASSERT_TRUE(e.ok());
  EXPECT_EQ(e->error_code, 0x8210);
  EXPECT_EQ(b.node.od().get(0x6040, 0), 0);
}

TEST(DriveCst, RpdoDeadlineSendsEmcy8250Once) {
  CstBench b;
  b.node.on_time(0);
  EXPECT_EQ(b.sdo("605#2B00140514000000"), "585#6000140500000000");  // RPDO1 event timer 20 ms
  b.node.on_time(100 * kMs);
  EXPECT_TRUE(b.sink.take().empty());  // not armed before the first RPDO
  b.rpdo(0x06, 0);
  b.node.on_time(120 * kMs);
  EXPECT_TRUE(b.sink.take().empty());
  b.node.on_time(121 * kMs);
  const auto frames = b.sink.take();
  ASSERT_EQ(frames.size(), 1u);
  EXPECT_EQ(frame_text(frames[0]), "085#5082110000000000");
  b.node.on_time(500 * kMs);
  EXPECT_TRUE(b.sink.take().empty());
}

TEST(DriveCst, Tpdo2VelocityAndModeEverySecondSync) {
  CstBench b;
  b.send("000#8005");  // back to pre-operational for the remap
  for (const char* s : {"605#2F011A0000000000", "605#23011A0120006C60", "605#23011A0208006160", "605#2F011A0002000000",
                        "605#2F01180202000000", "605#2301180185020000"})
    EXPECT_EQ(b.sdo(s).substr(0, 6), "585#60") << s;
  b.send("000#0105");
  int tpdo2 = 0;
  for (int k = 0; k < 10; ++k)
    for (const auto& f : b.sync())
      if (f.can_id == 0x285) {
        ++tpdo2;
        EXPECT_EQ(f.len, 5);
        EXPECT_EQ(f.data[4], 10);  // 0x6061 = CST
      }
  EXPECT_EQ(tpdo2, 5);
  EXPECT_TRUE(b.sync().size() >= 1u);
  b.send("000#0205");  // stopped: no PDOs at all
  EXPECT_TRUE(b.sync().empty());
}

TEST(DriveCst, CyclePathDoesNotAllocate) {
  CstBench b;
  b.enable();
  b.sink.frames.clear();
  b.sink.frames.reserve(256);  // the sink's own storage, not the node's
  const can_frame rpdo = parse_frame("205#0F00F401"), sync = parse_frame("080#"),
                  sdo_read = parse_frame("605#4064600000000000"), sdo_write = parse_frame("605#2B71600010000000"),
                  heartbeat = parse_frame("701#05");
  torquelab::testing::AllocationGuard guard;
  for (int k = 0; k < 50; ++k) {
    b.node.on_frame(rpdo);
    b.node.on_frame(sync);
    b.node.on_frame(heartbeat);
    b.node.on_time(k * kMs);
  }
  b.node.on_frame(sdo_read);
  b.node.on_frame(sdo_write);
  b.node.inject_fault(0x4210);
  b.node.on_frame(sync);
  EXPECT_EQ(guard.count(), 0u);
  EXPECT_GE(b.sink.frames.size(), 50u);
}

// Loss of the master's heartbeat with 0x6007 = 3 (what the CAN master writes): EMCY 0x8130,
// then the drive's own quick stop — torque off at once, Quick stop active, not Fault — within
// the consumer time (0x1016:1 = 30 ms) of the last heartbeat: a dead master's last torque acts
// 30 ms at most.
TEST(DriveHeartbeat, MasterLostWithOption3QuickStopsAndRemovesTheTorque) {
  CstBench b;
  b.node.on_time(0);
  EXPECT_EQ(b.sdo("605#231610011E000100"), "585#6016100100000000");  // watch node 1, 30 ms
  EXPECT_EQ(b.sdo("605#2B07600003000000"), "585#6007600000000000");  // 0x6007 = 3 quick stop
  b.enable();
  b.rpdo(0x0F, 500);
  b.cycle();
  b.send("701#05");  // the master's last heartbeat, t = 0
  b.cycle();
  EXPECT_DOUBLE_EQ(b.joint.torque(), 0.320);
  b.node.on_time(30 * kMs);
  EXPECT_TRUE(b.sink.take().empty());
  b.node.on_time(31 * kMs);
  const auto frames = b.sink.take();
  ASSERT_EQ(frames.size(), 1u);
  const auto e = canopen::decode_emcy(frames[0]);
  ASSERT_TRUE(e.ok()) << e.error();
  EXPECT_EQ(e->error_code, 0x8130);
  EXPECT_EQ(b.joint.torque(), 0.0) << "quick stop removes the torque at once";
  EXPECT_EQ(b.node.statusword(), 0x0217) << "Quick stop active, not Fault";
  EXPECT_EQ(b.node.drive_state(), canopen::DriveState::QuickStopActive);
}

// 0x6007 = 2: disable voltage, straight to Switch on disabled.
TEST(DriveHeartbeat, MasterLostWithOption2DisablesVoltage) {
  CstBench b;
  b.node.on_time(0);
  EXPECT_EQ(b.sdo("605#231610011E000100"), "585#6016100100000000");
  EXPECT_EQ(b.sdo("605#2B07600002000000"), "585#6007600000000000");
  b.enable();
  b.send("701#05");
  b.node.on_time(31 * kMs);
  EXPECT_EQ(b.node.drive_state(), canopen::DriveState::SwitchOnDisabled);
  EXPECT_EQ(b.joint.torque(), 0.0);
}

// SYNC consumer: 0x1006 = 1000 µs; no SYNC for 1.5 ms → EMCY 0x8100 once (the drive runs on:
// still Operation enabled, the last target kept), re-armed by the next SYNC.
TEST(DriveSync, SyncTimeoutSendsEmcy8100OnceAndKeepsTheTarget) {
  CstBench b;
  b.node.on_time(0);
  EXPECT_EQ(b.sdo("605#23061000E8030000"), "585#6006100000000000");  // 1000 µs
  b.enable();
  b.rpdo(0x0F, 250);
  b.cycle();  // SYNC at t = 0
  b.node.on_time(1'500'000);
  EXPECT_TRUE(b.sink.take().empty());
  b.node.on_time(1'501'000);
  auto frames = b.sink.take();
  ASSERT_EQ(frames.size(), 1u);
  EXPECT_EQ(frame_text(frames[0]), "085#0081110000000000");  // 0x8100, generic | communication
  b.node.on_time(50 * kMs);
  EXPECT_TRUE(b.sink.take().empty()) << "once";
  EXPECT_EQ(b.node.drive_state(), canopen::DriveState::OperationEnabled);
  EXPECT_DOUBLE_EQ(b.joint.torque(), 0.160) << "the last target stays";
  b.cycle();  // a SYNC re-arms it
  b.node.on_time(52 * kMs);
  frames = b.sink.take();
  ASSERT_EQ(frames.size(), 1u);
  EXPECT_EQ(frame_text(frames[0]), "085#0081110000000000");
}

// A missed RPDO keeps the last target: SYNCs with no RPDO between them apply the same torque.
TEST(DriveCst, MissedRpdoKeepsTheLastTarget) {
  CstBench b;
  b.enable();
  b.rpdo(0x0F, 400);
  for (int k = 0; k < 5; ++k) {
    const CstBench::Tpdo t = b.cycle();
    EXPECT_EQ(t.torque, 400) << k;
  }
}

// Sync window 0x1007 = 500 µs: an RPDO 400 µs after the SYNC is latched at the next SYNC; one
// 600 µs after is discarded (CiA 301 §7.5.2.9), the last target stays, and it is counted.
TEST(DriveSync, RpdoAfterTheSyncWindowIsDiscarded) {
  CstBench b;
  b.node.on_time(0);
  EXPECT_EQ(b.sdo("605#23071000F4010000"), "585#6007100000000000");  // 500 µs
  b.enable();
  int64_t t = 10 * kMs;
  b.node.on_time(t);
  b.cycle();  // SYNC at t
  b.node.on_time(t + 400'000);
  b.rpdo(0x0F, 300);
  b.node.on_time(t + kMs);
  EXPECT_EQ(b.cycle().torque, 300);
  b.node.on_time(t + kMs + 600'000);
  b.rpdo(0x0F, 700);
  b.node.on_time(t + 2 * kMs);
  EXPECT_EQ(b.cycle().torque, 300) << "the RPDO outside the window is not applied";
  EXPECT_EQ(b.node.outside_window(), 1u);
}

TEST(JointIntegrator, MatchesClosedFormIndependentOfStep) {
  // I q̈ = τ − b q̇ from rest: q̇(t) = (τ/b)(1 − e^(−bt/I)), q(t) = (τ/b)(t − (I/b)(1 − e^(−bt/I)))
  const double I = 0.02, bd = 0.05, tau = 0.3, t_end = 0.7;
  for (int steps : {1, 7, 700}) {
    Integrator1Dof j(I, bd);
    j.set_torque(tau);
    for (int i = 0; i < steps; ++i) j.advance(t_end / steps);
    const double e = std::exp(-bd * t_end / I);
    EXPECT_NEAR(j.velocity(), tau / bd * (1 - e), 1e-12);
    EXPECT_NEAR(j.position(), tau / bd * (t_end - I / bd * (1 - e)), 1e-12);
  }
  EXPECT_THROW(Integrator1Dof(0.0, 0.0), std::invalid_argument);
  EXPECT_THROW(Integrator1Dof(1.0, -1.0), std::invalid_argument);
}

}  // namespace
}  // namespace torquelab::can::emulator::test
