// The emulator over the real userspace hub (docs/canopen.md §12), with a second HubPort
// acting as the master: bring-up §9 (boot-up, SDO, §4.1 remap, heartbeat, NMT start, CiA 402
// enable), CST motion against the closed form, and the ATI board; then the
// torquelab-drive-emulator program as a process. The master side uses only the host codecs
// of hal/can/canopen, never the emulator's code.
#include <gtest/gtest.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>

#include <atomic>
#include <cmath>
#include <functional>
#include <numbers>
#include <thread>

#include "can/canopen/frame_text.h"
#include "can/port/port_test_support.h"
#include "hal/can/canopen/ati_ft.h"
#include "hal/can/canopen/cia402.h"
#include "hal/can/canopen/cob_id.h"
#include "hal/can/canopen/nmt.h"
#include "hal/can/canopen/pdo.h"
#include "hal/can/canopen/sdo.h"
#include "hal/can/canopen/sync.h"
#include "sim/can/ati_node.h"
#include "sim/can/bus_emulator.h"
#include "sim/can/drive_node.h"
#include "hal/can/port/hub.h"
#include "hal/can/port/hub_port.h"

extern char** environ;

namespace torquelab::can::emulator::test {
namespace {

using namespace std::chrono_literals;
using canopen::test::frame_text;

/// The next frame with 11-bit ID `id` within `timeout`, skipping others.
std::optional<can_frame> wait_for(CanPort& port, uint16_t id, std::chrono::milliseconds timeout = 2000ms) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  for (;;) {
    const auto left =
        std::chrono::duration_cast<std::chrono::milliseconds>(deadline - std::chrono::steady_clock::now());
    if (left.count() <= 0) return std::nullopt;
    ReceivedFrame rx;
    if (!can::test::receive_within(port, rx, left)) return std::nullopt;
    if ((rx.frame.can_id & CAN_SFF_MASK) == id && !(rx.frame.can_id & (CAN_EFF_FLAG | CAN_ERR_FLAG))) return rx.frame;
  }
}

/// One SDO exchange from the master's side, decoded by the host codec.
canopen::SdoResult sdo(CanPort& master, const canopen::SdoRequest& r) {
  EXPECT_TRUE(master.send(canopen::encode(r)).ok());
  const auto reply = wait_for(master, canopen::sdo_response_id(r.node), 1000ms);
  if (!reply) {
    canopen::SdoResult timeout;
    timeout.outcome = canopen::SdoOutcome::TimedOut;
    return timeout;
  }
  return canopen::decode_sdo_response(r, *reply);
}

struct HubRig {
  explicit HubRig(const std::string& tag) : bus(can::test::bus_name(tag)), hub(bus) {
    hub.start();
    master = std::make_unique<HubPort>(bus);
  }
  ~HubRig() {
    stop = true;
    if (thread.joinable()) thread.join();
  }
  /// Emulator with drive nodes `nodes` and the ATI board, on its own port and thread.
  void start_emulator(std::initializer_list<int> nodes) {
    port = std::make_unique<HubPort>(bus);
    emu = std::make_unique<BusEmulator>(*port);
    for (int n : nodes) {
      DriveConfig c;
      c.node = n;
      joints.push_back(std::make_unique<Integrator1Dof>(kInertia, 0.0));
      drives.push_back(std::make_unique<DriveNode>(c, *joints.back(), emu->sink()));
      emu->attach(*drives.back());
    }
    ati = std::make_unique<AtiNode>(AtiConfig{}, emu->sink());
    ati->set_wrench(ati_wrench);  // set before the emulator thread owns the node
    emu->attach(*ati);
    ASSERT_TRUE(can::test::wait_until([&] { return hub.client_count() == 2; }));
    thread = std::thread([this] { run_ok = emu->run(stop); });
  }

