// The HAL loop over the Simbody backend, through real LCM (udpm, ttl=0, one port per test):
// gravity hold with τ = g(q) from the model, watchdog → hold and velocity decay, lockstep
// determinism, torque saturation/rate limit and soft limits as seen in the published stream.
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstring>
#include <fstream>
#include <functional>
#include <map>
#include <optional>
#include <thread>

#include "hal/loop.h"
#include "hal/timing.h"
#include "lcmtypes/channels.h"
#include "model/model.h"
#include "sim/sim_backend.h"
#include "support/sanitized.h"

using namespace torquelab;
using namespace torquelab::hal;

namespace {

const std::string kRobot = std::string(TORQUELAB_SOURCE_DIR) + "/robots/iiwa14/robot.yaml";
/// robot.yaml's robot with its sensor, drive and friction effects off (`sim: plant: ideal`'s plant).
RobotDescription ideal(RobotDescription r) {
  r.config.sim = ideal_sim(r.config.sim);
  return r;
}
RobotDescription ideal_robot() { return ideal(load_robot(kRobot)); }

std::string url(int port) { return "udpm://239.255.76.67:" + std::to_string(port) + "?ttl=0"; }

/// torquelab-hal in a thread: sim backend + loop on its own LCM instance.
struct SimHal {
  RobotDescription robot;
  sim::SimBackend backend;
  lcm::LCM lcm;
  std::optional<HalLoop> loop;
  std::atomic<bool> stop{false};
  std::thread thread;

  SimHal(const RobotDescription& r, int port, TimingMode mode, double watchdog = 0.02)
      : robot(r), backend(robot), lcm(url(port)) {
    LoopOptions o;
    o.prefix = "SIM";
    o.mode = mode;
    o.watchdog_timeout = watchdog;
    loop.emplace(backend, robot, lcm, o);
  }
  void start() {
    thread = std::thread([this] { loop->run(stop); });
  }
  ~SimHal() {
    stop = true;
    if (thread.joinable()) thread.join();
  }
};

/// A supervisor stand-in: answers every state with `law(state)`.
struct Client {
  lcm::LCM lcm;
  std::map<int64_t, joint_state_t> states;  // first state published per seq while ENABLED
  std::vector<joint_state_t> stream;        // every state received
  std::map<int64_t, wrench_t> wrenches;     // F/T by seq
  std::optional<hal_status_t> status;
  std::function<std::optional<std::vector<double>>(const joint_state_t&)> law;
  int64_t lease = 0;
  int64_t next_id = 0;

