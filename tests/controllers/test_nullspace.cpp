// Null space (docs/architecture.md §1): with the tip held by `nullspace`, a POSTURE goal moves the elbow
// (iiwa joint 3) by 0.5 rad. With Nᵀ = I − Jᵀ J̄ᵀ the posture torque causes no tip
// acceleration; with the Moore–Penrose projector (the test plugin nullspace_moore_penrose) it does. Expectations:
// the tip pose at the start, recomputed from the recorded joint states with the test's model.
#include <gtest/gtest.h>

#include <cmath>

#include "controllers/moore_penrose_plugin.h"
#include "controllers/task_space_rig.h"

namespace torquelab::testing {
namespace {

// The configuration on the self-motion manifold through q0 with joint `joint` moved by
// `delta`: the other joints solved (Gauss–Newton on the test's own model) for the same tip pose.
std::vector<double> self_motion_target(const std::string& robot, const std::vector<double>& q0, int joint,
                                       double delta) {
  Model model(robot_description(robot));
  ModelData d = model.make_data();
  const int n = static_cast<int>(q0.size());
  VectorN q = Eigen::Map<const Eigen::VectorXd>(q0.data(), n);
  model.compute_kinematics(q, VectorN::Zero(n), d);
  const Eigen::Vector3d p0 = d.tip_position;
  const Eigen::Matrix3d R0 = d.tip_rotation;
  for (int step = 1; step <= 10; ++step) {  // continuation in 10 steps, Newton at each
    q[joint] = q0[joint] + delta * step / 10.0;
    for (int it = 0; it < 20; ++it) {
      model.compute_kinematics(q, VectorN::Zero(n), d);
      Vector6 e;
      e << p0 - d.tip_position, Eigen::AngleAxisd(R0 * d.tip_rotation.transpose()).angle() *
                                    Eigen::AngleAxisd(R0 * d.tip_rotation.transpose()).axis();
      if (e.norm() < 1e-12) break;
      Eigen::MatrixXd Jr(6, n - 1);
      for (int c = 0, k = 0; c < n; ++c)
        if (c != joint) Jr.col(k++) = d.J.col(c);
      const Eigen::VectorXd dq = Jr.colPivHouseholderQr().solve(e);
      for (int c = 0, k = 0; c < n; ++c)
        if (c != joint) q[c] += dq[k++];
    }
  }
  return std::vector<double>(q.data(), q.data() + n);
}

struct Deviation {
  double pos = 0, rot = 0, elbow_moved = 0;
};

Deviation elbow_motion(int port, bool moore_penrose, const std::string& plot_name) {
  const std::string robot = "iiwa14";
  Stack stack(robot_path(robot), port);
  EXPECT_TRUE(enable_settled(stack)) << stack.logs();
  const std::string law = moore_penrose ? load_moore_penrose(stack) : "nullspace";
  EXPECT_TRUE(stack.switch_to(law, 0.05).ok);
  stack.run_until(stack.now() + 0.3);
  const StateSample s0 = stack.states().back();
  const TipTrack start = tip_track(robot, {s0});
  const std::vector<double> q_target = self_motion_target(robot, s0.q, 2, 0.5);
  const double t0 = stack.now();
  const auto r = stack.goal(setpoint_t::POSTURE, q_target, 1.0);
  EXPECT_TRUE(r.ok) << r.message;
  stack.run_until(t0 + 1.5);
  std::vector<StateSample> states;
  // While the HAL applies the law: the Moore–Penrose run may drive a joint into its velocity
  // limit, and what the HAL's hold does afterwards is not the projector's doing.
  for (const auto& s : stack.states())
    if (s.t >= t0 && s.hal_state == hal_status_t::STATE_ENABLED) states.push_back(s);
  const TipTrack tr = tip_track(robot, states);
  Deviation dev;
  std::vector<double> ts, dp, dr, q3;
  for (size_t i = 0; i < states.size(); ++i) {
    const double p = (tr.p[i] - start.p[0]).norm(), a = rotation_distance(tr.R[i], start.R[0]);
    dev.pos = std::max(dev.pos, p);
    dev.rot = std::max(dev.rot, a);
    dev.elbow_moved = std::max(dev.elbow_moved, std::abs(states[i].q[2] - s0.q[2]));
    ts.push_back(states[i].t - t0);
    dp.push_back(p * 1e3);
    dr.push_back(a * 1e3);
    q3.push_back(states[i].q[2] - s0.q[2]);
  }
  if (!moore_penrose) {
    EXPECT_EQ(stack.supervisor_status().fallback_reason, "");
  }
  plot(plot_name,
       std::string("nullspace, ") + (moore_penrose ? "Moore-Penrose" : "dynamically consistent") +
           " projector: tip deviation while the elbow moves 0.5 rad",
       "mm | mrad | rad", {"t (s)", "tip position dev (mm)", "tip rotation dev (mrad)", "joint 3 - start (rad)"},
       {ts, dp, dr, q3});
  return dev;
}

TEST(Nullspace, ElbowMovesWithoutDisturbingTheTip) {
  const Deviation dc = elbow_motion(7930, false, "nullspace_dc");
  const Deviation mp = elbow_motion(7931, true, "nullspace_moore_penrose");
  std::printf(
      "nullspace: N^T tip dev %.3f mm %.4f rad (elbow moved %.3f rad); Moore-Penrose %.3f mm %.4f rad "
      "(elbow %.3f rad)\n",
      dc.pos * 1e3, dc.rot, dc.elbow_moved, mp.pos * 1e3, mp.rot, mp.elbow_moved);
  EXPECT_GE(dc.elbow_moved, 0.45) << "the elbow moved through the null space";
  EXPECT_LE(dc.pos, 1e-3) << "tip position deviation";
  EXPECT_LE(dc.rot, 0.01) << "tip orientation deviation";
  // The lecture's point: the Moore–Penrose projector is not dynamically consistent.
  // Measured while the HAL applied the law: the Moore–Penrose run drives joint 3 into its
  // velocity limit (HAL hold) after ≈ 0.29 rad.
  EXPECT_GE(mp.elbow_moved, 0.2);
  EXPECT_GE(mp.pos + 0.1 * mp.rot, 3 * (dc.pos + 0.1 * dc.rot)) << "Moore-Penrose deviation not clearly larger";
}

}  // namespace
}  // namespace torquelab::testing
