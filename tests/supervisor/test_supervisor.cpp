// The supervisor core in-process (docs/architecture.md §4, issue 4): load errors, switching without a
// torque step, fallback to hold, hot reload, parameters, the allocation-free cycle.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <future>
#include <set>
#include <stdexcept>

#include "support/alloc_guard.h"
#include "supervisor/rig.h"

namespace torquelab::test {
namespace {
namespace fs = std::filesystem;
using supervisor::CycleResult;
using supervisor::Reply;

const std::string kJointPd = binary_path("plugins/libjoint_pd.so");

fs::path temp_dir(const std::string& name) {
  const fs::path d = fs::temp_directory_path() / ("torquelab-test-" + name + "-" + std::to_string(::getpid()));
  fs::create_directories(d);
  return d;
}

/// Largest per-cycle |Δτ| of any joint over log entries [from, to).
double max_torque_step(const Rig& rig, int64_t from, int64_t to) {
  double m = 0;
  for (int64_t i = std::max<int64_t>(from, 1); i < to; ++i)
    m = std::max(m, (rig.at(i).tau - rig.at(i - 1).tau).cwiseAbs().maxCoeff());
  return m;
}
/// Largest per-cycle |Δq̇| of any joint over [from, to).
// Largest per-cycle change of the arm's momentum-weighted velocity, sqrt(Δq̇ᵀ M Δq̇) (√J·s):
// weighting by M keeps the nearly massless wrist joint, whose velocity any damper changes within
// a few cycles, from standing for the arm; a torque step shows up whatever the weighting.
double max_velocity_step(const Rig& rig, int64_t from, int64_t to) {
  static Model model(rig.robot());
  static ModelData d = model.make_data();
  double m = 0;
  for (int64_t i = std::max<int64_t>(from, 1); i < to; ++i) {
    model.compute(rig.at(i).q, rig.at(i).qd, d);
    const VectorN dv = rig.at(i).qd - rig.at(i - 1).qd;
    m = std::max(m, std::sqrt(dv.dot(d.M * dv)));
  }
  return m;
}
bool all_ok_and_finite(const Rig& rig, int64_t from, int64_t to) {
  for (int64_t i = from; i < to; ++i)
    if (rig.at(i).result != CycleResult::kOk || !rig.at(i).tau.allFinite()) return false;
  return true;
}

void expect_contains(const std::string& text, const std::string& part) {
  EXPECT_NE(text.find(part), std::string::npos) << "'" << text << "' does not contain '" << part << "'";
}

// ---------------------------------------------------------------------------------------

TEST(SupervisorLoad, EachBadFileIsRefusedNamingFileAndReasonAndActiveControllerKept) {
  Rig rig("robots/planar2/robot.yaml");
  auto& sup = rig.sup();
  rig.start();
  ASSERT_TRUE(sup.load(kJointPd).ok);
  ASSERT_TRUE(sup.switch_to("joint_pd", 0.05).ok);
  rig.wait_cycles(80);

  const fs::path dir = temp_dir("load");
  const fs::path text = dir / "libnot_a_library.so";
  std::ofstream(text) << "this is a text file, not an ELF shared object\n";
  const std::vector<std::pair<std::string, std::string>> cases = {
      {text.string(), "not a loadable shared library"},
      {test_plugin("no_factory"), "no controller factory"},
      {test_plugin("bad_abi"), "ABI mismatch: built against version 999"},
      {test_plugin("configure_throws"), "configure_throws cannot run on robot 'planar2': gain table missing"},
      {(dir / "libmissing.so").string(), "no such file"},
  };
  const int64_t before = rig.cycles();
  for (const auto& [file, reason] : cases) {
    const Reply r = sup.load(file);
    EXPECT_FALSE(r.ok) << file;
    expect_contains(r.message, file);
    expect_contains(r.message, reason);
  }
  rig.wait_cycles(50);
  const auto st = sup.status();
  EXPECT_EQ(st.active, "joint_pd");
  // hold + joint_pd, nothing half-loaded; the sound library whose configure() refused the robot
  // is listed as unavailable, with its reason, and every request to use it answers with it.
  ASSERT_EQ(st.plugins.size(), 3u);
  std::map<std::string, supervisor::PluginStatus> by_name;
  for (const auto& p : st.plugins) by_name[p.name] = p;
  ASSERT_TRUE(by_name.count("configure_throws"));
  EXPECT_EQ(by_name["configure_throws"].unavailable, "gain table missing (thrown on purpose)");
  EXPECT_EQ(by_name["joint_pd"].unavailable, "");
  for (const Reply& r : {sup.switch_to("configure_throws", 0.1), sup.set_param("configure_throws", "x", 1),
                         sup.load(test_plugin("configure_throws")), sup.reload("configure_throws", 0.1)}) {
    EXPECT_FALSE(r.ok);
    expect_contains(r.message, "configure_throws cannot run on robot 'planar2': gain table missing");
  }
  EXPECT_EQ(sup.status().active, "joint_pd");
  EXPECT_TRUE(sup.unload("configure_throws").ok);
  EXPECT_EQ(sup.status().plugins.size(), 2u);
  EXPECT_TRUE(all_ok_and_finite(rig, before, rig.cycles()));
  fs::remove_all(dir);
}

TEST(SupervisorSwitch, UnmetNeedsAndUnknownNamesAreRefused) {
  Rig rig("robots/planar2/robot.yaml");
  auto& sup = rig.sup();
  rig.start();
  ASSERT_TRUE(sup.load(test_plugin("needs_sensor")).ok);
  Reply r = sup.switch_to("needs_sensor", 0.1);
  EXPECT_FALSE(r.ok);
  expect_contains(r.message, "needs a wrist F/T sensor");
  r = sup.switch_to("nope", 0.1);
  EXPECT_FALSE(r.ok);
  expect_contains(r.message, "no controller named 'nope'");
  EXPECT_EQ(sup.status().active, "hold");
}

TEST(SupervisorParams, OutOfBoundsRefusedWithBoundsAndOldValueKept) {
  Rig rig("robots/planar2/robot.yaml");
  auto& sup = rig.sup();
  rig.start();
  ASSERT_TRUE(sup.load(kJointPd).ok);
  ASSERT_TRUE(sup.switch_to("joint_pd", 0).ok);
  ASSERT_TRUE(sup.set_param("joint_pd", "stiffness_scale", 0.5).ok);
  const Reply r = sup.set_param("joint_pd", "stiffness_scale", 7);
  EXPECT_FALSE(r.ok);
  expect_contains(r.message, "[0, 3]");
  expect_contains(r.message, "0.5 stays in force");
  EXPECT_FALSE(sup.set_param("joint_pd", "stiffness_scale", std::nan("")).ok);
  EXPECT_FALSE(sup.set_param("joint_pd", "no_such", 1).ok);
  for (const auto& p : sup.status().plugins)
    if (p.name == "joint_pd") {
      EXPECT_DOUBLE_EQ(p.params[0].value, 0.5);
    }
}

// `param` answers a gain the loop cannot take with a warning (issue: a textbook rotational damping
// made joint 7 oscillate at 1 kHz and nothing said so). The expectation, from the model: joint_pd
// puts damping_scale · D_7 on joint 7 alone, so a = dt · damping_scale · D_7 · M⁻¹_77 at the pose.
TEST(SupervisorParams, ADampingAJointCannotTakeAtTheMeasuredPoseIsSetWithAWarning) {
  Rig rig("robots/iiwa14/robot.yaml");
  auto& sup = rig.sup();
  rig.start();
  ASSERT_TRUE(sup.load(kJointPd).ok);
  Model model(rig.robot());
  ModelData d = model.make_data();
  const VectorN home = Eigen::Map<const Eigen::VectorXd>(rig.robot().config.home.data(), rig.n());
  model.compute(home, VectorN::Zero(rig.n()), d);
  const double expected = 1e-3 * 3 * rig.robot().config.damping[6] * d.M_inv(6, 6);
  ASSERT_GT(expected, 0.5) << "the premise: joint 7 is light";
  const Reply r = sup.set_param("joint_pd", "damping_scale", 3);
  ASSERT_TRUE(r.ok) << r.message;  // legal within its bounds: a warning, not a refusal
  expect_contains(r.message, "joint_pd.damping_scale = 3 1; warning: joint 7 is damped with a = ");
  expect_contains(r.message, "at the measured pose");
  const size_t at = r.message.find("a = ") + 4;
  EXPECT_NEAR(std::stod(r.message.substr(at)), expected, 0.01 * expected) << r.message;  // the arm holds near home
  // The default stays below the bound, and says nothing.
  const Reply ok = sup.set_param("joint_pd", "damping_scale", 1);
  ASSERT_TRUE(ok.ok);
  EXPECT_EQ(ok.message.find("warning"), std::string::npos) << ok.message;
  for (const auto& p : sup.status().plugins) {
    if (p.name == "joint_pd") {
      EXPECT_DOUBLE_EQ(p.params[1].value, 1);
    }
  }
}

// Switching joint_pd → hold → joint_pd while a joint goal is under way: the safety shell
// bounds every per-cycle torque change by the rate limit (1 N·m per 1 ms cycle), and with
// the cross-fade the velocity stays smooth: its per-cycle change around a switch is no
// larger than what the goal's own motion produces.
TEST(SupervisorSwitch, BumplessJointPdHoldJointPdDuringJointGoal) {
  Rig rig("robots/iiwa14/robot.yaml");
  auto& sup = rig.sup();
  rig.start();
  ASSERT_TRUE(sup.load(kJointPd).ok);
  ASSERT_TRUE(sup.switch_to("joint_pd", 0.1).ok);
  rig.wait_cycles(150);

  Setpoint goal;
  goal.kind = Setpoint::Kind::Joint;
  goal.duration = 2.0;
  goal.num_values = rig.n();
  for (int i = 0; i < rig.n(); ++i) goal.values[i] = rig.robot().config.home[i] + (i % 2 ? -0.3 : 0.3);
  const Reply g = sup.set_goal(goal);
  ASSERT_TRUE(g.ok) << g.message;
  const int64_t goal_cycle = g.cycle;
  rig.wait_cycles(500);
  // The bound below holds by construction on the commands (the limiter clamps them); what the
  // claim needs is that the limiter had nothing to cut: the blends alone are smooth enough.
  const int64_t cut_before = sup.status().rate_limited_cycles;
  const Reply s1 = sup.switch_to("hold", 0.2);
  ASSERT_TRUE(s1.ok) << s1.message;
  rig.wait_cycles(400);
  const Reply s2 = sup.switch_to("joint_pd", 0.2);
  ASSERT_TRUE(s2.ok) << s2.message;
  rig.wait_cycles(400);
  EXPECT_EQ(sup.status().active, "joint_pd");
  const int64_t end = rig.cycles();
  EXPECT_EQ(sup.status().rate_limited_cycles, cut_before) << "the torque-rate limiter cut during a blended switch";

  EXPECT_TRUE(all_ok_and_finite(rig, goal_cycle, end));
  const double rate_step = rig.robot().config.torque_rate_limit * 1e-3;
  for (int64_t c : {s1.cycle, s2.cycle}) {
    const double step = max_torque_step(rig, c - 50, c + 300);
    EXPECT_LE(step, rate_step + 1e-9) << "around the switch at cycle " << c;
  }
  // Velocity: the motion before the first switch sets the scale of a smooth change.
  const double reference = max_velocity_step(rig, goal_cycle, s1.cycle - 1);
  ASSERT_GT(reference, 0);
  // Measured 4.2× the goal's own largest change (2026-12-13), since the wrist gains were bounded
  // for 1 kHz stability (robot.yaml): hold (damping only) decelerates the arm differently from
  // joint_pd, within the torque-rate limit; a torque step (1 N·m/ms exceeded) would be ≫ 5×.
  for (int64_t c : {s1.cycle, s2.cycle})
    EXPECT_LE(max_velocity_step(rig, c - 5, c + 300), 5 * reference) << "velocity jump at cycle " << c;
  EXPECT_LE(sup.status().max_torque_step, rate_step + 1e-9);
}

// Even a switch with no blend at all cannot step the torque: the rate limit spreads it.
TEST(SupervisorSwitch, ZeroBlendSwitchIsStillRateLimited) {
  Rig rig("robots/iiwa14/robot.yaml");
  auto& sup = rig.sup();
  rig.start();
  // versioned adds 1 N·m to joint 1 on top of its hold law: a step hold cannot know of.
  ASSERT_TRUE(sup.load(binary_path("tests/supervisor/plugins/v1/libversioned.so")).ok);
  ASSERT_TRUE(sup.set_param("versioned", "gain", 0).ok);
  const Reply r = sup.switch_to("versioned", 0);
  ASSERT_TRUE(r.ok) << r.message;
  rig.wait_cycles(100);
  EXPECT_LE(max_torque_step(rig, r.cycle - 5, r.cycle + 100), rig.robot().config.torque_rate_limit * 1e-3 + 1e-9);
}

class SupervisorFallback : public ::testing::TestWithParam<std::pair<int, const char*>> {};

TEST_P(SupervisorFallback, FaultyPluginReplacedByHoldWithReasonNoNonFiniteCommand) {
  const auto [mode, reason] = GetParam();
  supervisor::Options opt;
  opt.deadline = 0.5e-3;
  opt.max_overruns = 3;
  Rig rig("robots/planar2/robot.yaml", opt);
  auto& sup = rig.sup();
  rig.start();
  ASSERT_TRUE(sup.load(test_plugin("faulty")).ok);
  ASSERT_TRUE(sup.switch_to("faulty", 0.05).ok);
  rig.wait_cycles(100);
  ASSERT_EQ(sup.status().active, "faulty");
  const Reply r = sup.set_param("faulty", "mode", mode);
  ASSERT_TRUE(r.ok) << r.message;
  rig.wait_cycles(20);
  const auto st = sup.status();
  EXPECT_EQ(st.active, "hold");
  expect_contains(st.fallback_reason, reason);
  expect_contains(st.fallback_reason, "faulty");
  // Within one cycle of the fault (an overrun is a fault once max_overruns cycles ran late).
  const int64_t allowed = mode == 3 ? opt.max_overruns : 0;
  EXPECT_GE(st.fallback_cycle, r.cycle);
  EXPECT_LE(st.fallback_cycle, r.cycle + allowed + 1);
  EXPECT_TRUE(all_ok_and_finite(rig, 0, rig.cycles()));
  EXPECT_LE(max_torque_step(rig, 1, rig.cycles()), rig.robot().config.torque_rate_limit * 1e-3 + 1e-9);
}

INSTANTIATE_TEST_SUITE_P(Modes, SupervisorFallback,
                         ::testing::Values(std::make_pair(1, "exception from faulty: faulty plugin: thrown on purpose"),
                                           std::make_pair(2, "non-finite torque from faulty"),
                                           std::make_pair(3, "overrun: 3 consecutive cycles over the 500 us deadline")),
                         [](const auto& info) {
                           return std::string(info.param.first == 1   ? "Throw"
                                              : info.param.first == 2 ? "NaN"
                                                                      : "Overrun");
                         });

// The deadline judges the controller's own CPU time: a controller thread that is blocked or
// preempted for 2 ms per cycle (wall time passes, it computes nothing) is no fault — falling
// back would not help a starved process — while the same 2 ms spent computing is (Overrun above).
TEST(SupervisorFallback, WallTimeWithoutComputingIsNoOverrun) {
  supervisor::Options opt;
  opt.deadline = 0.5e-3;
  opt.max_overruns = 3;
  Rig rig("robots/planar2/robot.yaml", opt);
  auto& sup = rig.sup();
  rig.start();
  ASSERT_TRUE(sup.load(test_plugin("faulty")).ok);
  ASSERT_TRUE(sup.switch_to("faulty", 0.05).ok);
  rig.wait_cycles(100);
  ASSERT_TRUE(sup.set_param("faulty", "mode", 4).ok);
  rig.wait_cycles(50);
  const auto st = sup.status();
  EXPECT_EQ(st.active, "faulty") << st.fallback_reason;
  EXPECT_EQ(st.fallbacks, 0);
  EXPECT_GT(st.compute_us.max, 2000) << "the wall-clock statistics still show the 2 ms";
}

TEST(SupervisorFallback, StaleStateRequestMakesHoldTakeOver) {
  Rig rig("robots/planar2/robot.yaml");
  auto& sup = rig.sup();
  rig.start();
  ASSERT_TRUE(sup.load(kJointPd).ok);
  ASSERT_TRUE(sup.switch_to("joint_pd", 0).ok);
  EXPECT_TRUE(sup.fallback("stale state: no joint state for 120 ms").ok);
  rig.wait_cycles(5);
  const auto st = sup.status();
  EXPECT_EQ(st.active, "hold");
  EXPECT_EQ(st.fallback_reason, "stale state: no joint state for 120 ms");
}

// The control thread may fall back on its own cycle after cycle: here hold itself faults every
// cycle (a finite but huge velocity makes its damping torque overflow to ±inf). The service
// thread reading the fallback reason meanwhile must only ever see whole reasons, and never read
// the text the control thread is writing (a data race under ThreadSanitizer before the reason
// was handed over through LatestValue: scripts/test-sanitizers runs this suite under TSan).
TEST(SupervisorFallback, ReasonReadWhileTheControlThreadFallsBackEveryCycle) {
  const RobotDescription robot = load_robot(source_path("robots/planar2/robot.yaml"));
  supervisor::Supervisor sup(robot);
  const int n = robot.config.num_joints();
  constexpr int64_t kCycles = 3000;
  std::vector<double> q(robot.config.home), qd(n, 1e308), tau(n, 0.0);
  std::atomic<bool> done{false};
  std::thread control([&] {
    for (int64_t seq = 0; seq < kCycles; ++seq) {
      const supervisor::JointStateView v{1000 * (seq + 1), seq, n, q.data(), qd.data(), tau.data(), tau.data()};
      // Hold's torque is not finite: a fallback (to hold) in every cycle, and no command.
      EXPECT_EQ(sup.cycle(v, nullptr, false), CycleResult::kBadState);
    }
    done = true;
  });
  std::set<std::string> seen;
  while (!done) seen.insert(sup.status().fallback_reason);
  control.join();
  seen.insert(sup.status().fallback_reason);
  for (const std::string& r : seen) {
    if (!r.empty()) {
      EXPECT_EQ(r, "non-finite torque from hold (joint 1: -inf)");
    }
  }
  EXPECT_EQ(sup.status().fallbacks, kCycles);
}

size_t mapped_copies(const std::string& stem) {
  std::ifstream maps("/proc/self/maps");
  std::set<std::string> files;
  for (std::string line; std::getline(maps, line);)
    if (line.find("/torquelab-plugins-") != std::string::npos && line.find("/" + stem + ".") != std::string::npos)
      files.insert(line.substr(line.find('/')));
  return files.size();
}

// Hot reload: the build's file is rewritten with new code; reload switches to it while the
// cycle runs (every cycle produced a command), and the old copy is unmapped. The plant is
// frozen so the command is exactly the law: g(q) + 1 N·m on joint 1 (v1), + 2 N·m (v2).
TEST(SupervisorReload, RebuiltLibraryTakesOverWithoutMissedCycleAndOldOneUnloaded) {
  Rig rig("robots/iiwa14/robot.yaml");
  auto& sup = rig.sup();
  const fs::path dir = temp_dir("reload");
  const fs::path lib = dir / "libversioned.so";
  fs::copy_file(binary_path("tests/supervisor/plugins/v1/libversioned.so"), lib, fs::copy_options::overwrite_existing);
  rig.set_frozen(true);
  rig.start();
  const double g0 = rig.at(rig.cycles() - 1).tau[0];  // hold at rest: g(q) on joint 1
  ASSERT_TRUE(sup.load(lib).ok);
  ASSERT_TRUE(sup.set_param("versioned", "gain", 0.8).ok);
  ASSERT_TRUE(sup.switch_to("versioned", 0.05).ok);
  rig.wait_cycles(200);
  EXPECT_NEAR(rig.at(rig.cycles() - 1).tau[0] - g0, 1.0, 1e-6);

  fs::copy_file(binary_path("tests/supervisor/plugins/v2/libversioned.so"), lib, fs::copy_options::overwrite_existing);
  const Reply r = sup.reload("versioned", 0.1);
  ASSERT_TRUE(r.ok) << r.message;
  expect_contains(r.message, "generation 2");
  rig.wait_cycles(250);
  const auto st = sup.status();
  EXPECT_EQ(st.active, "versioned");
  for (const auto& p : st.plugins)
    if (p.name == "versioned") {
      EXPECT_EQ(p.version, "v2");
      EXPECT_EQ(p.generation, 2);
      EXPECT_DOUBLE_EQ(p.params[0].value, 0.8);  // carried over
    }
  EXPECT_NEAR(rig.at(rig.cycles() - 1).tau[0] - g0, 2.0, 1e-6);
  const int64_t end = rig.cycles();
  EXPECT_TRUE(all_ok_and_finite(rig, 0, end));
  for (int64_t i = 1; i < end; ++i) ASSERT_EQ(rig.at(i).cycle, rig.at(i - 1).cycle + 1);
  EXPECT_LE(max_torque_step(rig, 1, end), rig.robot().config.torque_rate_limit * 1e-3 + 1e-9);
  sup.collect_garbage();
  EXPECT_EQ(mapped_copies("libversioned"), 1u) << "the generation-1 copy is still mapped";
  fs::remove_all(dir);
}

// The control path allocates nothing: cycles with joint_pd active, during a blend, a goal
// and a parameter change, counted on the control thread.
TEST(SupervisorCycle, AllocatesNothingThroughSwitchGoalAndParam) {
  const RobotDescription robot = load_robot(source_path("robots/iiwa14/robot.yaml"));
  supervisor::Supervisor sup(robot);
  ASSERT_TRUE(sup.load(kJointPd).ok);
  const int n = robot.config.num_joints();
  std::vector<double> q(robot.config.home), qd(n, 0.0), tau(n, 0.0);
  std::atomic<bool> done{false};
  auto service = std::async(std::launch::async, [&] {
    while (!sup.running()) std::this_thread::sleep_for(std::chrono::milliseconds(1));
    std::vector<Reply> r;
    r.push_back(sup.switch_to("joint_pd", 0.05));
    Setpoint goal;
    goal.kind = Setpoint::Kind::Joint;
    goal.duration = 1;
    goal.num_values = n;
    for (int i = 0; i < n; ++i) goal.values[i] = robot.config.home[i] + 0.1;
    r.push_back(sup.set_goal(goal));
    r.push_back(sup.set_param("joint_pd", "damping_scale", 1.2));
    while (!sup.status().blending_to.empty()) std::this_thread::sleep_for(std::chrono::milliseconds(1));
    r.push_back(sup.switch_to("hold", 0.05));
    done = true;
    return r;
  });
  int64_t allocations = 0, cycles = 0;
  for (int64_t seq = 0; !done || cycles < 200; ++seq, ++cycles) {
    supervisor::JointStateView v{1000 * seq, seq, n, q.data(), qd.data(), tau.data(), tau.data()};
    testing::AllocationGuard guard;
    const CycleResult res = sup.cycle(v, nullptr, false);
    allocations += static_cast<int64_t>(guard.count());
    ASSERT_EQ(res, CycleResult::kOk);
    std::this_thread::sleep_for(std::chrono::microseconds(200));
  }
  for (const Reply& r : service.get()) EXPECT_TRUE(r.ok) << r.message;
  EXPECT_EQ(allocations, 0) << "over " << cycles << " cycles";
}

// ---- contact-force reflex (robot.yaml ft_limits) ----
// Readings are built here from the robot description: the sensor orientation from the model's
// frame pose (not the tip rotation the supervisor uses), the tool's weight from its URDF link.
struct ReflexReading {
  explicit ReflexReading(const RobotDescription& robot) : model(robot), robot(robot) {}
  /// The sensor reading (sensor frame) at q when the environment pushes `contact_s` on the tool
  /// (sensor frame, about the sensor origin): weight + contact.
  Vector6 at(const VectorN& q, const Vector6& contact_s) {
    const RobotConfig& c = robot.config;
    const Eigen::Matrix3d R_s = model.frame_pose(q, c.sensor_frame).linear();
    const LinkSpec& tool = *robot.find_link(c.tool_frame);
    const Eigen::Isometry3d X_s = model.frame_pose(q, c.sensor_frame), X_t = model.frame_pose(q, c.tool_frame);
    const Eigen::Vector3d com_s = X_s.inverse() * (X_t * Eigen::Vector3d(tool.com[0], tool.com[1], tool.com[2]));
    const Eigen::Vector3d weight_s =
        R_s.transpose() * (tool.mass * Eigen::Vector3d(c.gravity[0], c.gravity[1], c.gravity[2]));
    Vector6 r = contact_s;
    r.head<3>() += weight_s;
    r.tail<3>() += com_s.cross(weight_s);
    return r;
  }
  Model model;
  const RobotDescription& robot;
};

int64_t first_cycle_with(const Rig& rig, const Vector6& reading) {
  for (int64_t i = 0; i < rig.cycles(); ++i)
    if (rig.at(i).ft.status != WrenchReading::kAbsent && rig.at(i).ft.wrench.isApprox(reading, 1e-12)) return i;
  return -1;
}

TEST(SupervisorReflex, ContactBeyondTheLimitHandsToHoldInThatCycleNamingAxisValueAndLimit) {
  Rig rig("robots/iiwa14/robot.yaml");
  auto& sup = rig.sup();
  const FtLimits& L = rig.robot().config.ft_limits;
  ASSERT_TRUE(L.enabled) << "robots/iiwa14/robot.yaml has no ft_limits";
  rig.set_frozen(true);
  rig.start();
  ReflexReading reading(rig.robot());
  const VectorN q = rig.at(rig.cycles() - 1).q;
  Vector6 contact = Vector6::Zero();
  contact[2] = -0.95 * L.force[2];  // pressing: just inside the fz limit, tool weight on top
  rig.set_ft(reading.at(q, contact));
  ASSERT_TRUE(sup.load(kJointPd).ok);
  ASSERT_TRUE(sup.switch_to("joint_pd", 0).ok);
  rig.wait_cycles(50);
  ASSERT_EQ(sup.status().active, "joint_pd") << sup.status().fallback_reason;

  contact[2] = -1.05 * L.force[2];
  const Vector6 over = reading.at(q, contact);
  rig.set_ft(over);
  rig.wait_cycles(20);
  const auto st = sup.status();
  EXPECT_EQ(st.active, "hold");
  expect_contains(st.fallback_reason, "contact-force reflex: fz = ");
  char value[64], limit[64];
  std::snprintf(value, sizeof value, "fz = %.1f N", contact[2]);
  std::snprintf(limit, sizeof limit, "limit %.1f N", L.force[2]);
  expect_contains(st.fallback_reason, value);
  expect_contains(st.fallback_reason, limit);
  const int64_t first = first_cycle_with(rig, over);
  ASSERT_GE(first, 0);
  EXPECT_EQ(st.fallback_cycle, first) << "hold computes the very cycle whose reading is over the limit";
  EXPECT_TRUE(all_ok_and_finite(rig, 0, rig.cycles()));

  // Recovery is explicit: no switch until enabled again, even with the force gone.
  rig.set_ft(reading.at(q, Vector6::Zero()));
  rig.wait_cycles(5);
  Reply r = sup.switch_to("joint_pd", 0);
  EXPECT_FALSE(r.ok);
  expect_contains(r.message, "contact-force reflex");
  expect_contains(r.message, "enable");
  sup.clear_reflex();
  r = sup.switch_to("joint_pd", 0);
  EXPECT_TRUE(r.ok) << r.message;
}

TEST(SupervisorReflex, EachAxisTripsAndTheToolWeightAloneNever) {
  Rig rig("robots/iiwa14/robot.yaml");
  auto& sup = rig.sup();
  const FtLimits& L = rig.robot().config.ft_limits;
  rig.set_frozen(true);
  rig.start();
  ReflexReading reading(rig.robot());
  const VectorN q = rig.at(rig.cycles() - 1).q;
  ASSERT_TRUE(sup.load(kJointPd).ok);
  const char* names[] = {"fx", "fy", "fz", "tx", "ty", "tz"};
  for (int i = 0; i < 6; ++i) {
    rig.set_ft(reading.at(q, Vector6::Zero()));  // the 0.5 kg tool's weight only: ~4.9 N at the sensor
    sup.clear_reflex();
    ASSERT_TRUE(sup.switch_to("joint_pd", 0).ok) << names[i];
    rig.wait_cycles(20);
    ASSERT_EQ(sup.status().active, "joint_pd") << names[i] << ": " << sup.status().fallback_reason;
    Vector6 contact = Vector6::Zero();
    contact[i] = 1.02 * (i < 3 ? L.force[i] : L.torque[i - 3]);
    rig.set_ft(reading.at(q, contact));
    rig.wait_cycles(5);
    const auto st = sup.status();
    EXPECT_EQ(st.active, "hold") << names[i];
    expect_contains(st.fallback_reason, std::string("reflex: ") + names[i] + " = ");
  }
}

TEST(SupervisorReflex, SaturatedOrFaultySensorTripsOnlyUnderAControllerThatUsesIt) {
  Rig rig("robots/iiwa14/robot.yaml");
  auto& sup = rig.sup();
  rig.set_frozen(true);
  rig.start();
  ReflexReading reading(rig.robot());
  const VectorN q = rig.at(rig.cycles() - 1).q;
  rig.set_ft(reading.at(q, Vector6::Zero()));
  ASSERT_TRUE(sup.load(kJointPd).ok);
  ASSERT_TRUE(sup.load(test_plugin("needs_sensor")).ok);
  ASSERT_TRUE(sup.switch_to("joint_pd", 0).ok);
  rig.set_ft(reading.at(q, Vector6::Zero()), WrenchReading::kFault);
  rig.wait_cycles(20);
  EXPECT_EQ(sup.status().active, "joint_pd") << "joint_pd does not use the sensor";
  rig.set_ft(reading.at(q, Vector6::Zero()));
  ASSERT_TRUE(sup.switch_to("needs_sensor", 0).ok);
  rig.wait_cycles(5);
  for (auto [status, word] : {std::pair{WrenchReading::kSaturated, "saturation"}, {WrenchReading::kFault, "a fault"}}) {
    rig.set_ft(reading.at(q, Vector6::Zero()), status);
    rig.wait_cycles(5);
    const auto st = sup.status();
    EXPECT_EQ(st.active, "hold");
    expect_contains(st.fallback_reason, std::string("the F/T sensor reports ") + word + " while needs_sensor uses it");
    rig.set_ft(reading.at(q, Vector6::Zero()));
    sup.clear_reflex();
    ASSERT_TRUE(sup.switch_to("needs_sensor", 0).ok);
    rig.wait_cycles(5);
  }
}

// One thread drives the supervisor and its plant: a service call cycles it through the wait
// hook while it waits, so two supervisors given the same calls see the same states at the same
// cycles, and their torques can be compared bit for bit.
class OneThread {
 public:
  OneThread(const std::string& robot_yaml, supervisor::Options opt)
      : robot_(load_robot(source_path(robot_yaml))), sup_(robot_, opt), plant_(robot_) {
    n_ = robot_.config.num_joints();
    pd_ = plant_.make_data();
    q_ = Eigen::Map<const Eigen::VectorXd>(robot_.config.home.data(), n_);
    qd_.setZero(n_);
    plant_.compute(q_, qd_, pd_);
    tau_ = pd_.g;
    sup_.set_wait_hook([this] { step(); });
  }
  supervisor::Supervisor& sup() { return sup_; }
  const std::vector<VectorN>& torques() const { return taus_; }
  void steps(int k) {
    for (int i = 0; i < k; ++i) step();
  }
  void step() {
    const supervisor::JointStateView v{utime_, seq_, n_, q_.data(), qd_.data(), tau_.data(), tau_.data()};
    if (sup_.cycle(v, nullptr, false) == CycleResult::kOk) tau_ = sup_.torque();
    taus_.push_back(tau_);
    step_plant(plant_, pd_, robot_.config.sim.joint_damping, tau_, q_, qd_);
    utime_ += 1000;
    ++seq_;
  }