  explicit Client(int port) : lcm(url(port)) {
    lcm.subscribeFunction(channels::joint_state("SIM"), &Client::on_state, this)->setQueueCapacity(10000);
    lcm.subscribeFunction(channels::hal_status("SIM"), &Client::on_status, this)->setQueueCapacity(1000);
    lcm.subscribeFunction(channels::ft("SIM"), &Client::on_ft, this)->setQueueCapacity(10000);
  }
  static void on_ft(const lcm::ReceiveBuffer*, const std::string&, const wrench_t* m, Client* c) {
    c->wrenches[m->seq] = *m;
  }
  static void on_status(const lcm::ReceiveBuffer*, const std::string&, const hal_status_t* m, Client* c) {
    c->status = *m;
  }
  static void on_state(const lcm::ReceiveBuffer*, const std::string&, const joint_state_t* m, Client* c) {
    c->stream.push_back(*m);
    if (m->hal_state == hal_status_t::STATE_ENABLED && !c->states.count(m->seq)) c->states[m->seq] = *m;
    if (!c->law || !c->lease) return;
    if (auto tau = c->law(*m)) {
      joint_command_t cmd{};
      cmd.state_seq = m->seq;
      cmd.lease = c->lease;
      cmd.num_joints = m->num_joints;
      cmd.torque = *tau;
      c->lcm.publish(channels::joint_command("SIM"), &cmd);
    }
  }
  bool pump(const std::function<bool()>& done, double seconds) {
    const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
    while (!done() && std::chrono::steady_clock::now() < end) lcm.handleTimeout(10);
    return done();
  }
  hal_status_t request(int8_t kind) {
    hal_request_t r{};
    r.request_id = ++next_id;
    r.kind = kind;
    r.requester = "test";
    r.lease = lease;
    lcm.publish(channels::hal_request("SIM"), &r);
    EXPECT_TRUE(pump([&] { return status && status->request_id == r.request_id; }, 10))
        << "no answer to request kind " << int(kind);
    return *status;
  }
  void acquire_and_enable() {
    ASSERT_TRUE(pump([&] { return !stream.empty(); }, 10)) << "no state from the HAL";
    hal_status_t s = request(hal_request_t::ACQUIRE);
    ASSERT_TRUE(s.request_ok) << s.request_message;
    lease = s.lease;
    s = request(hal_request_t::ENABLE);
    ASSERT_TRUE(s.request_ok) << s.request_message;
  }
};

/// g(q) and friends from the model (independent of the plant's Simbody system).
struct Gravity {
  Model model;
  ModelData data;
  explicit Gravity(const RobotDescription& r) : model(r), data(model.make_data()) {}
  std::vector<double> operator()(const joint_state_t& s) {
    VectorN q(s.num_joints), qd(s.num_joints);
    for (int i = 0; i < s.num_joints; ++i) q[i] = s.position[i], qd[i] = 0;
    model.compute(q, qd, data);
    return std::vector<double>(data.g.data(), data.g.data() + s.num_joints);
  }
  /// Damping that a one-cycle-delayed loop keeps stable: D_i = 0.3 M_ii / dt (last state's M).
  double damping(int i) const { return 0.3 * data.M(i, i) / 1e-3; }
  /// τ_d = −(0.3 / dt) M q̇: damps every mode alike, stable with the one-cycle delay.
  void add_inertial_damping(const joint_state_t& s, std::vector<double>& tau) const {
    for (int i = 0; i < s.num_joints; ++i)
      for (int j = 0; j < s.num_joints; ++j) tau[i] -= 0.3 / 1e-3 * data.M(i, j) * s.velocity[j];
  }
};

TEST(HalSim, GravityCompensationCommandsHoldTheArmStill) {
  const RobotDescription robot = ideal_robot();
  SimHal hal(robot, 7710, TimingMode::Lockstep, 1.0);
  hal.start();
  Client client(7710);
  Gravity g(robot);
  const int64_t settle = 1500, window = 2000;  // steps of 1 ms: settle, then 2 s
  int64_t first = -1;
  client.law = [&](const joint_state_t& s) -> std::optional<std::vector<double>> {
    if (s.hal_state != hal_status_t::STATE_ENABLED) return std::nullopt;
    if (first < 0) first = s.seq;
    std::vector<double> tau = g(s);
    if (s.seq < first + settle)  // damp out the sag while the torque ramps up after ENABLE
      g.add_inertial_damping(s, tau);
    return tau;
  };
  client.acquire_and_enable();
  ASSERT_TRUE(client.pump([&] { return first >= 0 && client.states.count(first + settle + window); }, 60))
      << "HAL: " << (client.status ? client.status->state_reason : "no status") << ", " << client.states.size()
      << " enabled states";
  const joint_state_t& s0 = client.states.at(first + settle);
  double drift = 0;
  for (int64_t k = first + settle; k <= first + settle + window; ++k) {
    const joint_state_t& s = client.states.at(k);
    for (int i = 0; i < s.num_joints; ++i) drift = std::max(drift, std::abs(s.position[i] - s0.position[i]));
  }
  EXPECT_LT(drift, 1e-3) << "max joint drift over 2 s under tau = g(q)";
  const joint_state_t& s1 = client.states.at(first + settle + window);
  for (int i = 0; i < 7; ++i)
    std::printf("j%d q0 %.5f v0 %.2e  dq %.2e v1 %.2e tau %.3f meas %.3f\n", i + 1, s0.position[i], s0.velocity[i],
                s1.position[i] - s0.position[i], s1.velocity[i], s1.torque_applied[i], s1.torque_measured[i]);
}

TEST(HalSim, WatchdogHoldsWithin20msPlusOneCycleAndVelocityDecays) {
  // A claim about the release build's real-time loop: the test's own client must answer every
  // 1 ms state within the 20 ms watchdog while the arm speeds up. An instrumented client on a
  // shared host does not (CI's ASan stage: "joint 1 did not reach speed", the watchdog held it
  // first, twice). The watchdog rule itself runs under the sanitizers on virtual time
  // (Fixture.WatchdogHoldsAfterTheTimeoutAndNeedsEnable).
  if (torquelab::testing::kSanitized) GTEST_SKIP() << "real-time timing claim: judged in the release build";
  const RobotDescription robot = ideal_robot();
  SimHal hal(robot, 7711, TimingMode::Realtime);
  hal.start();
  Client client(7711);
  Gravity g(robot);
  std::atomic<bool> commanding{true};
  int64_t last_answered = -1;
  client.law = [&](const joint_state_t& s) -> std::optional<std::vector<double>> {
    if (!commanding || s.hal_state != hal_status_t::STATE_ENABLED) return std::nullopt;
    std::vector<double> tau = g(s);
    for (int i = 1; i < s.num_joints; ++i) tau[i] -= g.damping(i) * s.velocity[i];
    tau[0] += g.damping(0) * (0.4 - s.velocity[0]);  // joint 1 turns at 0.4 rad/s
    last_answered = s.seq;
    return tau;
  };
  client.acquire_and_enable();
  ASSERT_TRUE(
      client.pump([&] { return !client.states.empty() && client.states.rbegin()->second.velocity[0] > 0.35; }, 10))
      << "joint 1 did not reach speed";
  client.pump([] { return false; }, 0.1);
  commanding = false;
  const int64_t stopped_after = last_answered;
  ASSERT_TRUE(client.pump([&] { return client.stream.back().hal_state == hal_status_t::STATE_HOLD; }, 2));
  // 300 cycles of hold for the decay below (0.3 s on an idle host).
  ASSERT_TRUE(client.pump(
      [&] {
        int held = 0;
        for (const auto& s : client.stream) held += s.hal_state == hal_status_t::STATE_HOLD;
        return held > 310;
      },
      10));

  const joint_state_t* reference = nullptr;  // the state the last command answered
  const joint_state_t* accepted = nullptr;   // the cycle that took the last command
  const joint_state_t* hold = nullptr;
  for (const auto& s : client.stream) {
    if (s.seq == stopped_after) reference = &s;
    if (s.seq == stopped_after + 1) accepted = &s;
    if (!hold && s.seq > stopped_after && s.hal_state == hal_status_t::STATE_HOLD) hold = &s;
  }
  ASSERT_TRUE(reference && accepted && hold);
  const double dt_ms = (hold->utime - accepted->utime) * 1e-3;
  // Not early: the last command arrived after its reference state was stamped, and the watchdog
  // counts 20 ms from its arrival. (From the accepting cycle's stamp it may look early when that
  // cycle woke late: 17.2 ms seen beside a fuzzing run.)
  EXPECT_GE((hold->utime - reference->utime) * 1e-3, 19.9);
  // The HAL's claim: the first cycle that starts after 20 ms holds (so the cycle before it
  // started within 20 ms + scheduling noise). The wall-clock bound adds the host's wake-up
  // spikes (1–3 ms on this VM, docs/architecture.md §3).
  const joint_state_t* before = nullptr;
  for (const auto& s : client.stream)
    if (s.seq == hold->seq - 1) before = &s;
  ASSERT_TRUE(before);
  // The state's stamp is read just before the cycle's watchdog check: a preemption between the
  // two (0.5 ms allowed; ×5 in a sanitizer build, support/sanitized.h) makes the stamp late.
  constexpr double kSlack = 0.5 * torquelab::testing::kWallClockFactor;
  EXPECT_LE((before->utime - accepted->utime) * 1e-3, 20.0 + kSlack) << "a cycle after the timeout did not hold";
  EXPECT_LE(dt_ms, 20.0 + 1.0 + 10 * kSlack) << "20 ms + one cycle (+ host wake-up spikes)";
  ASSERT_TRUE(client.status);
  EXPECT_EQ(client.status->watchdog_trips, 1);
  EXPECT_NE(client.status->state_reason.find("watchdog"), std::string::npos) << client.status->state_reason;

  auto speed = [](const joint_state_t& s) {
    double v = 0;
    for (double x : s.velocity) v += x * x;
    return std::sqrt(v);
  };
  // Decay on the plant's time (one 1 ms step per cycle), not the wall clock's: a loaded host
  // runs fewer cycles in 300 ms, not a weaker hold.
  const double v0 = speed(*hold);
  double v100 = -1, v300 = -1;
  for (const auto& s : client.stream) {
    if (v100 < 0 && s.seq >= hold->seq + 100) v100 = speed(s);
    if (v300 < 0 && s.seq >= hold->seq + 300) v300 = speed(s);
  }
  EXPECT_GT(v0, 0.3);
  ASSERT_GE(v300, 0) << "no state 300 cycles after the hold";
  EXPECT_LT(v100, v0);  // decaying under hold damping (rate-limited onset)
  EXPECT_LT(v300, 0.2 * v0);
}

std::vector<joint_state_t> lockstep_run(const RobotDescription& robot, int port, int64_t steps) {
  SimHal hal(robot, port, TimingMode::Lockstep, 2.0);
  hal.start();
  Client client(port);
  Gravity g(robot);
  client.law = [&](const joint_state_t& s) -> std::optional<std::vector<double>> {
    std::vector<double> tau = g(s);
    for (int i = 0; i < s.num_joints; ++i) tau[i] += 4.0 * std::sin(0.01 * s.seq * (i + 1)) - 5.0 * s.velocity[i];
    return tau;
  };
  client.acquire_and_enable();
  EXPECT_TRUE(client.pump([&] { return client.states.size() >= static_cast<size_t>(steps); }, 20))
      << "HAL: " << (client.status ? client.status->state_reason : "no status");
  std::vector<joint_state_t> out;
  for (auto& [seq, s] : client.states) out.push_back(s);
  out.resize(std::min<size_t>(out.size(), steps));
  return out;
}

bool same_bits(const std::vector<double>& a, const std::vector<double>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(double)) == 0;
}

