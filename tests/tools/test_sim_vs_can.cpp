// The demo tour (experiments/demo.yaml) in lockstep, as `torquelab experiment` runs it:
//  - determinism: two runs of the file give the same joint-state sequence, bit for bit, on the
//    sim backend and on the CAN backend with torquelab-arm-emulator (issue 9, item 2);
//  - sim vs CAN: the same tour on both backends (item 3): the same phases; the largest joint
//    difference over the tour is printed (see the note at SimVsCan below).
// The runs are on the HAL's clock (the runner holds the plant at the HAL's gate while it sends
// each request), so nothing here depends on the host's speed. The logger records over UDP and
// may drop a message under load: sequences are compared on the states both recordings hold
// (at least 90 % of the tour). The HAL watchdog is raised to 1 s: it is wall time, and a loaded
// 2-core host can keep the supervisor from answering within the demo's 60 ms.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <lcm/lcm-cpp.hpp>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "hal/can/master/can_config.h"
#include "lcmtypes/channels.h"
#include "model/model.h"
#include "robots/description/robot.h"
#include "torquelab/joint_state_t.hpp"
#include "torquelab/setpoint_t.hpp"
#include "torquelab/wrench_t.hpp"

namespace torquelab::test {
namespace {
namespace fs = std::filesystem;
const std::string kBin = TORQUELAB_BINARY_DIR;
const std::string kSrc = TORQUELAB_SOURCE_DIR;

struct Phase {
  std::string controller;
  double start = 0, duration = 0, goal_error_mm = -1, force_mean = 0;
  bool has_force = false;
};

// A row of `torquelab summarize`'s torque-smoothness table (tools/torquelab/smoothness.h).
struct Smooth {
  std::string controller;
  long cycles = 0, cut = 0;
  double p99 = 0, above_pct = 0, max = 0, limited_pct = 0, blend = -1;
};

struct Goal {
  int64_t applies_at = -1;  // seq of the first state after it (lockstep: the cycle it takes effect)
  setpoint_t sp;
};

struct Run {
  int rc = 0;
  std::string out;
  std::map<int64_t, joint_state_t> enabled;  // seq → state published while ENABLED
  std::map<int64_t, wrench_t> wrenches;      // seq → F/T reading published with that state
  std::vector<Goal> goals;
  int64_t last_seq = -1;
  std::vector<Phase> phases;   // `torquelab summarize`, in order
  std::vector<Smooth> smooth;  // its smoothness table, in order
  std::string summary;
  std::string stack_log;  // the stack's processes' stderr (NAME.stack.log beside the recording)
};

std::string run_command(const std::string& cmd, int* rc) {
  std::string out;
  FILE* p = ::popen((cmd + " 2>&1").c_str(), "r");
  char buf[512];
  while (std::fgets(buf, sizeof buf, p)) out += buf;
  const int status = ::pclose(p);
  *rc = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return out;
}

/// The recording in `dir`: joint states and the summary's phases.
void read_recording(const fs::path& dir, Run& r) {
  for (const auto& e : fs::directory_iterator(dir)) {
    if (e.path().string().size() > 10 && e.path().string().ends_with(".stack.log")) {
      std::ifstream in(e.path());
      std::stringstream ss;
      ss << in.rdbuf();
      r.stack_log = ss.str();
      continue;
    }
    if (e.path().extension() != ".lcmlog") continue;
    lcm::LogFile log(e.path().string(), "r");
    std::vector<size_t> waiting;  // goals whose first following state is not seen yet
    while (const lcm::LogEvent* ev = log.readNextEvent()) {
      if (ev->channel == channels::setpoint("ARM")) {
        Goal g;
        if (g.sp.decode(ev->data, 0, ev->datalen) != ev->datalen) continue;
        r.goals.push_back(g);
        waiting.push_back(r.goals.size() - 1);
      } else if (ev->channel == channels::ft("ARM")) {
        wrench_t w;
        if (w.decode(ev->data, 0, ev->datalen) == ev->datalen) r.wrenches[w.seq] = w;
      }
      if (ev->channel != channels::joint_state("ARM")) continue;
      joint_state_t m;
      if (m.decode(ev->data, 0, ev->datalen) != ev->datalen) continue;
      r.last_seq = std::max(r.last_seq, m.seq);
      if (m.hal_state == 1) r.enabled[m.seq] = m;  // ENABLED
      for (size_t gi : waiting)
        if (r.goals[gi].applies_at < 0) r.goals[gi].applies_at = m.seq;
      waiting.clear();
    }
    int rc = 0;
    const std::string sum = run_command(
        kBin + "/bin/torquelab summarize " + e.path().string() + " --robot " + kSrc + "/robots/iiwa14/robot.yaml", &rc);
    EXPECT_EQ(rc, 0) << sum;
    // Rows after the header: name, start s, dur s, travel m, goal error (mm or --), …, then the force mean.
    std::istringstream in(sum);
    bool table = false;
    for (std::string line; std::getline(in, line);) {
      if (line.rfind("phase (active)", 0) == 0) {
        table = true;
        continue;
      }
      if (!table) continue;
      if (line.empty()) break;  // the phase table ends; the smoothness table follows
      Phase ph;
      size_t name_end = line[0] == '(' ? line.find(')') + 1 : line.find(' ');
      ph.controller = line.substr(0, name_end);
      std::istringstream row(line.substr(name_end));
      std::string travel, goal, step, at_switch, force;
      row >> ph.start >> ph.duration >> travel >> goal >> step >> at_switch >> force;
      if (goal != "--") ph.goal_error_mm = std::atof(goal.c_str());
      if (force != "--" && !force.empty() && force[0] != '[') {
        ph.force_mean = std::atof(force.c_str());
        ph.has_force = true;
      }
      r.phases.push_back(ph);
    }
    // The smoothness table: name, cycles, p99, > 0.5 %, max, rate-lim %, sup cut, blend max (or --).
    r.summary = sum;
    bool smooth = false;
    for (std::string line; std::getline(in, line);) {
      if (line.rfind("phase (active)", 0) == 0) {
        smooth = true;
        continue;
      }
      if (!smooth || line.empty()) continue;
      Smooth sm;
      size_t name_end = line[0] == '(' ? line.find(')') + 1 : line.find(' ');
      sm.controller = line.substr(0, name_end);
      std::istringstream row(line.substr(name_end));
      std::string blend;
      row >> sm.cycles >> sm.p99 >> sm.above_pct >> sm.max >> sm.limited_pct >> sm.cut >> blend;
      if (blend != "--") sm.blend = std::atof(blend.c_str());
      r.smooth.push_back(sm);
    }
  }
}

Run run_demo(const std::string& backend, int port, const fs::path& dir, const std::string& plant,
             const std::string& file = "experiments/demo.yaml") {
  Run r;
  r.out =
      run_command("cd " + kSrc + " && " + kBin + "/bin/torquelab experiment " + file +
                      " --mode lockstep --no-rt --watchdog-ms 1000 "
                      "--backend " +
 backend + (backend == "can" ? " --emulate" : "") + " --plant " + plant + " --runs " + dir.string() + " --plots " +
                      (dir / "plots").string() + " --lcm-url 'udpm://239.255.76.67:" + std::to_string(port) + "?ttl=0'",
                  &r.rc);
  read_recording(dir, r);
  return r;
}

// sim_a, sim_b, can_a, can_b: the shipped (realistic) plant; sim_ideal, can_ideal: --plant ideal,
// for the comparison of what the bus alone changes.
struct Runs {
  Run sim_a, sim_b, can_a, can_b, sim_ideal, can_ideal;
};

const Runs& runs() {
  static const Runs all = [] {
    Runs r;
    // TORQUELAB_TOUR_RECORDINGS=simA:simB:canA:canB:simIdeal:canIdeal reuses the recording
    // folders (to work on the checks without six new runs).
    if (const char* reuse = std::getenv("TORQUELAB_TOUR_RECORDINGS")) {
      std::vector<std::string> d;
      std::stringstream ss(reuse);
      for (std::string part; std::getline(ss, part, ':');) d.push_back(part);
      if (d.size() == 6) {
        Run* slots[] = {&r.sim_a, &r.sim_b, &r.can_a, &r.can_b, &r.sim_ideal, &r.can_ideal};
        for (size_t i = 0; i < d.size(); ++i) {
          read_recording(d[i], *slots[i]);
          slots[i]->out = "experiment done (recording reused)";
        }
        return r;
      }
    }
    const fs::path d = fs::temp_directory_path() / ("torquelab_tour_" + std::to_string(::getpid()));
    r.sim_a = run_demo("sim", 7891, d / "sim_a", "realistic");
    r.sim_b = run_demo("sim", 7892, d / "sim_b", "realistic");
    r.can_a = run_demo("can", 7893, d / "can_a", "realistic");
    r.can_b = run_demo("can", 7894, d / "can_b", "realistic");
    r.sim_ideal = run_demo("sim", 7895, d / "sim_ideal", "ideal");
    r.can_ideal = run_demo("can", 7896, d / "can_ideal", "ideal");
    fs::remove_all(d);
    return r;
  }();
  return all;
}

void expect_complete(const Run& r, const char* what) {
  ASSERT_EQ(r.rc, 0) << what << ":\n" << r.out;
  EXPECT_NE(r.out.find("experiment done"), std::string::npos) << what;
  EXPECT_EQ(r.out.find("refused"), std::string::npos) << what << ": a step was refused\n" << r.out;
  EXPECT_EQ(r.out.find("watchdog trips 1"), std::string::npos) << what << ": the HAL went to hold\n" << r.out;
  EXPECT_GT(r.last_seq, 19000) << what << ": the tour is 19.5 s of HAL time";
}

/// Same states, bit for bit, on every seq both recordings hold; returns how many were compared.
size_t expect_identical(const Run& a, const Run& b) {
  size_t compared = 0, differing = 0;
  for (const auto& [seq, s] : a.enabled) {
    auto it = b.enabled.find(seq);
    if (it == b.enabled.end()) continue;
    ++compared;
    const joint_state_t& t = it->second;
    const bool same =
        s.utime == t.utime && s.position.size() == t.position.size() &&
        std::memcmp(s.position.data(), t.position.data(), s.position.size() * sizeof(double)) == 0 &&
        std::memcmp(s.velocity.data(), t.velocity.data(), s.velocity.size() * sizeof(double)) == 0 &&
        std::memcmp(s.torque_applied.data(), t.torque_applied.data(), s.torque_applied.size() * sizeof(double)) == 0;
    if (!same && differing++ == 0) ADD_FAILURE() << "first differing joint state: seq " << seq;
  }
  EXPECT_EQ(differing, 0u);
  EXPECT_GE(compared, std::min(a.enabled.size(), b.enabled.size()) * 9 / 10);
  return compared;
}

TEST(LockstepTour, TwoSimRunsGiveBitIdenticalJointStates) {
  const Runs& r = runs();
  expect_complete(r.sim_a, "sim run 1");
  expect_complete(r.sim_b, "sim run 2");
  const size_t n = expect_identical(r.sim_a, r.sim_b);
  std::printf("sim: %zu joint states compared, bit-identical\n", n);
}

TEST(LockstepTour, TwoCanRunsGiveBitIdenticalJointStates) {
  const Runs& r = runs();
  expect_complete(r.can_a, "CAN run 1");
  expect_complete(r.can_b, "CAN run 2");
  const size_t n = expect_identical(r.can_a, r.can_b);
  std::printf("can: %zu joint states compared, bit-identical\n", n);
}

// Sim vs CAN over the whole tour. The CAN path differs from the simulation only by what the bus
// quantises; per joint i, from robots/iiwa14/can.yaml (T = 1 / cycle_hz):
//   c_i = 2π / (encoder_counts_per_rev_i · N_i)    one encoder count at the joint, rad
//   r_i = rated_torque_mNm_i · N_i · η_i / 10^6    one ‰ of the rated torque at the joint, N·m
//   v_i                                             the master's velocity error (can.yaml
//                                                   velocity_estimate, cia402_drive.h), from the
//                                                   rounding of the counts and the formula:
//     backward_difference: c_i / T + a_i T / 2      (half a cycle of lag; a_i the largest |q̈_i|)
//     second_order:        2 c_i / T + j_i T² / 3   (coefficients 3/2, 2, 1/2 on ±c_i/2, and the
//                                                   three-point rule's error; j_i the largest
//                                                   |d³q_i/dt³|)
//     tracking_observer:   c_i ω / e + a_i T ((1 + p)/(1 − p) − 1/2)   (ω = 2π velocity_observer_hz,
//                                                   p = exp(−ω T): rounding through the loop, and
//                                                   its lag under acceleration)
//   — a_i, j_i from the sim's run (finite differences of its exact positions), over the phase at
//   hand for (a).
// and the F/T reading by one gauge count of the board's calibration (1/32 N, read at bring-up).
// The master rounds the torque with error feedback (Cia402Drive::write_torque): the torque
// applied is the commanded one on average, off by at most r_i in any one cycle. A static torque
// error δτ moves a joint held by a stiffness K by δτ / K; CAN adds at most r_i (torque),
// K c_i/2 (position rounding) and D v_i (velocity) to the command. So:
//  (a) joint PD phase (robot.yaml gains K_i, D_i):
//        |Δq_i| ≤ c_i/2 + (r_i + K_i c_i/2 + D_i v_i) / K_i
//  (b) task-space phases (ë + d ė + k e = J M⁻¹ δτ, per position axis a, at each recorded pose):
//        |Δx_a| ≤ Σ_i |J_ai| c_i/2 + [Σ_i |(J M⁻¹)_ai| r_i + k Σ_i |J_ai| c_i/2 + d Σ_i |J_ai| v_i] / k
//      (x, y in the hybrid phases: z is force-controlled there)
//  (c) the self-motion of the 7-joint arm: computed torque and hybrid only damp it
//      (null_damping D_N = 2 N·m·s/rad, no stiffness), so a torque error there integrates:
//      over T_N seconds of such phases |Δq_i| ≤ T_N (r_i + D_N v_i) / D_N, plus (a). This bounds
//      the largest joint difference over the whole tour (tens of mrad: a motion nothing holds
//      may integrate what the bus rounds); measured it is 0.1 mrad with the second-order
//      velocity, 1.2 mrad with the backward difference, whose half-cycle lag the light wrist's
//      self-motion feels at each computed-torque start.
// The summaries must agree: same phases, same start and duration (1 ms), the goal errors by
// (b)'s bound, the mean contact force by one F/T count.
TEST(LockstepTour, SimAndCanDifferOnlyByWhatCanQuantises) {
  const Runs& r = runs();
  expect_complete(r.sim_ideal, "sim run");
  expect_complete(r.can_ideal, "CAN run");
  const RobotDescription robot = load_robot(kSrc + "/robots/iiwa14/robot.yaml");
  const auto can = can::master::load_can_config(kSrc + "/robots/iiwa14/can.yaml");
  const int n = robot.config.num_joints();
  const double T = 1.0 / can.cycle_hz;
  // The largest joint accelerations of the reference (sim) run: second differences of its exact
  // positions over consecutive states; over the whole run, and over the joint PD phase (a).
  std::vector<double> a_max(n, 0.0), a_pd(n, 0.0), j_max(n, 0.0), j_pd(n, 0.0);
  const double t_first = static_cast<double>(r.sim_ideal.enabled.begin()->second.utime) * 1e-6;
  const Phase* pd = nullptr;
  for (const Phase& p : r.sim_ideal.phases)
    if (p.controller == "joint_pd") pd = &p;
  ASSERT_NE(pd, nullptr) << "no joint_pd phase in the summary";
  for (auto it = r.sim_ideal.enabled.begin(); it != r.sim_ideal.enabled.end(); ++it) {
    auto b = std::next(it);
    if (b == r.sim_ideal.enabled.end()) break;
    auto c2 = std::next(b);
    if (c2 == r.sim_ideal.enabled.end()) break;
    if (b->first != it->first + 1 || c2->first != b->first + 1) continue;
    auto c3 = std::next(c2);
    const bool four = c3 != r.sim_ideal.enabled.end() && c3->first == c2->first + 1;
    const double tb = static_cast<double>(b->second.utime) * 1e-6 - t_first;
    const bool in_pd = tb >= pd->start && tb < pd->start + pd->duration;
    for (int i = 0; i < n; ++i) {
      const double q0 = it->second.position[i], q1 = b->second.position[i], q2 = c2->second.position[i];
      const double acc = std::abs(q2 - 2 * q1 + q0) / (T * T);
      a_max[i] = std::max(a_max[i], acc);
      if (in_pd) a_pd[i] = std::max(a_pd[i], acc);
      if (four) {
        const double jerk = std::abs(c3->second.position[i] - 3 * q2 + 3 * q1 - q0) / (T * T * T);
        j_max[i] = std::max(j_max[i], jerk);
        if (in_pd) j_pd[i] = std::max(j_pd[i], jerk);
      }
    }
  }
  std::vector<double> c(n), rq(n), v(n), v_pd(n);
  for (int i = 0; i < n; ++i) {
    const auto& j = can.joints[i];
    c[i] = 2 * M_PI / (j.encoder_counts_per_rev * j.gear_ratio);
    rq[i] = j.rated_torque_mNm * j.gear_ratio * j.efficiency * 1e-6;
    if (can.velocity_estimate == "tracking_observer") {
      // ±c_i/2 of rounding through the observer (the continuous loop's l1 gain from q to v̂,
      // ∫|d/dt ω² t e^{−ωt}| dt = 2ω/e), and its lag under the largest acceleration (the
      // discrete steady state, cia402_drive.h and test_cia402_drive.cpp).
      const double w = 2 * M_PI * can.velocity_observer_hz, p = std::exp(-w * T);
      v[i] = c[i] * w / std::exp(1.0) + a_max[i] * T * ((1 + p) / (1 - p) - 0.5);
      v_pd[i] = c[i] * w / std::exp(1.0) + a_pd[i] * T * ((1 + p) / (1 - p) - 0.5);
    } else if (can.velocity_estimate == "second_order") {
      v[i] = 2 * c[i] / T + j_max[i] * T * T / 3;
      v_pd[i] = 2 * c[i] / T + j_pd[i] * T * T / 3;
    } else {
      v[i] = c[i] / T + a_max[i] * T / 2;
      v_pd[i] = c[i] / T + a_pd[i] * T / 2;
    }
  }
  ASSERT_EQ(r.sim_ideal.phases.size(), r.can_ideal.phases.size());
  for (size_t k = 0; k < r.sim_ideal.phases.size(); ++k) {
    const Phase &a = r.sim_ideal.phases[k], &b = r.can_ideal.phases[k];
    EXPECT_EQ(a.controller, b.controller) << "phase " << k;
    EXPECT_NEAR(a.start, b.start, 0.0011) << a.controller;
    EXPECT_NEAR(a.duration, b.duration, 0.0011) << a.controller;
    EXPECT_EQ(a.has_force, b.has_force) << a.controller;
    if (a.has_force && b.has_force) {
      // The summary's in-contact means are over the samples each recording holds, and the
      // logger may drop some under load (a lift-off transient then moves one mean by a few
      // hundredths of a newton): compare the readings of the same cycles instead. The CAN
      // sensor's force resolution is 1/32 N (robots/iiwa14/can.yaml counts_per_force).
      double diff[3] = {0, 0, 0};
      int common = 0, in_phase = 0;
      for (const auto& [seq, ws] : r.sim_ideal.wrenches) {
        const double t = ws.utime * 1e-6;
        if (t < a.start || t >= a.start + a.duration) continue;
        ++in_phase;
        auto wc = r.can_ideal.wrenches.find(seq);
        if (wc == r.can_ideal.wrenches.end()) continue;
        ++common;
        for (int k = 0; k < 3; ++k) diff[k] += wc->second.force[k] - ws.force[k];
      }
      ASSERT_GT(common, in_phase * 9 / 10) << a.controller << ": too few F/T readings in both recordings";
      for (int k = 0; k < 3; ++k)
        EXPECT_NEAR(diff[k] / common, 0.0, 1.0 / 32) << a.controller << ": mean F/T difference, axis " << k;
      std::printf(
          "sim vs can: %s phase: mean F/T difference (%.4f, %.4f, %.4f) N over %d common cycles; "
          "summary in-contact means %.3f / %.3f N\n",
          a.controller.c_str(), diff[0] / common, diff[1] / common, diff[2] / common, common, a.force_mean,
          b.force_mean);
    }
  }
  auto phase_of = [&](double t) -> const Phase* {
    for (const Phase& p : r.sim_ideal.phases)
      if (t >= p.start && t < p.start + p.duration) return &p;
    return nullptr;
  };
  const double D_N = 2.0;  // computed_torque / hybrid_force_position null_damping default
  double T_N = 0;
  for (const Phase& p : r.sim_ideal.phases)
    if (p.controller == "computed_torque" || p.controller == "hybrid_force_position") T_N += p.duration;

  Model model(robot);
  ModelData d = model.make_data();
  VectorN q(n), qd = VectorN::Zero(n);
  const double k_pos = 100, d_pos = 20;  // task gains (defaults: controllers/task_params.h)
  double worst_pd = 0, worst_pd_ratio = 0, worst_tip_ratio = 0, worst_tip = 0, max_b_tip = 0, worst = 0,
         worst_ratio = 0;
  int worst_joint = 0;
  double worst_t = 0;
  const double t0 = t_first;
  for (const auto& [seq, s] : r.sim_ideal.enabled) {
    auto it = r.can_ideal.enabled.find(seq);
    if (it == r.can_ideal.enabled.end()) continue;
    const joint_state_t& t = it->second;
    const double time = static_cast<double>(s.utime) * 1e-6 - t0;
    const Phase* ph = phase_of(time);
    for (int i = 0; i < n; ++i) {
      const double dq = std::abs(s.position[i] - t.position[i]);
      const double K = robot.config.stiffness[i], D = robot.config.damping[i];
      const double b_pd = c[i] / 2 + (rq[i] + K * c[i] / 2 + D * v_pd[i]) / K;
      const double b_tour = c[i] / 2 + (rq[i] + K * c[i] / 2 + D * v[i]) / K + T_N * (rq[i] + D_N * v[i]) / D_N;
      if (ph && ph->controller == "joint_pd") {
        worst_pd = std::max(worst_pd, dq);
        worst_pd_ratio = std::max(worst_pd_ratio, dq / b_pd);
        EXPECT_LE(dq, b_pd) << "joint " << i + 1 << " at t = " << time << " s (joint PD)";
      }
      if (dq > worst) worst = dq, worst_joint = i + 1, worst_t = time;
      worst_ratio = std::max(worst_ratio, dq / b_tour);
      EXPECT_LE(dq, b_tour) << "joint " << i + 1 << " at t = " << time << " s";
    }
    if (ph && (ph->controller == "computed_torque" || ph->controller == "hybrid_force_position") &&
        time > ph->start + 0.3 && seq % 10 == 0) {  // past the switch's blend; every 10th state
      for (int i = 0; i < n; ++i) q[i] = s.position[i];
      model.compute(q, qd, d);
      const Eigen::MatrixXd JMi = d.J.topRows(3) * d.M_inv;
      Eigen::Vector3d tip_sim = d.tip_position;
      for (int i = 0; i < n; ++i) q[i] = t.position[i];
      model.compute_kinematics(q, qd, d);
      const Eigen::Vector3d dx = (tip_sim - d.tip_position).cwiseAbs();
      for (int a = 0; a < (ph->controller == "hybrid_force_position" ? 2 : 3); ++a) {
        double sum_J_c = 0, sum_JMi_r = 0, sum_J_v = 0;
        for (int i = 0; i < n; ++i) {
          sum_J_c += std::abs(d.J(a, i)) * c[i] / 2;
          sum_JMi_r += std::abs(JMi(a, i)) * rq[i];
          sum_J_v += std::abs(d.J(a, i)) * v[i];
        }
        const double b_tip = sum_J_c + (sum_JMi_r + k_pos * sum_J_c + d_pos * sum_J_v) / k_pos;
        worst_tip = std::max(worst_tip, dx[a]);
        max_b_tip = std::max(max_b_tip, b_tip);
        worst_tip_ratio = std::max(worst_tip_ratio, dx[a] / b_tip);
        EXPECT_LE(dx[a], b_tip) << "tip axis " << a << " at t = " << time << " s (" << ph->controller << ")";
      }
    }
  }
  // Goal errors (the tip at a phase's end against its pose goal): by (b)'s largest bound, plus
  // the summary's print resolution (0.01 mm).
  for (size_t k = 0; k < r.sim_ideal.phases.size(); ++k) {
    const Phase &a = r.sim_ideal.phases[k], &b = r.can_ideal.phases[k];
    if (a.goal_error_mm >= 0 && b.goal_error_mm >= 0) {
      EXPECT_LE(std::abs(a.goal_error_mm - b.goal_error_mm), 1e3 * max_b_tip + 0.01) << a.controller << " goal error";
    }
  }
  std::printf("sim vs can: joint PD phase: largest joint difference %.3e rad (%.0f%% of its bound)\n", worst_pd,
              100 * worst_pd_ratio);
  std::printf(
      "sim vs can: task-space phases: largest tip difference %.3e m (%.0f%% of its bound; bounds up to "
      "%.3e m)\n",
      worst_tip, 100 * worst_tip_ratio, max_b_tip);
  std::printf(
      "sim vs can: whole tour: largest joint difference %.3e rad, joint %d at t = %.3f s (%.0f%% of its "
      "bound; self-motion over %.1f s of null-damped phases)\n",
      worst, worst_joint, worst_t, 100 * worst_ratio, T_N);
  for (int i = 0; i < n; ++i) {
    const double K = robot.config.stiffness[i], D = robot.config.damping[i];
    std::printf("  joint %d: c %.3e rad, r %.3e N m, v %.3e (PD phase %.3e) rad/s: bound (a) %.3e rad, (c) %.3e rad\n",
                i + 1, c[i], rq[i], v[i], v_pd[i], c[i] / 2 + (rq[i] + K * c[i] / 2 + D * v_pd[i]) / K,
                c[i] / 2 + (rq[i] + K * c[i] / 2 + D * v[i]) / K + T_N * (rq[i] + D_N * v[i]) / D_N);
  }
}

// The hybrid press and slide of the tour (10 N on the table, then 20 cm along y in 4 s), over
// CAN as on sim: the contact force the tool applies (F/T reading minus the tool's weight, as
// `torquelab summarize` computes it) within 0.5 N RMS of 10 N while sliding (from 0.3 s into
// the slide to its end), and the path error on the motion axes x, y against the quintic from
// the tip where the slide began (the bound tests/controllers/test_hybrid.cpp holds on sim).
struct Press {
  double rms = 0, max_path = 0;
  int samples = 0;
};
Press hybrid_press(const Run& r) {
  Press out;
  const RobotDescription robot = load_robot(kSrc + "/robots/iiwa14/robot.yaml");
  Model model(robot);
  ModelData d = model.make_data();
  const int n = robot.config.num_joints();
  const VectorN q0 = VectorN::Zero(n), qd = VectorN::Zero(n);
  const Eigen::Matrix3d R_tip_sensor = model.frame_pose(q0, robot.config.tip_frame).linear().transpose() *
                                       model.frame_pose(q0, robot.config.sensor_frame).linear();
  const double m_tool = robot.find_link(robot.config.tool_frame)->mass;
  const Eigen::Vector3d g(robot.config.gravity[0], robot.config.gravity[1], robot.config.gravity[2]);
  // The slide: the pose goal after the WRENCH goal.
  const Goal* slide = nullptr;
  for (size_t k = 0; k + 1 < r.goals.size(); ++k)
    if (r.goals[k].sp.kind == setpoint_t::WRENCH) slide = &r.goals[k + 1];
  if (!slide || slide->applies_at < 0) {
    ADD_FAILURE() << "no slide goal after the WRENCH goal in the recording";
    return out;
  }
  const double T = slide->sp.duration;
  const int64_t k0 = slide->applies_at;
  auto tip = [&](const joint_state_t& s) {
    VectorN q(n);
    for (int i = 0; i < n; ++i) q[i] = s.position[i];
    model.compute_kinematics(q, qd, d);
    return d.tip_position;
  };
  auto it0 = r.enabled.find(k0);
  if (it0 == r.enabled.end()) {
    ADD_FAILURE() << "the state the slide starts at is not in the recording";
    return out;
  }
  const Eigen::Vector3d p0 = tip(it0->second);
  const Eigen::Vector3d p1(slide->sp.values[0], slide->sp.values[1], p0.z());
  double sq = 0;
  for (int64_t k = k0 + 300; k <= k0 + static_cast<int64_t>(T * 1000); ++k) {
    auto s = r.enabled.find(k);
    auto w = r.wrenches.find(k);
    if (s == r.enabled.end() || w == r.wrenches.end()) continue;
    const Eigen::Vector3d p = tip(s->second);
    const Eigen::Matrix3d R = d.tip_rotation * R_tip_sensor;
    const Eigen::Vector3d f_s(w->second.force[0], w->second.force[1], w->second.force[2]);
    const double f = (R * f_s - m_tool * g).z();  // the tool presses down with this, N
    sq += (f - 10.0) * (f - 10.0);
    ++out.samples;
    const double u = static_cast<double>(k - k0) / (T * 1000);
    const double sq5 = u * u * u * (10 - 15 * u + 6 * u * u);  // quintic 0 → 1
    const Eigen::Vector3d ref = p0 + sq5 * (p1 - p0);
    out.max_path = std::max(out.max_path, (p - ref).head<2>().norm());
  }
  out.rms = std::sqrt(sq / std::max(out.samples, 1));
  return out;
}

// On the ideal plant, the sim's bound (tests/controllers/test_hybrid.cpp) over CAN as on sim. On
// the realistic plant (the shipped robot.yaml) the joints' Coulomb friction, which the hybrid law
// does not compensate, and the F/T noise cost accuracy; the tolerance stated for it here (and in
// docs/controllers.md) is what was measured with a margin: force RMS 0.60 N, path 2.1 mm on sim
// and 4.2 mm on CAN (2026-12-21).
TEST(LockstepTour, HybridPressOverCanMeetsTheSimsBound) {
  const Runs& r = runs();
  struct Row {
    const torquelab::test::Run* run;
    const char* what;
    double rms_bound, path_bound;
  };
  const Row rows[] = {{&r.sim_ideal, "ideal sim", 0.5, 1e-3},
                      {&r.can_ideal, "ideal CAN", 0.5, 1e-3},
                      {&r.sim_a, "realistic sim", 0.75, 3e-3},
                      {&r.can_a, "realistic CAN", 0.75, 6e-3}};
  for (const Row& row : rows) {
    expect_complete(*row.run, row.what);
    const Press p = hybrid_press(*row.run);
    std::printf("hybrid press, sliding, %s: force RMS error %.3f N (bound %.2f), path error max %.3f mm (bound %.1f), "
                "%d samples\n",
                row.what, p.rms, row.rms_bound, p.max_path * 1e3, row.path_bound * 1e3, p.samples);
    EXPECT_GT(p.samples, 3000) << row.what;
    EXPECT_LE(p.rms, row.rms_bound) << row.what;
    EXPECT_LE(p.max_path, row.path_bound) << row.what;
  }
}

}  // namespace
}  // namespace torquelab::test

