// Hybrid force/position control on the table (docs/architecture.md §1): approach, press with 10 N along the
// table normal (base z), slide 20 cm along the surface. Expectations: the contact force from
// the recorded F/T readings with the 0.5 kg tool's weight removed (sensor orientation from the
// test's model — not the plugin's compensation), the goal force, and the straight-line quintic
// path computed here from the goal.
#include <gtest/gtest.h>

#include <cmath>
#include <sstream>
#include <fstream>
#include <filesystem>

#include "controllers/trajectory.h"
#include "controllers/task_space_rig.h"

namespace torquelab::testing {
namespace {

TEST(Hybrid, PressAndSlideOnTheTable) {
  const std::string robot = "iiwa14";
  const double F_goal = 10, slide = 0.20, slide_T = 4.0;  // N, m, s (mean speed 5 cm/s)
  Stack stack(robot_path(robot), 7940);
  ASSERT_TRUE(enable_settled(stack)) << stack.logs();
  // The plugin's shipped parameters: its remedies for a stiff surface (force_mass 10, force_damping
  // 2000, motion_ext_comp 1) are the defaults; LectureLaw... below shows why.
  ASSERT_TRUE(stack.switch_to("hybrid_force_position", 0.05).ok);  // tares the F/T in free air
  stack.run_until(stack.now() + 0.2);
  const TipTrack home = tip_track(robot, {stack.states().back()});
  const Eigen::Quaterniond q(home.R[0]);
  // 1. Position control down to 5 mm above the table (tip sphere r = 1 cm, table z = 0.10 m).
  const Eigen::Vector3d above(home.p[0].x(), home.p[0].y(), 0.10 + 0.01 + 0.005);
  auto r = stack.goal(setpoint_t::POSE, {above.x(), above.y(), above.z(), q.w(), q.x(), q.y(), q.z()}, 0.6);
  ASSERT_TRUE(r.ok) << r.message;
  stack.run_until(stack.now() + 0.8);
  // 2. Press: the tool applies fz = −10 N to the table (mask: z). Approach, contact, ramp.
  const double t_press = stack.now();
  r = stack.goal(setpoint_t::WRENCH, {0, 0, -F_goal, 0, 0, 0}, 0.0, 1 << 2);
  ASSERT_TRUE(r.ok) << r.message;
  stack.run_until(t_press + 1.2);
  // 3. Slide 20 cm along +y on the surface (toward the base, joint 4 would reach its soft limit);
  // z of the goal is ignored (force axis).
  const TipTrack before = tip_track(robot, {stack.states().back()});
  const Eigen::Vector3d p0 = before.p[0], p1 = p0 + Eigen::Vector3d(0, slide, 0);
  r = stack.goal(setpoint_t::POSE, {p1.x(), p1.y(), p1.z(), q.w(), q.x(), q.y(), q.z()}, slide_T);
  ASSERT_TRUE(r.ok) << r.message;
  // The quintic starts at the cycle the goal took effect in (not when it was sent: the lockstep
  // plant keeps stepping while the request travels, more so on a loaded host).
  const double t_slide = r.t;
  ASSERT_GT(t_slide, 0);
  stack.run_until(t_slide + slide_T + 0.5);

  const auto states = stack.states();
  const auto wrenches = stack.wrenches();
  std::map<int64_t, const StateSample*> by_seq;
  for (const auto& s : states) by_seq[s.seq] = &s;
  ContactForce contact(robot);
  EXPECT_NEAR(contact.tool_mass(), 0.5, 1e-9);
  Model model(robot_description(robot));
  ModelData d = model.make_data();
  double sq = 0, min_f = 1e9, max_path = 0, max_free = 0;
  int count = 0;
  std::vector<double> ts, fz, goal, path, tx, tz, tr;
  const double settle = 0.3;  // s after the slide starts (the ramp ended before it)
  for (const auto& w : wrenches) {
    auto it = by_seq.find(w.seq);
    if (it == by_seq.end() || w.t < t_press - 0.2) continue;
    const StateSample& s = *it->second;
    const double f = -contact(s.q, w).z();  // normal force the tool presses down with, N
    model.compute_kinematics(Eigen::Map<const Eigen::VectorXd>(s.q.data(), s.q.size()), VectorN::Zero(s.q.size()), d);
    if (w.t < t_press) max_free = std::max(max_free, std::abs(f));
    double e_path = 0;
    if (w.t >= t_slide) {
      const double u = (w.t - t_slide) / slide_T;
      const Eigen::Vector3d ref = p0 + quintic(u).s * (p1 - p0);
      e_path = (d.tip_position - ref).head<2>().norm();  // motion axes x, y
      min_f = std::min(min_f, f);                        // from the first cycle of the slide: never lifted off
      if (w.t >= t_slide + settle) {
        sq += (f - F_goal) * (f - F_goal);
        ++count;
        max_path = std::max(max_path, e_path);
      }
    }
    ts.push_back(w.t - t_press);
    fz.push_back(f);
    goal.push_back(w.t >= t_press ? F_goal : 0.0);
    path.push_back(e_path * 1e3);
    tx.push_back((d.tip_position.y() - p0.y()) * 1e3);
    tz.push_back((d.tip_position.z() - 0.11) * 1e3);
    tr.push_back(rotation_distance(d.tip_rotation, home.R[0]) * 1e3);
  }
  const double rms = std::sqrt(sq / std::max(count, 1));
  std::printf(
      "hybrid: free-air |F| %.3f N; sliding: force RMS error %.3f N, min force %.2f N, path error max %.3f mm "
      "(%d samples)\n",
      max_free, rms, min_f, max_path * 1e3, count);
  plot("hybrid_force", "hybrid_force_position: normal contact force (tool on table) vs goal", "N",
       {"t since WRENCH goal (s)", "measured (F/T minus tool weight)", "goal"}, {ts, fz, goal});
  plot("hybrid_path", "hybrid_force_position: path error on the motion axes (x, y)", "mm",
       {"t since WRENCH goal (s)", "path error (mm)", "y - y0 (mm)", "z - 0.11 m (mm)", "tilt (mrad)"},
       {ts, path, tx, tz, tr});
  ASSERT_GT(count, 3000);
  EXPECT_LE(max_free, 0.5) << "weight compensation: no contact force before the press";
  EXPECT_LE(rms, 0.5) << "contact-force RMS error while sliding";
  EXPECT_LE(max_path, 1e-3) << "path error on the motion axes";
  EXPECT_GE(min_f, 0.3 * F_goal) << "the force axis must not lift the tool off the table";
  const auto st = stack.supervisor_status();
  EXPECT_EQ(st.active, "hybrid_force_position");
  EXPECT_EQ(st.fallback_reason, "");
}

// The lecture's exact law (lecture_law = 1: m_F = 1, D_F = 0, c_M = 0) on the same press. Its
// claim ẍ_R = F_R − F_ext assumes the loop can follow the contact; on the stiff table (k ≈ 1.8e5
// N/m, a 425 rad/s contact mode at unit apparent mass) a 1 kHz loop with a one-sample F/T lag
// cannot, and the force is no longer near the goal: it chatters (losing contact) and spikes far
// above it, until the contact-force reflex hands the arm to hold.
TEST(Hybrid, LectureLawChattersOnTheStiffTableAndTheReflexStopsIt) {
  const std::string robot = "iiwa14";
  const double F_goal = 10;
  Stack stack(robot_path(robot), 7941);
  ASSERT_TRUE(enable_settled(stack)) << stack.logs();
  ASSERT_TRUE(stack.param("hybrid_force_position", "lecture_law", 1).ok);
  ASSERT_TRUE(stack.switch_to("hybrid_force_position", 0.05).ok);
  stack.run_until(stack.now() + 0.2);
  const TipTrack home = tip_track(robot, {stack.states().back()});
  const Eigen::Quaterniond q(home.R[0]);
  auto r = stack.goal(setpoint_t::POSE, {home.p[0].x(), home.p[0].y(), 0.115, q.w(), q.x(), q.y(), q.z()}, 0.6);
  ASSERT_TRUE(r.ok) << r.message;
  stack.run_until(stack.now() + 0.8);
  const double t_press = stack.now();
  r = stack.goal(setpoint_t::WRENCH, {0, 0, -F_goal, 0, 0, 0}, 0.0, 1 << 2);
  ASSERT_TRUE(r.ok) << r.message;
  stack.run_until(t_press + 2.0);

  double t_contact = -1, max_f = 0, min_f_after = 1e9;
  std::vector<double> ts, fz;
  for (const auto& [t, f] : normal_forces(stack, robot, t_press)) {
    if (t_contact < 0 && f >= 1.0) t_contact = t;
    if (t_contact >= 0) {
      max_f = std::max(max_f, f);
      if (t > t_contact + 0.05) min_f_after = std::min(min_f_after, f);
    }
    ts.push_back(t - t_press);
    fz.push_back(f);
  }
  plot("hybrid_lecture_law", "hybrid_force_position, lecture_law = 1: normal contact force", "N",
       {"t since WRENCH goal (s)", "measured (F/T minus tool weight)"}, {ts, fz});
  const auto st = stack.supervisor_status();
  std::printf("hybrid lecture law: peak %.1f N, min after first contact %.2f N, supervisor: %s\n", max_f, min_f_after,
              st.fallback_reason.c_str());
  ASSERT_GE(t_contact, 0) << "no contact";
  EXPECT_GT(max_f, 3 * F_goal) << "the lecture's law at unit apparent mass overshoots the goal force";
  EXPECT_LT(min_f_after, 0.3 * F_goal) << "and loses contact (chatter)";
  EXPECT_EQ(st.active, "hold");
  EXPECT_NE(st.fallback_reason.find("contact-force reflex"), std::string::npos) << st.fallback_reason;
}

// The hybrid law on a position-only task space (task_axes [x y z] on the 7-joint iiwa14: a 4-D
// null space, orientation free): it presses 10 N on the table as on the six-axis task. The
// robot file is iiwa14's with only task_axes changed.
TEST(Hybrid, PressesOnAPositionOnlyTaskSpace) {
  const std::filesystem::path dir =
      std::filesystem::temp_directory_path() / ("torquelab_xyz_" + std::to_string(getpid()));
  std::filesystem::create_directories(dir);
  {
    std::ifstream in(std::string(TORQUELAB_SOURCE_DIR) + "/robots/iiwa14/robot.yaml");
    std::stringstream text;
    text << in.rdbuf();
    std::string yaml = text.str();
    yaml.replace(yaml.find("urdf: iiwa14.urdf"), 17,
                 std::string("urdf: ") + TORQUELAB_SOURCE_DIR + "/robots/iiwa14/iiwa14.urdf");
    yaml += "\ntask_axes: [0, 1, 2]\n";
    std::ofstream(dir / "robot.yaml") << yaml;
  }
  const std::string robot = (dir / "robot.yaml").string();
  const double F_goal = 10;
  Stack stack(robot, 7942);
  ASSERT_TRUE(enable_settled(stack)) << stack.logs();
  ASSERT_TRUE(stack.switch_to("hybrid_force_position", 0.05).ok);
  stack.run_until(stack.now() + 0.2);
  const TipTrack home = tip_track(robot, {stack.states().back()});
  auto r = stack.goal(setpoint_t::POSE, {home.p[0].x(), home.p[0].y(), 0.115}, 0.6);
  ASSERT_TRUE(r.ok) << r.message;
  stack.run_until(stack.now() + 0.8);
  r = stack.goal(setpoint_t::WRENCH, {0, 0, -F_goal, 0, 0, 0}, 0.0, 1 << 3);
  EXPECT_FALSE(r.ok) << "rx is not a task axis here";
  EXPECT_NE(r.message.find("not a task axis (the task axes: x, y, z)"), std::string::npos) << r.message;
  const double t_press = stack.now();
  r = stack.goal(setpoint_t::WRENCH, {0, 0, -F_goal, 0, 0, 0}, 0.0, 1 << 2);
  ASSERT_TRUE(r.ok) << r.message;
  stack.run_until(t_press + 2.0);
  double t_contact = -1, sq = 0, lo = 1e9, hi = -1e9;
  int count = 0;
  for (const auto& [t, f] : normal_forces(stack, robot, t_press)) {
    if (t_contact < 0 && f >= 1.0) t_contact = t;
    if (t_contact >= 0 && t > t_contact + 0.8) {
      sq += (f - F_goal) * (f - F_goal), ++count;
      lo = std::min(lo, f), hi = std::max(hi, f);
    }
  }
  std::printf("hybrid on task x, y, z: force after the ramp %.2f..%.2f N, RMS error %.3f N (%d samples)\n", lo, hi,
              std::sqrt(sq / std::max(count, 1)), count);
  ASSERT_GT(count, 500);
  EXPECT_LE(std::sqrt(sq / count), 0.5);
  EXPECT_EQ(stack.supervisor_status().fallback_reason, "");
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace torquelab::testing