// Real time: the sim steps its plant one period per cycle however late the cycle woke, so a
// state's time must be the plant's, or whatever divides by it (the supervisor's velocity observer,
// a recording's differences) is off by the lateness. The arm falls freely under zero torque while
// every third cycle is run 3 ms late; the positions' finite difference over the states' time must
// be the trapezoid of the plant's exact q̇, as it is in lockstep.
TEST(HalSim, RealTimeStatesCarryThePlantsTimeThroughLateCycles) {
  const RobotDescription robot = ideal_robot();
  sim::SimBackend backend(robot);
  lcm::LCM lcm("memq://");
  ASSERT_TRUE(lcm.good());
  LoopOptions o;
  o.prefix = "SIM";
  o.mode = TimingMode::Realtime;
  o.watchdog_timeout = 1.0;
  HalLoop loop(backend, robot, lcm, o);
  struct Listener {
    lcm::LCM* lcm = nullptr;
    std::vector<joint_state_t> states;  // enabled states
    std::optional<hal_status_t> status;
    int64_t lease = 0;
    static void on_state(const lcm::ReceiveBuffer*, const std::string&, const joint_state_t* m, Listener* l) {
      if (m->hal_state != hal_status_t::STATE_ENABLED || !l->lease) return;
      l->states.push_back(*m);
      joint_command_t c{};  // no torque: the arm falls, braked by nothing but the joints' damping
      c.state_seq = m->seq;
      c.lease = l->lease;
      c.num_joints = m->num_joints;
      c.torque.assign(m->num_joints, 0.0);
      l->lcm->publish(channels::joint_command("SIM"), &c);
    }
    static void on_status(const lcm::ReceiveBuffer*, const std::string&, const hal_status_t* m, Listener* l) {
      l->status = *m;
    }
  } listener;
  listener.lcm = &lcm;
  lcm.subscribeFunction(channels::joint_state("SIM"), &Listener::on_state, &listener);
  lcm.subscribeFunction(channels::hal_status("SIM"), &Listener::on_status, &listener);
  auto request = [&](int8_t kind) {
    hal_request_t r{};
    r.request_id = kind + 1;
    r.kind = kind;
    r.requester = "test";
    r.lease = listener.lease;
    lcm.publish(channels::hal_request("SIM"), &r);
    loop.run_one_cycle();
    lcm.handleTimeout(0);
    ASSERT_TRUE(listener.status && listener.status->request_id == r.request_id) << "no answer to " << int(kind);
    ASSERT_TRUE(listener.status->request_ok) << listener.status->request_message;
  };
  request(hal_request_t::ACQUIRE);
  listener.lease = listener.status->lease;
  request(hal_request_t::ENABLE);
  std::vector<int64_t> wall_ns;  // when each enabled state went out
  for (int k = 0; k < 90; ++k) {
    if (k % 3 == 2) std::this_thread::sleep_for(std::chrono::milliseconds(3));
    const size_t before = listener.states.size();
    loop.run_one_cycle();
    lcm.handleTimeout(0);
    if (listener.states.size() > before) wall_ns.push_back(monotonic_ns());
  }
  ASSERT_GE(listener.states.size(), 60u) << "enabled states: the HAL is " << listener.status->state_reason;
  int late = 0;
  double worst = 0, fastest = 0;
  for (size_t k = 1; k < listener.states.size(); ++k) {
    const joint_state_t &a = listener.states[k - 1], &b = listener.states[k];
    if (b.seq != a.seq + 1) continue;
    ASSERT_EQ(b.utime - a.utime, 1000) << "state " << b.seq << ": the plant stepped 1 ms";
    if (k < wall_ns.size() && wall_ns[k] - wall_ns[k - 1] > 2'500'000) ++late;
    const double dt = (b.utime - a.utime) * 1e-6;
    for (int i = 0; i < b.num_joints; ++i) {
      const double fd = (b.position[i] - a.position[i]) / dt, trapezoid = 0.5 * (a.velocity[i] + b.velocity[i]);
      worst = std::max(worst, std::abs(fd - trapezoid));
      fastest = std::max(fastest, std::abs(trapezoid));
    }
  }
  EXPECT_GE(late, 20) << "cycles that ran 3 ms late";
  ASSERT_GT(fastest, 0.02) << "rad/s: the arm should be falling";
  EXPECT_LT(worst, 0.01 * fastest) << "rad/s: Δq/Δt against the plant's q̇, fastest joint " << fastest;
}