  static constexpr double kInertia = 0.002;
  Wrench ati_wrench{};
  std::string bus;
  Hub hub;
  std::unique_ptr<HubPort> master, port;
  std::unique_ptr<BusEmulator> emu;
  std::vector<std::unique_ptr<Integrator1Dof>> joints;
  std::vector<std::unique_ptr<DriveNode>> drives;
  std::unique_ptr<AtiNode> ati;
  std::atomic<bool> stop{false};
  std::atomic<bool> run_ok{true};
  std::thread thread;
};

const canopen::PdoLayout kRx{{canopen::map402::kControlword, canopen::Signedness::Unsigned},
                             {canopen::map402::kTargetTorque, canopen::Signedness::Signed}};
const canopen::PdoLayout kTx{{canopen::map402::kStatusword, canopen::Signedness::Unsigned},
                             {canopen::map402::kPositionActual, canopen::Signedness::Signed},
                             {canopen::map402::kTorqueActual, canopen::Signedness::Signed}};

/// §9 step 2–3 for `node`: identity, CST, heartbeat, remap.
void configure(CanPort& master, int node, uint16_t heartbeat_ms) {
  using canopen::SdoData;
  using canopen::SdoRequest;
  const auto type = sdo(master, SdoRequest::upload(node, 0x1000, 0, 4));
  ASSERT_TRUE(type.ok()) << type.error;
  EXPECT_EQ(type.value & 0xFFFF, 0x0192u);
  const auto modes = sdo(master, SdoRequest::upload(node, 0x6502, 0, 4));
  ASSERT_TRUE(modes.ok()) << modes.error;
  EXPECT_TRUE(modes.value & (1u << 9));
  for (const auto& r :
       {SdoRequest::download(node, 0x6060, 0, SdoData::i8(canopen::kModeCst)),
        SdoRequest::download(node, 0x60C2, 1, SdoData::u8(1)), SdoRequest::download(node, 0x60C2, 2, SdoData::i8(-3)),
        SdoRequest::download(node, 0x1017, 0, SdoData::u16(heartbeat_ms))}) {
    const auto res = sdo(master, r);
    ASSERT_TRUE(res.ok()) << res.error;
  }
  for (auto [pdo, layout] : {std::pair{canopen::PdoId{canopen::PdoKind::Rpdo, 1}, &kRx},
                             std::pair{canopen::PdoId{canopen::PdoKind::Tpdo, 1}, &kTx}}) {
    const auto cob = sdo(master, SdoRequest::upload(node, pdo.communication_index(), 1, 4));
    ASSERT_TRUE(cob.ok()) << cob.error;
    for (const auto& r : canopen::pdo_remap_sequence(node, pdo, *layout, 1, cob.value)) {
      const auto res = sdo(master, r);
      ASSERT_TRUE(res.ok()) << "0x" << std::hex << r.index << ":" << int(r.subindex) << " " << res.error;
    }
  }
}

struct Feedback {
  uint16_t sw = 0;
  int32_t pos = 0;
  int16_t torque = 0;
};

/// One cycle for drive `node`: RPDO, SYNC, then its TPDO1 (decoded by the host codec).
std::optional<Feedback> cycle(CanPort& master, int node, uint16_t cw, int16_t torque) {
  can_frame rpdo{};
  const int64_t v[] = {cw, torque};
  EXPECT_EQ(canopen::pack_pdo(kRx, v, rpdo), canopen::PdoStatus::Ok);
  rpdo.can_id = canopen::rpdo_id(1, node);
  EXPECT_TRUE(master.send(rpdo).ok());
  EXPECT_TRUE(master.send(canopen::sync_frame()).ok());
  const auto f = wait_for(master, canopen::tpdo_id(1, node), 1000ms);
  if (!f) return std::nullopt;
  int64_t out[3] = {};
  EXPECT_EQ(canopen::unpack_pdo(kTx, *f, out), canopen::PdoStatus::Ok);
  return Feedback{static_cast<uint16_t>(out[0]), static_cast<int32_t>(out[1]), static_cast<int16_t>(out[2])};
}

TEST(EmulatorHub, BringUpEnableAndCstOverTheHub) {
  HubRig rig("emu-bringup");
  rig.start_emulator({1, 2});
  CanPort& m = *rig.master;
  // power-on boot-ups, then §9 step 1: reset communication, wait for the boot-up again
  ASSERT_TRUE(wait_for(m, 0x701).has_value());
  ASSERT_TRUE(m.send(canopen::nmt_command(canopen::NmtCommand::ResetCommunication, 1)).ok());
  const auto boot = wait_for(m, 0x701);
  ASSERT_TRUE(boot.has_value());
  EXPECT_EQ(frame_text(*boot), "701#00");
  configure(m, 1, 50);
  const auto hb = wait_for(m, 0x701, 500ms);
  ASSERT_TRUE(hb.has_value());
  EXPECT_EQ(frame_text(*hb), "701#7F");  // pre-operational
  ASSERT_TRUE(m.send(canopen::nmt_command(canopen::NmtCommand::Start, 1)).ok());
  std::optional<can_frame> hb_op;
  for (int i = 0; i < 3 && (!hb_op || frame_text(*hb_op) != "701#05"); ++i) hb_op = wait_for(m, 0x701, 500ms);
  ASSERT_TRUE(hb_op.has_value());
  EXPECT_EQ(frame_text(*hb_op), "701#05");
  // §9 step 6, each step waiting for its statusword
  uint16_t last = 0;
  for (int i = 0; i < 10; ++i) {
    const auto fb = cycle(m, 1, 0, 0);
    ASSERT_TRUE(fb.has_value());
    const auto s = canopen::decode_statusword(fb->sw);
    if (s == canopen::DriveState::OperationEnabled) break;
    last = canopen::next_controlword(s, canopen::DriveTarget::OperationEnabled, last);
    const auto after = cycle(m, 1, last, 0);
    ASSERT_TRUE(after.has_value());
    if (canopen::decode_statusword(after->sw) == canopen::DriveState::OperationEnabled) break;
  }
  auto fb = cycle(m, 1, 0x0F, 0);
  ASSERT_TRUE(fb.has_value());
  ASSERT_EQ(fb->sw & 0x6F, 0x27) << std::hex << fb->sw;
  // torque step: q(SYNC k) − q(SYNC 0) = ½ (τ/I) ((k−1) T)², T = 0x60C2 = 1 ms
  const int16_t target = -250;
  const double a = target / 1000.0 * 0.640 / HubRig::kInertia, T = 1e-3;
  const double inc_per_rad = 65536.0 / (2.0 * std::numbers::pi);
  const int32_t p0 = fb->pos;
  for (int k = 1; k <= 40; ++k) {
    fb = cycle(m, 1, 0x0F, target);
    ASSERT_TRUE(fb.has_value()) << "SYNC " << k;
    EXPECT_NEAR(fb->pos - p0, 0.5 * a * std::pow((k - 1) * T, 2) * inc_per_rad, 1.0) << "SYNC " << k;
    EXPECT_EQ(fb->torque, target);
    EXPECT_EQ(fb->sw & 0x6F, 0x27);
  }
  // node 2 was left in pre-operational: still answers SDO, sends no PDOs
  const auto sw2 = sdo(m, canopen::SdoRequest::upload(2, 0x6041, 0, 2));
  ASSERT_TRUE(sw2.ok()) << sw2.error;
  EXPECT_EQ(canopen::decode_statusword(static_cast<uint16_t>(sw2.value)), canopen::DriveState::SwitchOnDisabled);
  // an abort over the hub: sub-index missing (golden value)
  const auto missing = sdo(m, canopen::SdoRequest::upload(2, 0x6060, 1));
  EXPECT_EQ(missing.outcome, canopen::SdoOutcome::Aborted);
  EXPECT_EQ(missing.abort_code, 0x06090011u);
  EXPECT_TRUE(rig.run_ok);
}

TEST(EmulatorHub, AtiBoardAnswersOverTheHub) {
  HubRig rig("emu-ati");
  const Wrench w{1.5, -2.0, 30.0, 0.1, 0.2, -0.3};
  rig.ati_wrench = w;
  rig.start_emulator({});
  CanPort& m = *rig.master;
  canopen::AtiCalibration cal;
  ASSERT_TRUE(m.send(canopen::ati_counts_request(0x68)).ok());
  const auto counts = wait_for(m, 0x687);
  ASSERT_TRUE(counts.has_value());
  const auto c = canopen::decode_ati_counts(0x68, *counts);
  ASSERT_TRUE(c.ok());
  cal.counts_per_force = c->counts_per_force;
  cal.counts_per_torque = c->counts_per_torque;
  for (uint8_t r = 0; r < 6; ++r) {
    ASSERT_TRUE(m.send(canopen::ati_matrix_row_request(0x68, r)).ok());
    std::array<can_frame, 3> parts{};
    for (int p = 0; p < 3; ++p) {
      const auto f = wait_for(m, static_cast<uint16_t>(0x682 + p));
      ASSERT_TRUE(f.has_value());
      parts[p] = *f;
    }
    const auto row = canopen::decode_ati_matrix_row(0x68, parts);
    ASSERT_TRUE(row.ok()) << row.error();
    cal.matrix[r] = *row;
  }
  canopen::AtiSampleAssembler assembler(0x68);
  assembler.on_request();
  ASSERT_TRUE(m.send(canopen::ati_sg_request(0x68)).ok());
  const auto first = wait_for(m, 0x680);
  const auto second = wait_for(m, 0x681);
  ASSERT_TRUE(first && second);
  assembler.on_frame(*first);
  ASSERT_EQ(assembler.on_frame(*second), canopen::AtiSampleAssembler::Event::Sample);
  const auto got = canopen::ati_wrench(cal, assembler.sample(), {});
  for (int i = 0; i < 6; ++i) EXPECT_NEAR(got[i], w[i], i < 3 ? 1.0 / 64 : 1.0 / 2000) << "axis " << i;
}

TEST(EmulatorHub, ProgramServesTheBusAndStopsCleanlyOnSigterm) {
  const std::string bus = can::test::bus_name("emu-program");
  Hub hub(bus);
  hub.start();
  HubPort master(bus);
  ASSERT_TRUE(can::test::wait_until([&] { return hub.client_count() == 1; }));
  const std::string exe = std::string(TORQUELAB_BINARY_DIR) + "/bin/torquelab-drive-emulator";
  std::vector<std::string> args{exe, "--bus", bus, "--nodes", "3,4", "--ati", "0x68"};
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  pid_t pid = 0;
  ASSERT_EQ(::posix_spawn(&pid, exe.c_str(), nullptr, nullptr, argv.data(), environ), 0) << exe;
  const auto boot3 = wait_for(master, 0x703, 5000ms);
  ASSERT_TRUE(boot3.has_value());
  EXPECT_EQ(frame_text(*boot3), "703#00");
  ASSERT_TRUE(master.send(canopen::test::parse_frame("603#4000100000000000")).ok());
  const auto type = wait_for(master, 0x583);
  ASSERT_TRUE(type.has_value());
  EXPECT_EQ(frame_text(*type), "583#4300100092010200");
  ASSERT_TRUE(master.send(canopen::ati_sg_request(0x68)).ok());
  EXPECT_TRUE(wait_for(master, 0x680).has_value());
  EXPECT_TRUE(wait_for(master, 0x681).has_value());
  ASSERT_EQ(::kill(pid, SIGTERM), 0);
  int status = 0;
  pid_t done = 0;
  for (int i = 0; i < 300 && done == 0; ++i) {
    done = ::waitpid(pid, &status, WNOHANG);
    if (done == 0) std::this_thread::sleep_for(10ms);
  }
  if (done == 0) {
    ::kill(pid, SIGKILL);
    ::waitpid(pid, &status, 0);
    FAIL() << "torquelab-drive-emulator did not stop within 3 s of SIGTERM";
  }
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 0);
}

}  // namespace
}  // namespace torquelab::can::emulator::test