namespace torquelab::test {
namespace {
// Issue 21's smoothness targets: in every phase, the 50 ms after a contact began left out
// (torquelab summarize counts them apart), at most 1 % of the cycles change a joint torque by
// more than 0.5 N·m, p99 of that change ≤ 0.2 N·m, the rate limiter cuts at most 0.5 % of them,
// and no cycle of a cross-fade changes a torque by more than 0.15 N·m. Met on the realistic plant
// (the shipped robot.yaml's: encoder counts, F/T noise and drift, friction, ripple, the drive's
// step and delay) by the simulation and by CAN with the shipped defaults: the HAL's q̇ is the
// backward difference of the counts (24 % of the press's cycles above 0.5 N·m when the
// controllers used it), and the supervisor's velocity_estimate auto gives the controllers the
// model-based observer's instead, which its log must say. The ideal sim meets them too.
void expect_smooth(const Run& r, const char* what, bool assert_targets = true) {
  ASSERT_GE(r.smooth.size(), 5u) << what << ": no smoothness table in\n" << r.summary;
  for (const Smooth& p : r.smooth) {
    if (p.cycles < 100) continue;  // the short hold / not-commanding edges of the run
    std::printf("%s smoothness: %-22s p99 %.3f N·m, above 0.5 N·m %.2f %%, rate-limited %.2f %%, blend max %.3f\n",
                what, p.controller.c_str(), p.p99, p.above_pct, p.limited_pct, p.blend);
    if (!assert_targets) continue;
    EXPECT_LE(p.above_pct, 1.0) << what << ": " << p.controller << " (% of cycles above 0.5 N·m)";
    EXPECT_LE(p.p99, 0.2) << what << ": " << p.controller << " (p99 |Δτ|, N·m)";
    EXPECT_LE(p.limited_pct, 0.5) << what << ": " << p.controller << " (% of cycles rate-limited)";
    if (p.blend >= 0) {
      EXPECT_LE(p.blend, 0.15) << what << ": " << p.controller << " (largest step in its blend)";
    }
  }
}

TEST(LockstepTour, TorqueIsSmoothOnSimAndCan) {
  const Runs& r = runs();
  expect_complete(r.sim_a, "sim run");
  expect_complete(r.can_a, "CAN run");
  expect_smooth(r.sim_a, "sim");
  expect_smooth(r.can_a, "can (shipped defaults)");
  expect_smooth(r.sim_ideal, "ideal sim");
  // Both publish a difference of encoder counts (the realistic sim as the CAN drives do), and the
  // supervisor's auto gives the controllers its observer's q̇ instead; on the ideal sim, the plant's.
  for (const auto* run : {&r.sim_a, &r.can_a}) {
    EXPECT_NE(run->stack_log.find("joint velocity: the model-based observer at 20 Hz (auto: the HAL's q̇ is made "
                                  "from encoder counts)"),
              std::string::npos)
        << run->stack_log;
  }
  EXPECT_NE(r.sim_ideal.stack_log.find("joint velocity: the HAL's (auto: its q̇ is the plant's own)"),
            std::string::npos)
      << r.sim_ideal.stack_log;
}

}  // namespace
}  // namespace torquelab::test