TEST(HalSim, LockstepRunsAreBitIdentical) {
  const RobotDescription robot = ideal_robot();
  const int64_t steps = 800;
  const auto a = lockstep_run(robot, 7712, steps);
  const auto b = lockstep_run(robot, 7713, steps);
  ASSERT_EQ(a.size(), static_cast<size_t>(steps));
  ASSERT_EQ(b.size(), a.size());
  double moved = 0;
  for (size_t k = 0; k < a.size(); ++k) {
    ASSERT_EQ(a[k].seq, b[k].seq);
    EXPECT_EQ(a[k].utime, b[k].utime);
    EXPECT_TRUE(same_bits(a[k].position, b[k].position)) << "seq " << a[k].seq;
    EXPECT_TRUE(same_bits(a[k].velocity, b[k].velocity)) << "seq " << a[k].seq;
    EXPECT_TRUE(same_bits(a[k].torque_applied, b[k].torque_applied)) << "seq " << a[k].seq;
    EXPECT_TRUE(same_bits(a[k].torque_measured, b[k].torque_measured)) << "seq " << a[k].seq;
    for (size_t i = 0; i < a[k].position.size(); ++i)
      moved = std::max(moved, std::abs(a[k].position[i] - a[0].position[i]));
  }
  EXPECT_GT(moved, 0.01) << "the arm must actually move for the comparison to mean something";
  // Consecutive seqs: exactly one plant step per accepted command.
  for (size_t k = 1; k < a.size(); ++k) EXPECT_EQ(a[k].seq, a[k - 1].seq + 1);
}

