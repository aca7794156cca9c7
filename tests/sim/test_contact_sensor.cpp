// Table contact and the simulated wrist F/T sensor against statics computed from the
// independent Eigen model (sensor pose, Jacobian, g) and the tool's URDF mass.
#include <gtest/gtest.h>

#include <cmath>

#include "sim_test_util.h"

namespace torquelab::sim {
namespace {

using test::robot;

const Eigen::Vector3d kGravity(0, 0, -9.81);

Eigen::Matrix3d rotation(const std::array<double, 9>& R) {
  return Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(R.data());
}
Eigen::Vector3d vec(const std::array<double, 3>& v) { return Eigen::Vector3d(v[0], v[1], v[2]); }

/// Expected sensor wrench (sensor frame, at its origin) for a tool at rest: the tool's
/// weight at its COM plus `contact` (on the tool, base frame) at `contact_point`.
void expected_wrench(Model& model, const RobotDescription& r, const VectorN& q, const Eigen::Vector3d& contact,
                     const Eigen::Vector3d& contact_point, Eigen::Vector3d& f_S, Eigen::Vector3d& m_S) {
  const LinkSpec& tool = *r.find_link(r.config.tool_frame);
  const Eigen::Isometry3d X_GS = model.frame_pose(q, r.config.sensor_frame);
  const Eigen::Isometry3d X_GT = model.frame_pose(q, r.config.tool_frame);
  const Eigen::Vector3d com = X_GT * Eigen::Vector3d(tool.com[0], tool.com[1], tool.com[2]);
  const Eigen::Vector3d weight = tool.mass * kGravity;
  const Eigen::Vector3d f_G = contact + weight;
  const Eigen::Vector3d m_G =
      (contact_point - X_GS.translation()).cross(contact) + (com - X_GS.translation()).cross(weight);
  f_S = X_GS.linear().transpose() * f_G;
  m_S = X_GS.linear().transpose() * m_G;
}

TEST(PlantSensor, FreeAirReadsToolWeightInSensorFrame) {
  // A pose where the sensor frame is tilted w.r.t. the base, so a frame or sign error shows.
  const RobotDescription r = robot("iiwa14");
  Plant plant(r);
  Model model(r);
  ModelData d = model.make_data();
  VectorN q(7);
  q << 0.3, 0.5, 0.0, -1.2, 0.4, 0.8, -0.2;
  const VectorN zero = VectorN::Zero(7);
  plant.reset(q.data(), zero.data());
  ASSERT_FALSE(plant.in_contact());
  // The plant's sensor pose is the model's.
  EXPECT_LT((rotation(plant.sensor_rotation()) - model.frame_pose(q, r.config.sensor_frame).linear()).norm(), 1e-12);

  Eigen::Vector3d f_exp, m_exp;
  expected_wrench(model, r, q, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero(), f_exp, m_exp);
  ASSERT_NEAR(f_exp.norm(), 0.5 * 9.81, 1e-12);
  ASSERT_GT(std::abs(f_exp.x()) + std::abs(f_exp.y()), 1.0) << "pose does not tilt the sensor";

  // Held at rest by τ = g(q): no acceleration, so the sensor sees the weight only.
  for (int k = 0; k < 300; ++k) {
    model.compute(test::true_q(plant), test::true_qd(plant), d);
    plant.set_torque(d.g.data());
    if (k == 0 || k == 299) {
      const WrenchReading w = plant.ft();
      EXPECT_LT((vec(w.force) - f_exp).norm(), 1e-6) << "step " << k;
      EXPECT_LT((vec(w.torque) - m_exp).norm(), 1e-6) << "step " << k;
    }
    plant.step();
  }
}

TEST(PlantSensor, SeesToolInertiaWhenAccelerating) {
  // With the brakes of joints 2..7 on and joint 1 spun up by a torque, the tool's COM has a
  // known tangential acceleration; the sensor must read −m·a on top of the weight.
  const RobotDescription r = robot("iiwa14");
  PlantOptions o;
  o.damping = false;
  o.table = false;
  Plant plant(r, o);
  bool brakes[7] = {false, true, true, true, true, true, true};
  plant.set_brakes(brakes);
  VectorN q(7);
  q << 0.0, 0.6, 0.0, -1.0, 0.0, 0.5, 0.0;
  const VectorN zero = VectorN::Zero(7);
  plant.reset(q.data(), zero.data());
  const double tau[7] = {30, 0, 0, 0, 0, 0, 0};
  plant.set_torque(tau);
  const double I = [&] {  // inertia about the vertical axis: from a probe step
    Plant probe(r, o);
    probe.set_brakes(brakes);
    probe.reset(q.data(), zero.data());
    probe.set_torque(tau);
    probe.step();
    double qs[7], qds[7];
    probe.true_joint_state(qs, qds);
    return 30.0 / (qds[0] / probe.dt());
  }();
  Model model(r);
  const LinkSpec& tool = *r.find_link(r.config.tool_frame);
  const Eigen::Isometry3d X_GT = model.frame_pose(q, r.config.tool_frame);
  const Eigen::Vector3d com = X_GT * Eigen::Vector3d(tool.com[0], tool.com[1], tool.com[2]);
  const double qdd = 30.0 / I;
  const Eigen::Vector3d a = Eigen::Vector3d::UnitZ().cross(com) * qdd;  // at rest: tangential only
  Eigen::Vector3d f_exp, m_unused;
  expected_wrench(model, r, q, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero(), f_exp, m_unused);
  f_exp -= model.frame_pose(q, r.config.sensor_frame).linear().transpose() * (tool.mass * a);
  const WrenchReading w = plant.ft();
  EXPECT_LT((vec(w.force) - f_exp).norm(), 1e-3 * f_exp.norm())
      << "read " << vec(w.force).transpose() << ", expected " << f_exp.transpose();
}

TEST(PlantSensor, NoiseBiasAndTare) {
  RobotDescription r = robot("iiwa14");
  r.config.sim.ft_noise = 0.2;
  r.config.sim.ft_bias = {1.0, -2.0, 0.5, 0.1, 0.0, -0.05};
  PlantOptions o;
  o.table = false;
  Plant plant(r, o);
  bool brakes[7];
  std::fill(brakes, brakes + 7, true);
  plant.set_brakes(brakes);  // held still: the physical reading is constant
  PlantOptions clean = o;
  clean.sensor_noise = false;
  Plant reference(r, clean);
  reference.set_brakes(brakes);
  const WrenchReading w0 = reference.ft();

  const int N = 4000;
  Eigen::Vector3d sum = Eigen::Vector3d::Zero(), sum2 = Eigen::Vector3d::Zero();
  for (int k = 0; k < N; ++k) {
    const WrenchReading w = plant.ft();
    EXPECT_EQ(plant.ft().force, w.force) << "two reads in one step must agree";
    const Eigen::Vector3d e = vec(w.force) - vec(w0.force);
    sum += e;
    sum2 += e.cwiseProduct(e);
    plant.step();
  }
  const Eigen::Vector3d mean = sum / N;
  const Eigen::Vector3d sd = (sum2 / N - mean.cwiseProduct(mean)).cwiseSqrt();
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(mean[i], r.config.sim.ft_bias[i], 4 * 0.2 / std::sqrt(N)) << "axis " << i;
    EXPECT_NEAR(sd[i], 0.2, 0.2 * 0.05) << "axis " << i;
  }
  plant.tare();
  Eigen::Vector3d after = Eigen::Vector3d::Zero();
  for (int k = 0; k < N; ++k) {
    after += vec(plant.ft().force);
    plant.step();
  }
  EXPECT_LT((after / N).norm(), 4 * 0.2 / std::sqrt(N) * std::sqrt(3.0)) << "tare must remove weight and bias";
}

/// Joint configuration with the tip at `target` and the tip frame at rotation `R_target`
/// (Newton on the model's 6×7 Jacobian, minimum-norm steps).
VectorN solve_ik(Model& model, VectorN q, const Eigen::Vector3d& target, const Eigen::Matrix3d& R_target) {
  ModelData d = model.make_data();
  const VectorN zero = VectorN::Zero(q.size());
  for (int it = 0; it < 100; ++it) {
    model.compute_kinematics(q, zero, d);
    Vector6 e;
    e.head<3>() = target - d.tip_position;
    const Eigen::AngleAxisd aa(R_target * d.tip_rotation.transpose());
    e.tail<3>() = aa.angle() * aa.axis();
    if (e.norm() < 1e-12) break;
    const Eigen::MatrixXd J = d.J;
    q += J.transpose() * (J * J.transpose()).ldlt().solve(e);
  }
  return q;
}

TEST(PlantContact, PressingWithJtFReadsForceMinusToolWeight) {
  const RobotDescription r = robot("iiwa14");
  const double r_tip = r.config.sim.tip_radius, z_table = r.config.sim.table.height;
  Plant plant(r);
  Model model(r);
  ModelData d = model.make_data();

  // Tool tilted by 0.3 rad from pointing straight down (home), sphere just touching.
  VectorN q = Eigen::Map<const Eigen::VectorXd>(r.config.home.data(), 7);
  model.compute_kinematics(q, VectorN::Zero(7), d);
  const Eigen::Matrix3d R_target = Eigen::AngleAxisd(0.3, Eigen::Vector3d(1, 1, 0).normalized()) * d.tip_rotation;
  const Eigen::Vector3d p_target(0.55, 0.05, z_table + r_tip);
  q = solve_ik(model, q, p_target, R_target);
  model.compute_kinematics(q, VectorN::Zero(7), d);
  ASSERT_LT((d.tip_position - p_target).norm(), 1e-9);
  const VectorN zero = VectorN::Zero(7);
  plant.reset(q.data(), zero.data());
  EXPECT_LT((vec(plant.tip_position()) - p_target).norm(), 1e-9) << "plant and model disagree on the tip";

  // Constant task force F (the tip pushes down with 20 N): τ = g(q) + J_vᵀ F each step.
  const Eigen::Vector3d F(0, 0, -20.0);
  for (int k = 0; k < 1000; ++k) {  // 1 s
    model.compute(test::true_q(plant), test::true_qd(plant), d);
    const VectorN tau = d.g + d.J.topRows<3>().transpose() * F;
    plant.set_torque(tau.data());
    plant.step();
  }
  ASSERT_TRUE(plant.in_contact());
  EXPECT_LT(test::true_qd(plant).norm(), 1e-3) << "not settled";

  // Table on the tool = −F (static equilibrium of the arm).
  const Eigen::Vector3d contact = vec(plant.contact_force());
  EXPECT_LT((contact + F).norm(), 0.02 * F.norm()) << "contact " << contact.transpose();

  // Sensor = −F + tool weight, in the sensor frame; moment about its origin with −F acting at
  // the lowest point of the sphere (directly below the tip centre).
  const VectorN qs = test::true_q(plant);
  model.compute_kinematics(qs, VectorN::Zero(7), d);
  const Eigen::Vector3d contact_point = d.tip_position - r_tip * Eigen::Vector3d::UnitZ();
  Eigen::Vector3d f_exp, m_exp;
  expected_wrench(model, r, qs, -F, contact_point, f_exp, m_exp);
  const WrenchReading w = plant.ft();
  EXPECT_LT((vec(w.force) - f_exp).norm(), 0.02 * f_exp.norm())
      << "read " << vec(w.force).transpose() << ", expected " << f_exp.transpose();
  const double lever = (contact_point - model.frame_pose(qs, r.config.sensor_frame).translation()).norm();
  EXPECT_LT((vec(w.torque) - m_exp).norm(), 0.02 * F.norm() * lever)
      << "read " << vec(w.torque).transpose() << ", expected " << m_exp.transpose();
  // In the base frame the force is +20 − m g upwards: the sign convention a user checks first.
  const Eigen::Vector3d f_base = rotation(plant.sensor_rotation()) * vec(w.force);
  EXPECT_NEAR(f_base.z(), 20.0 - 0.5 * 9.81, 0.02 * 15.1);
}

TEST(PlantContact, StuckTipFrictionIsSmooth) {
  // Pressing down with 20 N and pushing sideways with 4 N (< μ·N = 8 N): the friction force
  // must settle to −4 N and stay smooth at 1 ms steps. With a transition velocity of
  // 1e-3 m/s it would flip between ±μ_d·N every few steps (reference §7.2); the plant
  // enforces ≥ 0.01 m/s.
  const RobotDescription r = robot("iiwa14");
  Plant plant(r);
  Model model(r);
  ModelData d = model.make_data();
  VectorN q = Eigen::Map<const Eigen::VectorXd>(r.config.home.data(), 7);
  model.compute_kinematics(q, VectorN::Zero(7), d);
  q = solve_ik(model, q, Eigen::Vector3d(0.55, 0.0, r.config.sim.table.height + r.config.sim.tip_radius),
               d.tip_rotation);
  const VectorN zero = VectorN::Zero(7);
  plant.reset(q.data(), zero.data());
  const Eigen::Vector3d F(0, 4.0, -20.0);
  int sign_flips = 0;
  double last_fy = 0, max_jump = 0;
  Eigen::Vector3d tip_start = Eigen::Vector3d::Zero();
  for (int k = 0; k < 1000; ++k) {
    model.compute(test::true_q(plant), test::true_qd(plant), d);
    const VectorN tau = d.g + d.J.topRows<3>().transpose() * F;
    plant.set_torque(tau.data());
    plant.step();
    const double fy = plant.contact_force()[1];
    if (k == 500) tip_start = vec(plant.tip_position());
    if (k > 500) {
      ASSERT_TRUE(plant.in_contact()) << "lost contact at step " << k;
      if (fy * last_fy < 0) ++sign_flips;
      max_jump = std::max(max_jump, std::abs(fy - last_fy));
    }
    last_fy = fy;
  }
  const double mu_N = r.config.sim.table.dynamic_friction * 20.0;
  EXPECT_EQ(sign_flips, 0);
  EXPECT_LT(max_jump, 0.01 * mu_N) << "friction force jumps between steps";
  EXPECT_NEAR(plant.contact_force()[1], -4.0, 0.05 * 4.0);
  // Regularised friction holds a sub-μN load only by creeping at a fraction of v_t (here a
  // few mm/s): the price of a chatter-free 1 ms step.
  const double vt = r.config.sim.table.transition_velocity;
  EXPECT_LT((vec(plant.tip_position()) - tip_start).norm() / 0.5, vt);
}

}  // namespace
}  // namespace torquelab::sim