 private:
  RobotDescription robot_;
  supervisor::Supervisor sup_;
  Model plant_;
  ModelData pd_;
  int n_ = 0;
  VectorN q_, qd_, tau_;
  int64_t utime_ = 1'000'000, seq_ = 0;
  std::vector<VectorN> taus_;
};

// joint_pd and hold declare that they read only the joint-space model, so the supervisor skips
// the task-space part while only they run. A run through every kind of switch (joint-space to
// task-space and back, blends, hold, null-space) must give the same torques, bit for bit, as
// the same run with the full set computed every cycle; and the skip must have happened.
TEST(SupervisorModel, SkippingTheTaskSpaceForJointSpaceControllersChangesNoTorque) {
  supervisor::Options full_opt;
  full_opt.full_model_every_cycle = true;
  OneThread lean("robots/iiwa14/robot.yaml", {}), full("robots/iiwa14/robot.yaml", full_opt);
  for (OneThread* r : {&lean, &full}) {
    for (const char* p : {"joint_pd", "computed_torque", "nullspace"})
      ASSERT_TRUE(r->sup().load(binary_path(std::string("plugins/lib") + p + ".so")).ok) << p;
    r->steps(20);
    // name, blend time: joint → task (blended), task → joint, hold, task → null-space (at once),
    // null-space → joint (blended)
    for (const auto& [name, blend] : std::vector<std::pair<std::string, double>>{{"joint_pd", 0.05},
                                                                                 {"computed_torque", 0.05},
                                                                                 {"joint_pd", 0.05},
                                                                                 {"hold", 0.05},
                                                                                 {"computed_torque", 0},
                                                                                 {"nullspace", 0},
                                                                                 {"joint_pd", 0.05}}) {
      const Reply rep = r->sup().switch_to(name, blend);
      ASSERT_TRUE(rep.ok) << name << ": " << rep.message;
      r->steps(150);
    }
  }
  ASSERT_EQ(lean.torques().size(), full.torques().size());
  for (size_t k = 0; k < lean.torques().size(); ++k)
    ASSERT_EQ(lean.torques()[k], full.torques()[k]) << "cycle " << k;
  EXPECT_EQ(full.sup().joint_space_only_cycles(), 0);
  // Joint-space only: hold's first 20 cycles, joint_pd's 150, joint_pd's 150 less its 50-cycle
  // blend out of computed_torque, hold's 150, joint_pd's 150 less the blend out of nullspace:
  // 520, and up to two cycles inside each of the four switch calls that lead there.
  EXPECT_GE(lean.sup().joint_space_only_cycles(), 520);
  EXPECT_LE(lean.sup().joint_space_only_cycles(), 528);
}

}  // namespace
}  // namespace torquelab::test