// With every sensor and actuator effect on (encoder counts, the drive's torque step, a one-step
// delay, ripple, Coulomb and Stribeck friction, F/T noise and drift) and a wrong model (±10 %
// links, twice the friction), a seeded lockstep run is still a pure function of its inputs:
// two runs agree bit for bit. And the effects act: the run differs from the ideal plant's.
TEST(HalSim, RealisticLockstepRunsAreBitIdenticalToo) {
  RobotDescription robot = load_robot(kRobot);
  SimConfig& sc = robot.config.sim;
  sc.encoder_resolution = 9.587379924285257e-07;
  sc.torque_resolution = 0.01;
  sc.command_delay = 1;
  sc.torque_ripple = 0.01;
  sc.ripple_periods = 500;
  sc.coulomb_friction = 0.15;
  sc.friction_velocity = 0.2;
  sc.stribeck_friction = 0.05;
  sc.ft_noise = 0.1;
  sc.ft_bias_drift = 0.01;
  sc.inertia_error = 0.1;  // (no payload: under this test's g(q) of the shipped model it sinks onto the table)
  sc.friction_scale = 2.0;
  sc.seed = 7;
  const int64_t steps = 600;
  const auto a = lockstep_run(robot, 7625, steps);
  const auto b = lockstep_run(robot, 7626, steps);
  const auto ideal = lockstep_run(ideal_robot(), 7627, steps);
  ASSERT_EQ(a.size(), static_cast<size_t>(steps));
  ASSERT_EQ(b.size(), a.size());
  ASSERT_EQ(ideal.size(), a.size());
  double apart = 0;
  for (size_t k = 0; k < a.size(); ++k) {
    ASSERT_EQ(a[k].seq, b[k].seq);
    EXPECT_TRUE(same_bits(a[k].position, b[k].position)) << "seq " << a[k].seq;
    EXPECT_TRUE(same_bits(a[k].velocity, b[k].velocity)) << "seq " << a[k].seq;
    EXPECT_TRUE(same_bits(a[k].torque_applied, b[k].torque_applied)) << "seq " << a[k].seq;
    for (size_t i = 0; i < a[k].position.size(); ++i)
      apart = std::max(apart, std::abs(a[k].position[i] - ideal[k].position[i]));
  }
  EXPECT_GT(apart, 1e-3) << "rad: the realistic plant must move differently from the ideal one";
}

