// The LCM node's pieces alone, with no transport and time as an argument: the lease client (the
// HAL's lease protocol from the supervisor's side), the rival-owner rule, stale-state
// detection, the status encoder and set-point decoding. The expectations are the protocol's
// rules as the HAL states them in lcmtypes/hal_status_t.lcm (a request is answered by a status
// that echoes its id; the lease is granted to a requester name) and hal/safety.h.
#include <gtest/gtest.h>

#include "controllers/supervisor/lease_client.h"
#include "controllers/supervisor/messages.h"
#include "controllers/supervisor/rival_owner.h"
#include "controllers/supervisor/stale_watch.h"
#include "controllers/supervisor/status_encoder.h"
#include "lcmtypes/channels.h"

namespace torquelab::supervisor {
namespace {

constexpr double kTimeout = 2.0;
const char* kChannel = "ARM_HAL_REQUEST";

LeaseClient client() { return LeaseClient("torquelab-supervisor", kChannel, 1000, kTimeout); }

/// A HAL status as the HAL publishes it: `state`, the lease and its holder, the echo of `echo_id`.
hal_status_t status(int8_t state, int64_t lease, const std::string& holder, int64_t echo_id = 0, bool ok = true,
                    const std::string& message = "") {
  hal_status_t s{};
  s.state = state;
  s.lease = lease;
  s.lease_holder = holder;
  s.request_id = echo_id;
  s.request_ok = ok;
  s.request_message = message;
  return s;
}

/// Walks a client through ACQUIRE → ENABLE with a HAL that grants lease 42.
LeaseClient commanding_client() {
  LeaseClient c = client();
  const auto acquire = c.enable(0.0);
  EXPECT_TRUE(acquire);
  c.on_status(status(hal_status_t::STATE_DISABLED, 42, "torquelab-supervisor", acquire->request_id));
  const hal_request_t enable = c.confirm_enable(0.1);
  c.on_status(status(hal_status_t::STATE_ENABLED, 42, "torquelab-supervisor", enable.request_id));
  EXPECT_EQ(c.state(), LeaseClient::State::kCommanding);
  return c;
}

TEST(LeaseClient, AcquiresThenEnablesAndCommandsFromTheEnableOn) {
  LeaseClient c = client();
  const std::optional<hal_request_t> acquire = c.enable(0.0);
  ASSERT_TRUE(acquire);
  EXPECT_EQ(acquire->kind, int(hal_request_t::ACQUIRE));
  EXPECT_EQ(acquire->requester, "torquelab-supervisor");
  EXPECT_EQ(acquire->lease, 0);
  EXPECT_EQ(c.state(), LeaseClient::State::kAcquiring);
  EXPECT_FALSE(c.commanding());

  // A status that echoes another request is no answer.
  c.on_status(status(hal_status_t::STATE_DISABLED, 0, "", acquire->request_id - 1));
  EXPECT_EQ(c.state(), LeaseClient::State::kAcquiring);
  c.on_status(status(hal_status_t::STATE_DISABLED, 42, "torquelab-supervisor", acquire->request_id));
  EXPECT_EQ(c.state(), LeaseClient::State::kReadyToEnable);
  EXPECT_EQ(c.lease(), 42);

  const hal_request_t enable = c.confirm_enable(0.2);
  EXPECT_EQ(enable.kind, int(hal_request_t::ENABLE));
  EXPECT_EQ(enable.lease, 42);
  EXPECT_NE(enable.request_id, acquire->request_id);
  EXPECT_TRUE(c.commanding()) << "commands flow before ENABLE, so the HAL's watchdog never sees a gap";
  c.on_status(status(hal_status_t::STATE_ENABLED, 42, "torquelab-supervisor", enable.request_id));
  EXPECT_EQ(c.state(), LeaseClient::State::kCommanding);
}

TEST(LeaseClient, ALeaseAlreadyOursNeedsNoAcquire) {
  LeaseClient c = commanding_client();
  c.stop();
  EXPECT_FALSE(c.enable(1.0)) << "the newest status grants lease 42 to us";
  EXPECT_EQ(c.state(), LeaseClient::State::kReadyToEnable);
}

TEST(LeaseClient, RefusalsAndSilenceEndTheEnableWithTheReason) {
  {
    LeaseClient c = client();
    const auto a = c.enable(0.0);
    c.on_status(status(hal_status_t::STATE_DISABLED, 7, "someone", a->request_id, false, "held by someone"));
    EXPECT_EQ(c.state(), LeaseClient::State::kIdle);
    EXPECT_EQ(c.reason(), "HAL refused the lease: held by someone");
  }
  {
    LeaseClient c = client();
    const auto a = c.enable(0.0);
    c.on_status(status(hal_status_t::STATE_DISABLED, 0, "", a->request_id, true));
    EXPECT_EQ(c.reason(), "HAL granted no lease");
  }
  {
    LeaseClient c = client();
    c.enable(0.0);
    c.poll(kTimeout - 0.01);
    EXPECT_EQ(c.state(), LeaseClient::State::kAcquiring) << "not yet expired";
    c.poll(kTimeout + 0.01);
    EXPECT_EQ(c.state(), LeaseClient::State::kIdle);
    EXPECT_EQ(c.reason(), "no answer from the HAL on ARM_HAL_REQUEST (is torquelab-hal running?)");
  }
  {
    LeaseClient c = client();
    const auto a = c.enable(0.0);
    c.on_status(status(hal_status_t::STATE_DISABLED, 42, "torquelab-supervisor", a->request_id));
    const hal_request_t e = c.confirm_enable(1.0);
    c.on_status(status(hal_status_t::STATE_FAULT, 42, "torquelab-supervisor", e.request_id, false, "drive 3 fault"));
    EXPECT_FALSE(c.commanding());
    EXPECT_EQ(c.state(), LeaseClient::State::kIdle);
  }
  {
    LeaseClient c = client();
    const auto a = c.enable(0.0);
    c.on_status(status(hal_status_t::STATE_DISABLED, 42, "torquelab-supervisor", a->request_id));
    const hal_request_t e = c.confirm_enable(1.0);
    c.on_status(status(hal_status_t::STATE_DISABLED, 42, "torquelab-supervisor", e.request_id, false, "not ready"));
    EXPECT_FALSE(c.commanding());
    EXPECT_EQ(c.reason(), "HAL refused enable: not ready");
  }
  {
    LeaseClient c = client();
    const auto a = c.enable(0.0);
    c.on_status(status(hal_status_t::STATE_DISABLED, 42, "torquelab-supervisor", a->request_id));
    c.confirm_enable(1.0);
    c.poll(1.0 + kTimeout + 0.01);
    EXPECT_FALSE(c.commanding());
    EXPECT_EQ(c.reason(), "no answer from the HAL to enable");
  }
}

// Two HALs that missed each other publish on one channel: while the ENABLE is out, a status of
// the other (no lease) stops commanding at once, and the ENABLE's own refusal says why.
TEST(LeaseClient, WhileEnablingALostLeaseStopsCommandingAndTheEchoEndsTheEnable) {
  LeaseClient c = client();
  const auto a = c.enable(0.0);
  c.on_status(status(hal_status_t::STATE_HOLD, 42, "torquelab-supervisor", a->request_id));
  const hal_request_t e = c.confirm_enable(0.1);
  EXPECT_EQ(c.on_status(status(hal_status_t::STATE_HOLD, 0, "")), LeaseClient::Event::kLeaseLost);
  EXPECT_FALSE(c.commanding());
  EXPECT_EQ(c.state(), LeaseClient::State::kEnabling) << "still waiting for the ENABLE's answer";
  c.on_status(status(hal_status_t::STATE_HOLD, 42, "torquelab-supervisor", e.request_id, false,
                     "enable refused: another HAL publishes on these channels"));
  EXPECT_EQ(c.state(), LeaseClient::State::kIdle);
  EXPECT_EQ(c.reason(), "HAL refused enable: enable refused: another HAL publishes on these channels");
}

TEST(LeaseClient, ALostLeaseStopsCommanding) {
  LeaseClient c = commanding_client();
  EXPECT_EQ(c.on_status(status(hal_status_t::STATE_ENABLED, 43, "cli:123")), LeaseClient::Event::kLeaseLost);
  EXPECT_FALSE(c.commanding());
  EXPECT_EQ(c.reason(), "HAL lease lost (holder now 'cli:123'): stopped commanding; enable again");
  // A HAL that restarted grants lease 0 to nobody: lost too.
  LeaseClient d = commanding_client();
  EXPECT_EQ(d.on_status(status(hal_status_t::STATE_DISABLED, 0, "")), LeaseClient::Event::kLeaseLost);
}

TEST(LeaseClient, TheHalLeavingEnabledStopsCommandingButAHoldFromBeforeTheEnableDoesNot) {
  for (int8_t state : {hal_status_t::STATE_ESTOP, hal_status_t::STATE_FAULT}) {
    LeaseClient c = commanding_client();
    hal_status_t s = status(state, 42, "torquelab-supervisor");
    s.state_reason = "why";
    EXPECT_EQ(c.on_status(s), LeaseClient::Event::kHalLeftEnabled);
    EXPECT_FALSE(c.commanding());
    EXPECT_EQ(c.reason(), std::string("HAL in ") + (state == hal_status_t::STATE_ESTOP ? "e-stop" : "fault") +
                              " (why): stopped commanding");
  }
  {
    LeaseClient c = commanding_client();  // its last status said ENABLED
    hal_status_t s = status(hal_status_t::STATE_HOLD, 42, "torquelab-supervisor");
    s.state_reason = "watchdog";
    EXPECT_EQ(c.on_status(s), LeaseClient::Event::kHalLeftEnabled);
    EXPECT_EQ(c.reason(), "HAL in hold (watchdog): stopped commanding; enable again");
  }
  {
    // Enable from a HAL in hold: a status sent before the HAL handled our ENABLE still says
    // HOLD (and the one before it too): commanding goes on.
    LeaseClient c = client();
    const auto a = c.enable(0.0);
    c.on_status(status(hal_status_t::STATE_HOLD, 42, "torquelab-supervisor", a->request_id));
    const hal_request_t e = c.confirm_enable(0.1);
    EXPECT_EQ(c.on_status(status(hal_status_t::STATE_HOLD, 42, "torquelab-supervisor", a->request_id)),
              LeaseClient::Event::kNone);
    EXPECT_TRUE(c.commanding());
    c.on_status(status(hal_status_t::STATE_ENABLED, 42, "torquelab-supervisor", e.request_id));
    EXPECT_EQ(c.state(), LeaseClient::State::kCommanding);
  }
}

TEST(LeaseClient, ForwardedRequestsCarryTheLeaseAndAreAnsweredByTheirEcho) {
  LeaseClient c = commanding_client();
  const hal_request_t d = c.request(hal_request_t::DISABLE, 5.0);
  EXPECT_EQ(d.lease, 42);
  EXPECT_FALSE(c.echo());
  EXPECT_FALSE(c.expired(5.0 + kTimeout - 0.01));
  EXPECT_TRUE(c.expired(5.0 + kTimeout + 0.01));
  c.stop();
  c.on_status(status(hal_status_t::STATE_DISABLED, 42, "torquelab-supervisor", d.request_id, true, "disabled"));
  ASSERT_TRUE(c.echo());
  EXPECT_TRUE(c.echo()->ok);
  EXPECT_EQ(c.echo()->message, "disabled");
  EXPECT_FALSE(c.expired(100)) << "answered";
}

TEST(RivalOwner, EnableIsRefusedWhileAnotherSupervisorIsHeardAndAfterTheWindowAgain) {
  RivalOwner r(1.0);
  EXPECT_FALSE(r.recent(0));
  EXPECT_TRUE(r.heard("pid 12 on lab-pc", 10.0)) << "the first status heard";
  EXPECT_FALSE(r.heard("pid 12 on lab-pc", 10.5));
  EXPECT_TRUE(r.recent(11.4));
  EXPECT_FALSE(r.recent(11.6));
  EXPECT_EQ(r.count(), 2);
  EXPECT_EQ(r.who(), "pid 12 on lab-pc");
}

TEST(StaleWatch, BecomesStaleOnceBeyondTheTimeoutAndFreshAgain) {
  StaleWatch w(0.1);
  EXPECT_EQ(w.check(0.05), StaleWatch::Change::kNone);
  EXPECT_EQ(w.check(0.11), StaleWatch::Change::kBecameStale);
  EXPECT_TRUE(w.stale());
  EXPECT_EQ(w.check(0.5), StaleWatch::Change::kNone) << "said once";
  EXPECT_EQ(w.check(0.001), StaleWatch::Change::kFresh);
  EXPECT_FALSE(w.stale());
}

TEST(StatusEncoder, EveryFieldComesFromTheCoreOrTheNode) {
  Status st;
  st.active = "joint_pd";
  st.blending_to = "computed_torque";
  st.blend_progress = 0.25;
  st.cycles = 1234;
  st.overruns = 2;
  st.fallbacks = 1;
  st.rate_limited_cycles = 5;
  st.compute_us = {10, 20, 30, 100};
  st.max_torque_step = 0.75;
  PluginStatus p;
  p.name = "joint_pd";
  p.version = "1.0";
  p.generation = 3;
  p.path = "/tmp/libjoint_pd.so";
  ParamStatus k;
  k.spec = {"kp", 100, 0, 1000, "N*m/rad", "stiffness"};
  k.value = 150;
  p.params.push_back(k);
  st.plugins.push_back(p);
  NodeFacts f;
  f.id.instance = 99;
  f.id.host = "lab-pc";
  f.id.pid = 4321;
  f.utime = 1'000'000;
  f.robot = "iiwa14";
  f.commanding = true;
  f.lease = 42;
  f.note = "stale state";
  f.latency_us = {40, 80, 90, 1000};
  f.commands_published = 1200;
  f.malformed_messages = 3;
  f.last_error = "bad";
  f.request_id = 17;
  f.request_ok = false;
  f.request_message = "refused";
  f.request_utime = 999;
  f.other_owner_heard = 1;
  f.other_owner = "pid 12";

  const supervisor_status_t m = encode_status(st, f);
  EXPECT_EQ(m.instance, 99);
  EXPECT_EQ(m.host, "lab-pc");
  EXPECT_EQ(m.pid, 4321);
  EXPECT_EQ(m.utime, 1'000'000);
  EXPECT_EQ(m.robot, "iiwa14");
  EXPECT_TRUE(m.commanding);
  EXPECT_EQ(m.lease, 42);
  EXPECT_EQ(m.active, "joint_pd");
  EXPECT_EQ(m.blending_to, "computed_torque");
  EXPECT_DOUBLE_EQ(m.blend_progress, 0.25);
  EXPECT_EQ(m.fallback_reason, "stale state") << "the node's reason when the core has none";
  ASSERT_EQ(m.num_plugins, 1);
  ASSERT_EQ(m.plugins.size(), 1u);
  EXPECT_EQ(m.plugins[0].name, "joint_pd");
  EXPECT_EQ(m.plugins[0].load_generation, 3);
  ASSERT_EQ(m.plugins[0].num_params, 1);
  EXPECT_EQ(m.plugins[0].params[0].name, "kp");
  EXPECT_DOUBLE_EQ(m.plugins[0].params[0].value, 150);
  EXPECT_DOUBLE_EQ(m.plugins[0].params[0].default_value, 100);
  EXPECT_DOUBLE_EQ(m.plugins[0].params[0].max_value, 1000);
  EXPECT_EQ(m.plugins[0].params[0].unit, "N*m/rad");
  EXPECT_EQ(m.cycles, 1234);
  EXPECT_EQ(m.overruns, 2);
  EXPECT_DOUBLE_EQ(m.compute_p99_us, 20);
  EXPECT_DOUBLE_EQ(m.max_torque_step, 0.75);
  EXPECT_DOUBLE_EQ(m.latency_p50_us, 40);
  EXPECT_DOUBLE_EQ(m.latency_max_us, 90);
  EXPECT_EQ(m.fallbacks, 1);
  EXPECT_EQ(m.rate_limited_cycles, 5);
  EXPECT_EQ(m.commands_published, 1200);
  EXPECT_EQ(m.malformed_messages, 3);
  EXPECT_EQ(m.request_id, 17);
  EXPECT_FALSE(m.request_ok);
  EXPECT_EQ(m.request_message, "refused");
  EXPECT_EQ(m.request_utime, 999);
  EXPECT_EQ(m.other_owner_heard, 1);
  EXPECT_EQ(m.other_owner, "pid 12");

  st.fallback_reason = "exception from computed_torque";
  EXPECT_EQ(encode_status(st, f).fallback_reason, "exception from computed_torque") << "the core's reason first";
  // What it encodes decodes as the same message (lcm-spy and the CLI read it).
  std::vector<uint8_t> buf(m.getEncodedSize());
  ASSERT_EQ(m.encode(buf.data(), 0, static_cast<int>(buf.size())), static_cast<int>(buf.size()));
  const std::optional<supervisor_status_t> back =
      channels::decode<supervisor_status_t>(buf.data(), static_cast<int64_t>(buf.size()));
  ASSERT_TRUE(back);
  EXPECT_EQ(back->plugins[0].params[0].description, "stiffness");
}

TEST(SetpointDecoding, TheSizeCheckHasOneHome) {
  setpoint_t m{};
  m.kind = setpoint_t::JOINT;
  m.num_values = Setpoint::kMaxValues + 3;
  m.values.assign(m.num_values, 0.1);
  Setpoint sp;
  std::string why;
  ASSERT_TRUE(to_setpoint(m, sp, why)) << why;
  EXPECT_EQ(sp.num_values, Setpoint::kMaxValues + 3) << "the count as sent";
  EXPECT_FALSE(setpoint_fits(sp, why));
  EXPECT_EQ(why, "set-point has " + std::to_string(Setpoint::kMaxValues + 3) + " values, at most " +
                     std::to_string(Setpoint::kMaxValues));
  m.values.assign(Setpoint::kMaxValues, 0.2);
  m.num_values = Setpoint::kMaxValues;
  ASSERT_TRUE(to_setpoint(m, sp, why));
  EXPECT_TRUE(setpoint_fits(sp, why));
  EXPECT_DOUBLE_EQ(sp.values[Setpoint::kMaxValues - 1], 0.2);
  m.kind = 99;
  EXPECT_FALSE(to_setpoint(m, sp, why));
  EXPECT_EQ(why, "unknown set-point kind 99");
}

}  // namespace
}  // namespace torquelab::supervisor