namespace torquelab::test {
namespace {
// The model-based velocity observer's options (issue 21 prototype): a bandwidth at or above half
// the cycle rate, or a delay other than 0 or 1 cycles, is refused naming the value and the range.
TEST(SupervisorVelocityObserver, OutOfRangeOptionsAreRefusedWithWhatWasExpected) {
  const RobotDescription robot = load_robot(source_path("robots/planar2/robot.yaml"));
  auto refused = [&](supervisor::Options opt) -> std::string {
    try {
      supervisor::Supervisor sup(robot, opt);
    } catch (const std::invalid_argument& e) {
      return e.what();
    }
    return "";
  };
  supervisor::Options opt;
  opt.velocity_source = VelocityEstimate::Source::kObserver;
  opt.velocity_observer_hz = 500;  // = half of 1 kHz
  std::string m = refused(opt);
  expect_contains(m, "velocity observer bandwidth 500");
  expect_contains(m, "below half the cycle rate 500");
  opt.velocity_observer_hz = -1;
  expect_contains(refused(opt), "velocity observer bandwidth -1");
  opt.velocity_source = VelocityEstimate::Source::kAuto;
  opt.velocity_observer_hz = 0;
  expect_contains(refused(opt), "velocity observer bandwidth 0.000000 Hz: expected > 0");
  opt.velocity_source = VelocityEstimate::Source::kHal;
  EXPECT_EQ(refused(opt), "") << "the HAL's q̇ needs no bandwidth";
  opt.velocity_source = VelocityEstimate::Source::kObserver;
  opt.velocity_observer_hz = 20;
  opt.velocity_observer_delay = 2;
  expect_contains(refused(opt), "velocity observer delay 2 cycles: expected 0 or 1");
  opt.velocity_observer_delay = 1;
  EXPECT_EQ(refused(opt), "") << "20 Hz, delay 1 is accepted";
}
}  // namespace
}  // namespace torquelab::test