// robot.yaml of the iiwa with joint 1's torque limit lowered to 5 N·m (URDF by absolute path).
RobotDescription low_torque_iiwa() {
  std::ifstream in(kRobot);
  std::string y((std::istreambuf_iterator<char>(in)), {});
  y.replace(y.find("urdf: iiwa14.urdf"), 17,
            "urdf: " + std::string(TORQUELAB_SOURCE_DIR) + "/robots/iiwa14/iiwa14.urdf");
  y.replace(y.find("torque: 320}"), 12, "torque: 5}");
  const std::string path = ::testing::TempDir() + "/iiwa14_low_torque.yaml";
  std::ofstream(path) << y;
  return ideal(load_robot(path));
}

TEST(HalSim, TorqueIsSaturatedAndStepsAreRateLimitedInThePublishedStream) {
  const RobotDescription robot = low_torque_iiwa();
  SimHal hal(robot, 7714, TimingMode::Lockstep, 2.0);
  hal.start();
  Client client(7714);
  Gravity g(robot);
  std::map<int64_t, std::vector<double>> sent;
  client.law = [&](const joint_state_t& s) -> std::optional<std::vector<double>> {
    if (s.hal_state != hal_status_t::STATE_ENABLED) return std::nullopt;
    std::vector<double> tau = g(s);
    for (int i = 1; i < s.num_joints; ++i) tau[i] -= std::min(10.0, g.damping(i)) * s.velocity[i];
    tau[0] = 50.0;  // 10× the lowered limit of joint 1
    tau[2] += 6.5;  // a 6.5 N·m step on joint 3 on top of gravity
    sent[s.seq] = tau;
    return tau;
  };
  client.acquire_and_enable();
  ASSERT_TRUE(client.pump([&] { return client.states.size() >= 60; }, 30));
  // Expectation from the rule itself: previous ± 1 N·m (1000 N·m/s · 1 ms) after clipping to
  // the limit; the torque answering state k is published as torque_applied of state k + 1.
  const int64_t first = client.states.begin()->first;
  // Drives engage from the holding torque g(q) (the brakes held the arm until enable).
  std::vector<double> prev = g(client.states.at(first));
  int saturated_cycles = 0;
  for (int64_t k = first; k < first + 58; ++k) {
    const std::vector<double>& cmd = sent.at(k);
    const joint_state_t& next = client.states.at(k + 1);
    for (int i = 0; i < 7; ++i) {
      const double lim = robot.config.joints[i].torque;
      const double want = std::clamp(cmd[i], -lim, lim);
      const double expect = prev[i] + std::clamp(want - prev[i], -1.0, 1.0);
      ASSERT_NEAR(next.torque_applied[i], expect, 1e-9)
          << "joint " << i + 1 << " after state " << k << " (first " << first << ", command " << cmd[i] << ", previous "
          << prev[i] << ")";
      prev[i] = next.torque_applied[i];
    }
    if (next.torque_applied[0] == 5.0) ++saturated_cycles;
  }
  EXPECT_GE(saturated_cycles, 50);  // at the limit from the 5th cycle on
  const hal_status_t s = client.request(hal_request_t::HOLD);
  EXPECT_GT(s.torque_saturations, 50);
  EXPECT_GT(s.rate_limited, 5);
}

