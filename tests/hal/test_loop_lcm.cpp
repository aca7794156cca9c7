// HalLoop over in-process LCM (memq://) with a fake backend, driven cycle by cycle: the LCM
// side drops and counts malformed buffers, and rejections/requests show in the status.
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <functional>
#include <limits>
#include <map>
#include <mutex>
#include <optional>
#include <thread>

#include "fake_backend.h"
#include "support/sanitized.h"
#include "hal/loop.h"
#include "lcmtypes/channels.h"
#include "robots/description/robot.h"

using namespace torquelab;
using namespace torquelab::hal;

namespace {

struct LoopFixture : ::testing::Test {
  RobotDescription robot = load_robot(std::string(TORQUELAB_SOURCE_DIR) + "/robots/iiwa14/robot.yaml");
  fakes::FakeBackend backend{{"j1", "j2", "j3", "j4", "j5", "j6", "j7"}, /*hold_by_torque=*/false};
  lcm::LCM lcm{"memq://"};
  std::optional<HalLoop> loop;
  std::optional<hal_status_t> status;
  std::optional<joint_state_t> state;
  int64_t next_id = 100;

  void SetUp() override {
    ASSERT_TRUE(lcm.good());
    LoopOptions o;
    o.prefix = "T";
    loop.emplace(backend, robot, lcm, o);
    lcm.subscribeFunction(channels::hal_status("T"), &LoopFixture::on_status, this);
    lcm.subscribeFunction(channels::joint_state("T"), &LoopFixture::on_state, this);
    cycle();
  }
  static void on_status(const lcm::ReceiveBuffer*, const std::string&, const hal_status_t* m, LoopFixture* f) {
    f->status = *m;
  }
  static void on_state(const lcm::ReceiveBuffer*, const std::string&, const joint_state_t* m, LoopFixture* f) {
    f->state = *m;
  }
  void cycle(int n = 1) {
    for (int i = 0; i < n; ++i) loop->run_one_cycle();
    lcm.handleTimeout(0);  // deliver what the last cycle published
  }
  hal_status_t request(int8_t kind, const std::string& who = "sup", int64_t lease = 0) {
    hal_request_t r{};
    r.request_id = ++next_id;
    r.kind = kind;
    r.requester = who;
    r.lease = lease;
    lcm.publish(channels::hal_request("T"), &r);
    cycle();
    EXPECT_TRUE(status && status->request_id == r.request_id) << "no status echo for request " << r.request_id;
    return *status;
  }
  // 7 torques: a, b, then zeros (or exactly `tau` when it is not 2 long).
  void command(std::vector<double> tau, int64_t lease, int64_t seq, int n = -1) {
    if (tau.size() == 2) tau.resize(7, 0.0);
    joint_command_t c{};
    c.state_seq = seq;
    c.lease = lease;
    c.num_joints = n < 0 ? static_cast<int>(tau.size()) : n;
    c.torque = std::move(tau);
    lcm.publish(channels::joint_command("T"), &c);
  }
};

TEST_F(LoopFixture, MalformedBufferOnEachHalChannelIsDroppedAndCounted) {
  const std::string cmd_ch = channels::joint_command("T"), req_ch = channels::hal_request("T");
  joint_command_t c{};
  c.num_joints = 7;
  c.torque = {1, 2, 0, 0, 0, 0, 0};
  std::vector<uint8_t> cmd(c.getEncodedSize());
  c.encode(cmd.data(), 0, static_cast<int>(cmd.size()));
  hal_request_t r{};
  r.kind = hal_request_t::ESTOP;  // would be obeyed if it got through
  r.requester = "garbage";
  std::vector<uint8_t> req(r.getEncodedSize());
  r.encode(req.data(), 0, static_cast<int>(req.size()));
  const uint8_t junk[5] = {1, 2, 3, 4, 5};
  std::vector<uint8_t> cmd_plus(cmd);
  cmd_plus.push_back(0);

  const int64_t cycles_before = loop->steps();
  for (const std::string& ch : {cmd_ch, req_ch}) {
    lcm.publish(ch, junk, sizeof junk);
    lcm.publish(ch, cmd.data(), static_cast<unsigned>(cmd.size() - 3));  // truncated
    lcm.publish(ch, req.data(), static_cast<unsigned>(req.size() - 3));
  }
  lcm.publish(cmd_ch, req.data(), static_cast<unsigned>(req.size()));  // other type's fingerprint
  lcm.publish(req_ch, cmd.data(), static_cast<unsigned>(cmd.size()));
  lcm.publish(cmd_ch, cmd_plus.data(), static_cast<unsigned>(cmd_plus.size()));  // trailing byte
  cycle(5);
  EXPECT_EQ(loop->steps(), cycles_before + 5);  // still cycling

  const hal_status_t s = request(hal_request_t::ACQUIRE);
  EXPECT_EQ(s.malformed_messages, 9);
  EXPECT_EQ(s.state, int(hal_status_t::STATE_DISABLED));  // the e-stop inside a bad buffer was not obeyed
  EXPECT_EQ(s.commands_accepted + s.rejected_foreign_lease + s.rejected_joint_count + s.rejected_not_enabled, 0);
}

TEST_F(LoopFixture, RequestsAreEchoedAndTheLeaseIsExclusive) {
  hal_status_t s = request(hal_request_t::ACQUIRE, "sup");
  EXPECT_TRUE(s.request_ok) << s.request_message;
  EXPECT_NE(s.lease, 0);
  EXPECT_EQ(s.lease_holder, "sup");
  const int64_t lease = s.lease;
  s = request(hal_request_t::ACQUIRE, "intruder");
  EXPECT_FALSE(s.request_ok);
  EXPECT_NE(s.request_message.find("sup"), std::string::npos) << s.request_message;
  EXPECT_EQ(s.lease, lease);
  s = request(hal_request_t::TARE, "sup");  // the fake backend has no F/T sensor
  EXPECT_FALSE(s.request_ok);
  EXPECT_NE(s.request_message.find("no F/T sensor"), std::string::npos) << s.request_message;
  s = request(hal_request_t::ENABLE, "sup", lease);
  EXPECT_TRUE(s.request_ok) << s.request_message;
  EXPECT_EQ(s.state, int(hal_status_t::STATE_ENABLED));
}

TEST_F(LoopFixture, RejectedCommandsAreNotAppliedAndCountedByReason) {
  const int64_t lease = request(hal_request_t::ACQUIRE).lease;
  command({0.5, 0.5}, lease, state->seq);
  cycle();
  EXPECT_EQ(backend.own_[0].applied, 0.0);  // before enable: drives off, zero torque
  EXPECT_EQ(request(hal_request_t::ENABLE, "sup", lease).state, int(hal_status_t::STATE_ENABLED));

  command({0.5, -0.5}, lease, state->seq);
  cycle();
  ASSERT_EQ(backend.own_[0].applied, 0.5);
  ASSERT_EQ(backend.own_[1].applied, -0.5);

  const double nan = std::numeric_limits<double>::quiet_NaN();
  command({0.9, 0.9}, lease + 1, state->seq);   // foreign lease
  command({0.9, 0.9, 0.9}, lease, state->seq);  // wrong joint count (3)
  command({nan, 0.9}, lease, state->seq);       // non-finite
  command({0.9, 0.9}, lease, state->seq - 5);   // stale
  cycle();
  EXPECT_EQ(backend.own_[0].applied, 0.5);
  EXPECT_EQ(backend.own_[1].applied, -0.5);

  const hal_status_t s = request(hal_request_t::HOLD);  // any request publishes the status now
  EXPECT_EQ(s.rejected_not_enabled, 1);
  EXPECT_EQ(s.rejected_foreign_lease, 1);
  EXPECT_EQ(s.rejected_joint_count, 1);
  EXPECT_EQ(s.rejected_non_finite, 1);
  EXPECT_EQ(s.rejected_stale, 1);
  EXPECT_EQ(s.commands_accepted, 1);
  EXPECT_FALSE(s.last_error.empty());
}

TEST_F(LoopFixture, EstopThroughLcmHoldsUntilReset) {
  const int64_t lease = request(hal_request_t::ACQUIRE).lease;
  request(hal_request_t::ENABLE, "sup", lease);
  EXPECT_EQ(request(hal_request_t::ESTOP, "button").state, int(hal_status_t::STATE_ESTOP));
  cycle();
  EXPECT_EQ(state->hal_state, int(hal_status_t::STATE_ESTOP));
  EXPECT_FALSE(request(hal_request_t::ENABLE, "sup", lease).request_ok);
  EXPECT_EQ(request(hal_request_t::RESET, "button").state, int(hal_status_t::STATE_DISABLED));
  EXPECT_TRUE(request(hal_request_t::ENABLE, "sup", lease).request_ok);
}

// Real time, the loop paced by the clock: a client answers every state at once with a torque
// that names the state (joint 1: 1e-3 × (seq mod 200)), and each recorded state's torque_applied
// says which answer the write before it carried. Waiting for the answer (command_wait 0.5, the
// default) it is the previous state's: the command acts one cycle after its state, as in
// lockstep. Writing at once (command_wait 0) it is the one before that: two cycles — what the
// real-time HAL did before. Most, not all, cycles: a loaded host delays some answers.
struct LagCount {
  int one = 0, two = 0, other = 0;
};

LagCount lags_with(double command_wait, const std::string& url) {
  const RobotDescription robot = load_robot(std::string(TORQUELAB_SOURCE_DIR) + "/robots/iiwa14/robot.yaml");
  fakes::FakeBackend backend{{"j1", "j2", "j3", "j4", "j5", "j6", "j7"}, /*hold_by_torque=*/false};
  lcm::LCM hal_lcm(url), client(url);
  EXPECT_TRUE(hal_lcm.good() && client.good());
  LoopOptions o;
  o.prefix = "W";
  o.watchdog_timeout = 0.5;  // generous: this test is about which answer a write carries
  o.command_wait = command_wait;
  HalLoop loop(backend, robot, hal_lcm, o);
  std::atomic<bool> stop{false};
  std::thread hal([&] { loop.run(stop); });

  struct Ctx {
    lcm::LCM* lcm;
    int64_t lease = 0;
    bool enabled = false;
    std::map<int64_t, std::pair<double, int>> applied;  // seq → torque_applied[0], hal_state
  } c;
  c.lcm = &client;
  client.subscribeFunction(
      channels::hal_status("W"),
      +[](const lcm::ReceiveBuffer*, const std::string&, const hal_status_t* m, Ctx* x) {
        if (m->lease) x->lease = m->lease;
        x->enabled = m->state == hal_status_t::STATE_ENABLED;
      },
      &c);
  client.subscribeFunction(
      channels::joint_state("W"),
      +[](const lcm::ReceiveBuffer*, const std::string&, const joint_state_t* m, Ctx* x) {
        x->applied[m->seq] = {m->torque_applied[0], m->hal_state};
        if (!x->enabled || !x->lease) return;
        joint_command_t cmd{};
        cmd.state_seq = m->seq;
        cmd.lease = x->lease;
        cmd.num_joints = 7;
        cmd.torque.assign(7, 0.0);
        cmd.torque[0] = 1e-3 * static_cast<double>(m->seq % 200);
        x->lcm->publish(channels::joint_command("W"), &cmd);
      },
      &c);
  auto request = [&](int8_t kind) {
    hal_request_t r{};
    r.request_id = kind + 1;
    r.kind = kind;
    r.requester = "lag-test";
    r.lease = c.lease;
    client.publish(channels::hal_request("W"), &r);
  };
  auto pump = [&](double seconds, const std::function<bool()>& until) {
    const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
    while (std::chrono::steady_clock::now() < end && !until()) client.handleTimeout(5);
  };
  request(hal_request_t::ACQUIRE);
  pump(2, [&] { return c.lease != 0; });
  request(hal_request_t::ENABLE);
  pump(2, [&] { return c.enabled; });
  EXPECT_TRUE(c.enabled) << "the HAL did not enable";
  pump(1.0, [] { return false; });  // 1000 answered cycles
  stop = true;
  hal.join();

  LagCount n;
  for (const auto& [seq, a] : c.applied) {
    if (a.second != hal_status_t::STATE_ENABLED || !c.applied.count(seq - 3)) continue;
    if (c.applied.at(seq - 3).second != hal_status_t::STATE_ENABLED) continue;  // answered since 3 states
    const auto named = [&](int64_t s) { return 1e-3 * static_cast<double>(s % 200); };
    if (std::abs(a.first - named(seq - 1)) < 1e-9) {
      ++n.one;
    } else if (std::abs(a.first - named(seq - 2)) < 1e-9) {
      ++n.two;
    } else {
      ++n.other;
    }
  }
  return n;
}

TEST(HalLoopRealtime, WaitingForTheAnswerMakesACommandActOneCycleAfterItsState) {
  const LagCount wait = lags_with(0.5, "udpm://239.255.76.67:7933?ttl=0");
  const int all = wait.one + wait.two + wait.other;
  ASSERT_GT(all, 500) << "too few enabled cycles";
  std::printf("command_wait 0.5: one cycle %d, two %d, other %d\n", wait.one, wait.two, wait.other);
  // An instrumented build answers slower: half its cycles (kThroughputShare) still must.
  const double share = 0.8 * torquelab::testing::kThroughputShare;
  EXPECT_GT(wait.one, share * all) << "one cycle " << wait.one << ", two " << wait.two << ", other " << wait.other;
  const LagCount at_once = lags_with(0.0, "udpm://239.255.76.67:7934?ttl=0");
  const int all0 = at_once.one + at_once.two + at_once.other;
  ASSERT_GT(all0, 500);
  std::printf("command_wait 0: one cycle %d, two %d, other %d\n", at_once.one, at_once.two, at_once.other);
  EXPECT_GT(at_once.two, share * all0) << "one cycle " << at_once.one << ", two " << at_once.two << ", other "
                                     << at_once.other;
}

TEST(HalLoopRealtime, ACommandWaitOutsideItsRangeIsRefused) {
  const RobotDescription robot = load_robot(std::string(TORQUELAB_SOURCE_DIR) + "/robots/iiwa14/robot.yaml");
  fakes::FakeBackend backend{{"j1", "j2", "j3", "j4", "j5", "j6", "j7"}};
  lcm::LCM lcm("memq://");
  LoopOptions o;
  o.command_wait = 0.95;
  try {
    HalLoop loop(backend, robot, lcm, o);
    FAIL() << "command_wait 0.95 accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("expected 0..0.9"), std::string::npos) << e.what();
  }
}

// The cooperative lockstep loop (`torquelab experiment --in-process`): nothing blocks, and the
// loop's clock is simulated. A client in the same thread answers every state it is handed (while
// `answering`); the loop's waits hand it the state through Cooperative::run_others.
struct CoopClient : Cooperative {
  explicit CoopClient(lcm::LCM& l) : lcm(l) {
    lcm.subscribeFunction(channels::joint_state("C"), &CoopClient::on_state, this);
    lcm.subscribeFunction(channels::hal_status("C"), &CoopClient::on_status, this);
  }
  static void on_state(const lcm::ReceiveBuffer*, const std::string&, const joint_state_t* m, CoopClient* c) {
    c->state = *m;
    c->fresh = true;
  }
  static void on_status(const lcm::ReceiveBuffer*, const std::string&, const hal_status_t* m, CoopClient* c) {
    c->status = *m;
  }
  bool run_others() override {
    ++calls;
    if (!fresh || !answering || lease == 0) return false;
    fresh = false;
    joint_command_t cmd{};
    cmd.state_seq = state->seq;
    cmd.lease = lease;
    cmd.num_joints = 7;
    cmd.torque.assign(7, 0.5);
    lcm.publish(channels::joint_command("C"), &cmd);
    return true;
  }
  void request(int8_t kind, int64_t steps = 0) {
    hal_request_t r{};
    r.request_id = ++id;
    r.kind = kind;
    r.requester = "coop";
    r.lease = lease;
    r.steps = steps;
    lcm.publish(channels::hal_request("C"), &r);
  }
  lcm::LCM& lcm;
  std::optional<joint_state_t> state;
  std::optional<hal_status_t> status;
  bool fresh = false, answering = true;
  int64_t lease = 0, id = 0;
  int calls = 0;
};

// A lockstep loop on the fake backend, cooperative with a CoopClient on one memq:// instance.
struct CoopRig {
  explicit CoopRig(double watchdog_s = 0.02) : loop(backend, robot, lcm, options(watchdog_s)) {
    loop.set_cooperative(client);
  }
  static LoopOptions options(double watchdog_s) {
    LoopOptions o;
    o.prefix = "C";
    o.mode = TimingMode::Lockstep;
    o.watchdog_timeout = watchdog_s;
    return o;
  }
  RobotDescription robot = load_robot(std::string(TORQUELAB_SOURCE_DIR) + "/robots/iiwa14/robot.yaml");
  fakes::FakeBackend backend{{"j1", "j2", "j3", "j4", "j5", "j6", "j7"}, /*hold_by_torque=*/false};
  lcm::LCM lcm{"memq://"};
  CoopClient client{lcm};
  HalLoop loop;
};

TEST(HalLoopCooperative, StepsOnTheSimulatedClockAndTripsTheWatchdogAtItsDeadlineWithoutWaitingForIt) {
  CoopRig rig(5.0);  // s of the simulated clock
  HalLoop& loop = rig.loop;
  CoopClient& client = rig.client;
  fakes::FakeBackend& backend = rig.backend;
  const int64_t t0 = loop.now_ns();
  const auto wall0 = std::chrono::steady_clock::now();

  // Disabled: time frozen, the state re-published at the real-time pace (a period of the clock per
  // cycle); the plant does not step.
  for (int i = 0; i < 3; ++i) ASSERT_TRUE(loop.step_cooperative());
  EXPECT_EQ(loop.steps(), 0);
  EXPECT_EQ(loop.now_ns() - t0, 3'000'000) << "three periods of 1 ms";
  client.request(hal_request_t::ACQUIRE);
  ASSERT_TRUE(loop.step_cooperative());
  ASSERT_TRUE(client.status && client.status->request_ok) << "acquire answered in the cycle's drain";
  client.lease = client.status->lease;
  client.request(hal_request_t::ENABLE);
  ASSERT_TRUE(loop.step_cooperative());
  ASSERT_EQ(loop.core().state(), HalState::Enabled);

  // Enabled, answered at once: one plant step and one period per cycle, the answer applied.
  const int64_t t_enabled = loop.now_ns(), steps_enabled = loop.steps();
  for (int i = 0; i < 100; ++i) ASSERT_TRUE(loop.step_cooperative());
  EXPECT_EQ(loop.steps() - steps_enabled, 100);
  EXPECT_EQ(loop.now_ns() - t_enabled, 100'000'000);
  EXPECT_EQ(client.state->utime, client.state->seq * 1000) << "utime is steps x period, as in lockstep";
  EXPECT_DOUBLE_EQ(backend.own_[0].applied, 0.5);
  EXPECT_EQ(loop.core().counters().watchdog_trips, 0);

  // The client stops answering: nothing else can happen, so the wait ends at its deadline at once:
  // the watchdog trips 5 s of simulated time after the state went out, and the plant steps on under
  // hold.
  client.answering = false;
  const int64_t t_silent = loop.now_ns();
  ASSERT_TRUE(loop.step_cooperative());
  EXPECT_EQ(loop.core().state(), HalState::Hold);
  EXPECT_EQ(loop.core().counters().watchdog_trips, 1);
  EXPECT_EQ(loop.now_ns() - t_silent, 5'000'000'000 + 1'000'000) << "the watchdog's deadline, then one hold step";
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count(),
            2.5 * torquelab::testing::kWallClockFactor)
      << "the simulated 5 s were not waited out on the wall clock";
}

TEST(HalLoopCooperative, AtTheGateTheCycleStopsUntilRunToMovesIt) {
  CoopRig rig;
  HalLoop& loop = rig.loop;
  CoopClient& client = rig.client;
  client.request(hal_request_t::ACQUIRE);
  loop.step_cooperative();
  client.lease = client.status->lease;
  client.request(hal_request_t::ENABLE);
  client.request(hal_request_t::RUN_TO, 10);
  int cycles = 0;
  while (loop.step_cooperative() && cycles < 1000) ++cycles;
  EXPECT_EQ(loop.steps(), 10) << "stopped at the gate after " << cycles << " cycles";
  EXPECT_TRUE(loop.paused());
  EXPECT_EQ(client.state->seq, 10) << "state 10 published and answered, its step waits";
  const int64_t t = loop.now_ns();
  EXPECT_FALSE(loop.step_cooperative()) << "still at the gate";
  EXPECT_EQ(loop.now_ns(), t) << "the clock stands at the gate";
  client.request(hal_request_t::RUN_TO, 12);
  while (loop.step_cooperative() && cycles < 2000) ++cycles;
  EXPECT_EQ(loop.steps(), 12);
  EXPECT_TRUE(loop.paused());
}

TEST(HalLoopCooperative, OnlyInLockstep) {
  const RobotDescription robot = load_robot(std::string(TORQUELAB_SOURCE_DIR) + "/robots/iiwa14/robot.yaml");
  fakes::FakeBackend backend{{"j1", "j2", "j3", "j4", "j5", "j6", "j7"}, /*hold_by_torque=*/false};
  lcm::LCM lcm("memq://");
  HalLoop loop(backend, robot, lcm, LoopOptions{});
  CoopClient client(lcm);
  EXPECT_THROW(loop.set_cooperative(client), std::logic_error);
}

}  // namespace