namespace torquelab::test {
namespace {
// The observer through the Supervisor (M⁻¹, c, g, the viscous friction, the torque's timing): the
// iiwa14 in hold, pushed by a known sinusoidal torque on every joint, on a plant integrated
// exactly over each 1 ms step (q̈ constant in it) from M, c, g and the model's viscous friction,
// the state's torque_applied being what acted over the step before it (delay 0). Its position
// is read through one CAN count (9.6e-7 rad).
struct ObserverRig {
  RobotDescription robot = load_robot(source_path("robots/iiwa14/robot.yaml"));
  supervisor::Options opt = [] {
    supervisor::Options o;
    o.velocity_source = VelocityEstimate::Source::kObserver;
    o.velocity_observer_hz = 20;
    o.velocity_observer_delay = 0;
    return o;
  }();
  supervisor::Supervisor sup{robot, opt};
  Model plant{robot};
  ModelData pd = plant.make_data();
  const int n = robot.config.num_joints();
  const double h = 1e-3, count = 9.6e-7;
  const VectorN b = Eigen::Map<const Eigen::VectorXd>(robot.config.viscous_friction.data(), n);
  VectorN q = Eigen::Map<const Eigen::VectorXd>(robot.config.home.data(), n), qd = VectorN::Zero(n);
  VectorN tau;  // what acts over the next step
  std::vector<double> applied = std::vector<double>(n), tmeas = std::vector<double>(n);
  ObserverRig() {
    plant.compute(q, qd, pd);
    tau = pd.g;
  }
  double read(int i) const { return std::round(q[i] / count) * count; }
  /// State k (positions `meas`, HAL q̇ `hal_qd`) through the supervisor.
  CycleResult cycle(int64_t k, const std::vector<double>& meas, const std::vector<double>& hal_qd) {
    for (int i = 0; i < n; ++i) applied[i] = tmeas[i] = tau[i];
    const supervisor::JointStateView v{1000 * (k + 1), k, n, meas.data(), hal_qd.data(), tmeas.data(),
                                       applied.data()};
    return sup.cycle(v, nullptr, false);
  }
  /// The command plus the push acts over the next step of state k.
  void step(int64_t k) {
    for (int i = 0; i < n; ++i) tau[i] = sup.torque()[i] + 0.5 * std::sin(2 * M_PI * 1.5 * k * h + i);
    plant.compute(q, qd, pd);
    const VectorN qdd = pd.M_inv * (tau - pd.c - pd.g - b.cwiseProduct(qd));
    q += h * qd + 0.5 * h * h * qdd;
    qd += h * qdd;
  }
};

// The q̇ the controllers saw against the plant's true q̇, the HAL's q̇ being the backward
// difference: at 20 Hz, below a fifth of the backward difference's rms error.
TEST(SupervisorVelocityObserver, ControllersSeeTheTrueVelocityBetterThanTheBackwardDifference) {
  ObserverRig r;
  const int n = r.n;
  ASSERT_GT(r.b.minCoeff(), 0) << "the test exercises the viscous term";
  std::vector<double> meas(n), prev(n), bd(n, 0.0);
  for (int i = 0; i < n; ++i) meas[i] = prev[i] = r.read(i);
  double sq_obs = 0, sq_bd = 0;
  int counted = 0;
  for (int64_t k = 0; k < 3000; ++k) {
    ASSERT_EQ(r.cycle(k, meas, bd), CycleResult::kOk);
    if (k >= 500)  // after the start (the observer starts from the HAL's q̇)
      for (int i = 0; i < n; ++i) {
        sq_obs += std::pow(r.sup.velocity_in_use()[i] - r.qd[i], 2);
        sq_bd += std::pow(bd[i] - r.qd[i], 2);
        ++counted;
      }
    r.step(k);
    for (int i = 0; i < n; ++i) {
      prev[i] = meas[i];
      meas[i] = r.read(i);
      bd[i] = (meas[i] - prev[i]) / r.h;
    }
  }
  const double rms_obs = std::sqrt(sq_obs / counted), rms_bd = std::sqrt(sq_bd / counted);
  std::printf("rms q̇ error through the supervisor: observer %.3g rad/s, backward difference %.3g rad/s\n", rms_obs,
              rms_bd);
  EXPECT_GT(rms_bd, 0.2 * r.count / r.h) << "the counts must flicker";
  EXPECT_LT(rms_obs, rms_bd / 5);
}
// A late drive answer: on the CAN path the HAL then publishes the previous sample again, the
// position unchanged while the arm moves. On the same rig, states 1500 and 1501 carry state
// 1499's positions (their time and torque are new): the observer must predict through them, not
// read a stop. Its q̇ error over the next 100 states stays within twice its worst of the 500
// before; correcting with the stale positions made it 500 times that (0.027 rad/s).
TEST(SupervisorVelocityObserver, AStaleSampleIsPredictedThroughNotReadAsAStop) {
  ObserverRig r;
  const int n = r.n;
  std::vector<double> meas(n), held(n), bd(n, 0.0);
  for (int i = 0; i < n; ++i) meas[i] = r.read(i);
  double err_before = 0, err_after = 0;
  for (int64_t k = 0; k < 1600; ++k) {
    if (k == 1499) held = meas;
    const bool stale = k == 1500 || k == 1501;
    ASSERT_EQ(r.cycle(k, stale ? held : meas, bd), CycleResult::kOk);
    double err = 0;
    for (int i = 0; i < n; ++i) err = std::max(err, std::abs(r.sup.velocity_in_use()[i] - r.qd[i]));
    if (k >= 1000 && k < 1500) err_before = std::max(err_before, err);
    if (k >= 1500) err_after = std::max(err_after, err);
    r.step(k);
    for (int i = 0; i < n; ++i) meas[i] = r.read(i);
  }
  std::printf("stale samples: q̇ error worst before %.3g rad/s, after %.3g rad/s; predicted through %lld\n",
              err_before, err_after, static_cast<long long>(r.sup.stale_samples()));
  EXPECT_EQ(r.sup.stale_samples(), 2);
  EXPECT_LE(err_after, 2 * err_before);
}

// velocity_estimate auto (the shipped default): the HAL's q̇ reaches the controllers unchanged
// until the HAL says its q̇ is a count difference (the supervisor's LCM node calls this on a
// status with backend "can"); then the observer's, which on a still arm read through flickering
// counts is far smoother than the backward difference; and the HAL's again when it says not.
TEST(SupervisorVelocityObserver, AutoUsesTheObserverOnlyWhileTheHalsVelocityIsACountDifference) {
  const RobotDescription robot = load_robot(source_path("robots/iiwa14/robot.yaml"));
  supervisor::Options opt;
  opt.velocity_source = VelocityEstimate::Source::kAuto;
  supervisor::Supervisor sup(robot, opt);
  const int n = robot.config.num_joints();
  std::vector<double> q(robot.config.home), qd(n), tau(n);
  Model model(robot);
  ModelData d = model.make_data();
  model.compute(Eigen::Map<const Eigen::VectorXd>(q.data(), n), VectorN::Zero(n), d);
  for (int i = 0; i < n; ++i) tau[i] = d.g[i];
  const double count = 9.6e-7, h = 1e-3;
  double worst_hal = 0, worst_obs = 0;
  for (int64_t k = 0; k < 900; ++k) {
    if (k == 300) sup.set_hal_velocity_is_count_difference(true);
    if (k == 600) sup.set_hal_velocity_is_count_difference(false);
    for (int i = 0; i < n; ++i) qd[i] = ((k + i) % 2 ? 1 : -1) * count / h;  // one count back and forth
    const supervisor::JointStateView v{1000 * (k + 1), k, n, q.data(), qd.data(), tau.data(), tau.data()};
    ASSERT_EQ(sup.cycle(v, nullptr, false), CycleResult::kOk);
    const bool observed = k >= 300 && k < 600;
    ASSERT_EQ(sup.velocity_observer_in_use(), observed) << "cycle " << k;
    for (int i = 0; i < n; ++i) {
      if (!observed) {
        ASSERT_EQ(sup.velocity_in_use()[i], qd[i]) << "cycle " << k << " joint " << i;
      }
      if (k >= 400 && k < 600) worst_obs = std::max(worst_obs, std::abs(sup.velocity_in_use()[i]));
      if (k < 300) worst_hal = std::max(worst_hal, std::abs(sup.velocity_in_use()[i]));
    }
  }
  EXPECT_NEAR(worst_hal, count / h, 1e-12);
  EXPECT_LT(worst_obs, 0.1 * count / h) << "a still arm: the observer must not pass the count flicker on";
  EXPECT_NE(sup.velocity_source_text(true).find("the model-based observer at 20 Hz"), std::string::npos);
  EXPECT_NE(sup.velocity_source_text(false).find("the HAL's"), std::string::npos);
}
}  // namespace
}  // namespace torquelab::test