TEST(HalSim, SoftLimitSendsTheHalToHoldNamingTheJoint) {
  const RobotDescription robot = ideal_robot();
  SimHal hal(robot, 7715, TimingMode::Lockstep, 2.0);
  std::vector<double> q0 = robot.config.home, qd0(7, 0.0);
  q0[6] = 2.95;  // joint 7: hard limit 3.0543, soft limit 3.0043
  hal.backend.plant().reset(q0.data(), qd0.data());
  hal.start();
  Client client(7715);
  Gravity g(robot);
  client.law = [&](const joint_state_t& s) -> std::optional<std::vector<double>> {
    if (s.hal_state != hal_status_t::STATE_ENABLED) return std::nullopt;
    std::vector<double> tau = g(s);
    for (int i = 0; i < 6; ++i) tau[i] -= g.damping(i) * s.velocity[i];
    tau[6] += 2.0 * (3.1 - s.position[6]) - g.damping(6) * s.velocity[6];  // toward 3.1 rad
    return tau;
  };
  client.acquire_and_enable();
  ASSERT_TRUE(client.pump([&] { return client.stream.back().hal_state == hal_status_t::STATE_HOLD; }, 30))
      << "joint 7 never tripped its soft limit";
  const hal_status_t s = client.request(hal_request_t::TARE);
  EXPECT_EQ(s.state, int(hal_status_t::STATE_HOLD));
  EXPECT_EQ(s.limit_joint, "iiwa_joint_7");
  EXPECT_EQ(s.limit_trips, 1);
  EXPECT_NE(s.state_reason.find("soft position limit"), std::string::npos) << s.state_reason;
  const joint_state_t& tripped = client.stream.back();
  EXPECT_GT(tripped.position[6], 3.0043);
  EXPECT_LT(tripped.position[6], 3.0543);  // caught before the hard stop
}

// The HAL's own contact-force reflex, with no supervisor: a joint PD (the robot's shipped gains)
// drives the tip toward a pose 8 cm below the table. The expectation is computed here: the
// contact wrench at the sensor from each recorded F/T sample minus the tool's weight (sensor
// orientation by the model's frame pose, mass and COM from the URDF), per axis against
// robot.yaml's ft_limits.hal_*. The first state whose wrench is over a limit is already
// published in HOLD (the HAL judges before it publishes), every state before it ENABLED.
TEST(HalSim, ContactReflexHoldsInTheCycleTheWrenchPassesTheHalLimit) {
  const RobotDescription robot = ideal_robot();
  const FtLimits& L = robot.config.ft_limits;
  ASSERT_TRUE(L.enabled);
  SimHal hal(robot, 7716, TimingMode::Lockstep, 2.0);
  hal.start();
  Client client(7716);
  const int n = robot.config.num_joints();
  // Damped least squares for the joint target: tip at (x, y) of home, 8 cm below the surface.
  Model model(robot);
  ModelData d = model.make_data();
  VectorN q = Eigen::Map<const Eigen::VectorXd>(robot.config.home.data(), n), zero = VectorN::Zero(n);
  model.compute_kinematics(q, zero, d);
  const Eigen::Vector3d p_goal(d.tip_position.x(), d.tip_position.y(),
                               robot.config.sim.table.height + robot.config.sim.tip_radius - 0.08);
  const Eigen::Matrix3d R_goal = d.tip_rotation;
  const VectorN q_start = q;
  for (int it = 0; it < 200; ++it) {
    model.compute(q, zero, d);
    Vector6 e;
    e << p_goal - d.tip_position, Eigen::AngleAxisd(R_goal * d.tip_rotation.transpose()).angle() *
                                      Eigen::AngleAxisd(R_goal * d.tip_rotation.transpose()).axis();
    const Eigen::MatrixXd J = d.J;
    q += J.transpose() * (J * J.transpose() + 1e-4 * Eigen::MatrixXd::Identity(6, 6)).ldlt().solve(e);
  }
  const VectorN q_goal = q;
  Gravity g(robot);
  const double T = 3.0;  // s, quintic from home to the target below the table
  double t0 = -1;
  client.law = [&](const joint_state_t& s) -> std::optional<std::vector<double>> {
    if (s.hal_state != hal_status_t::STATE_ENABLED) return std::nullopt;
    const double t = s.utime * 1e-6;
    if (t0 < 0) t0 = t;
    const double u = std::clamp((t - t0) / T, 0.0, 1.0), sq = u * u * u * (10 - 15 * u + 6 * u * u);
    std::vector<double> tau = g(s);
    for (int i = 0; i < n; ++i) {
      const double ref = q_start[i] + sq * (q_goal[i] - q_start[i]);
      tau[i] += robot.config.stiffness[i] * (ref - s.position[i]) - robot.config.damping[i] * s.velocity[i];
    }
    return tau;
  };
  client.acquire_and_enable();
  ASSERT_TRUE(client.pump([&] { return client.stream.back().hal_state == hal_status_t::STATE_HOLD; }, 60))
      << "the HAL never held: " << (client.status ? client.status->state_reason : "no status");
  client.law = nullptr;
  const hal_status_t st = client.request(hal_request_t::TARE);  // any request: a fresh status
  EXPECT_EQ(st.contact_trips, 1);
  EXPECT_NE(st.state_reason.find("contact-force reflex (HAL): "), std::string::npos) << st.state_reason;
  EXPECT_NE(st.state_reason.find("ft_limits.hal_"), std::string::npos) << st.state_reason;

  const LinkSpec& tool = *robot.find_link(robot.config.tool_frame);
  const Eigen::Vector3d gv(robot.config.gravity[0], robot.config.gravity[1], robot.config.gravity[2]);
  int64_t first_over = -1;
  for (const auto& s : client.stream) {
    if (s.hal_state == hal_status_t::STATE_DISABLED || !client.wrenches.count(s.seq)) continue;
    const wrench_t& w = client.wrenches.at(s.seq);
    VectorN qs = Eigen::Map<const Eigen::VectorXd>(s.position.data(), n);
    const Eigen::Isometry3d X_s = model.frame_pose(qs, robot.config.sensor_frame);
    const Eigen::Isometry3d X_t = model.frame_pose(qs, robot.config.tool_frame);
    const Eigen::Vector3d com_s = X_s.inverse() * (X_t * Eigen::Vector3d(tool.com[0], tool.com[1], tool.com[2]));
    const Eigen::Vector3d weight = X_s.linear().transpose() * (tool.mass * gv);
    const Eigen::Vector3d f = Eigen::Vector3d(w.force[0], w.force[1], w.force[2]) - weight;
    const Eigen::Vector3d m = Eigen::Vector3d(w.torque[0], w.torque[1], w.torque[2]) - com_s.cross(weight);
    bool over = false;
    for (int i = 0; i < 3; ++i) over = over || std::abs(f[i]) > L.hal_force[i] || std::abs(m[i]) > L.hal_torque[i];
    if (!over) {
      EXPECT_EQ(s.hal_state, int(hal_status_t::STATE_ENABLED))
          << "seq " << s.seq << ": held before any wrench over the limit";
      if (s.hal_state != hal_status_t::STATE_ENABLED) break;
      continue;
    }
    first_over = s.seq;
    EXPECT_EQ(s.hal_state, int(hal_status_t::STATE_HOLD)) << "seq " << s.seq << ": fz " << f.z() << " N";
    std::printf("HAL reflex: first wrench over the HAL limit at seq %lld: f = (%.1f, %.1f, %.1f) N\n",
                static_cast<long long>(s.seq), f.x(), f.y(), f.z());
    break;
  }
  EXPECT_GE(first_over, 0) << "no recorded wrench over the HAL limit, yet the HAL held";
}

}  // namespace
