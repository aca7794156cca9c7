// The Simbody plant against independent expectations: the Eigen model's g(q) (gravity
// hold), conservation of energy, the planar arm's closed-form dynamics, bit-exact
// repeatability, and the config checks.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstring>
#include <vector>

#include "sim_test_util.h"

namespace torquelab::sim {
namespace {

using test::robot;

// ---- gravity: τ = g(q) from the independent model holds the arm still ----

TEST(PlantGravity, Iiwa14HoldsStillUnderModelGravityCompensation) {
  const RobotDescription r = robot("iiwa14");
  PlantOptions o = test::conservative_options();  // no damping to hide a drift
  Plant plant(r, o);
  Model model(r);
  ModelData d = model.make_data();
  const VectorN q0 = Eigen::Map<const Eigen::VectorXd>(r.config.home.data(), 7);
  const VectorN zero = VectorN::Zero(7);
  plant.reset(q0.data(), zero.data());
  double drift = 0;
  for (int k = 0; k < 2000; ++k) {  // 2 s
    model.compute(test::true_q(plant), test::true_qd(plant), d);
    plant.set_torque(d.g.data());
    plant.step();
    drift = std::max(drift, (test::true_q(plant) - q0).cwiseAbs().maxCoeff());
  }
  EXPECT_NEAR(plant.time(), 2.0, 1e-12);
  EXPECT_LT(drift, 1e-3) << "max |q - q0| over 2 s";
}

TEST(PlantGravity, Iiwa14FallsWithoutCompensation) {  // the control: the hold above is not trivial
  const RobotDescription r = robot("iiwa14");
  Plant plant(r, test::conservative_options());
  const VectorN q0 = Eigen::Map<const Eigen::VectorXd>(r.config.home.data(), 7);
  for (int k = 0; k < 200; ++k) plant.step();
  EXPECT_GT((test::true_q(plant) - q0).cwiseAbs().maxCoeff(), 0.05);
}

// ---- energy: no dissipation, no torque → E = T + V constant up to integration error ----

double max_energy_error(double dt, double* ke_max = nullptr) {
  const RobotDescription r = robot("iiwa14");
  Plant plant(r, test::conservative_options(dt));
  const std::array<double, 7> q{0.3, 0.5, 0.0, -1.2, 0.4, 0.8, -0.2};
  const std::array<double, 7> qd{0.5, -0.3, 0.4, 0.6, -0.5, 0.8, 1.0};
  plant.reset(q.data(), qd.data());
  const double E0 = plant.kinetic_energy() + plant.potential_energy();
  double err = 0, ke = 0;
  const int steps = static_cast<int>(std::lround(1.0 / dt));
  for (int k = 0; k < steps; ++k) {
    plant.step();
    err = std::max(err, std::abs(plant.kinetic_energy() + plant.potential_energy() - E0));
    ke = std::max(ke, plant.kinetic_energy());
  }
  if (ke_max) *ke_max = ke;
  return err;
}

TEST(PlantEnergy, Iiwa14ConservesEnergyToIntegratorAccuracy) {
  // Released moving, with stops off, the arm falls and whirls (kinetic energy peaks at
  // ≈ 125 J within the 1 s). RK3 at a fixed h has a global error O(h³): measured 2.2e-4 J
  // at 1 ms (≈ 2e-6 of the peak kinetic energy); the bound 1e-3 J leaves a 5× margin. The
  // second assertion is what makes it "integrator accuracy": halving h must shrink the error
  // by ≈ 2³ = 8, which a modelling error (a missing or spurious force) would not.
  double ke_max = 0;
  const double err_1ms = max_energy_error(1e-3, &ke_max);
  const double err_05ms = max_energy_error(0.5e-3);
  RecordProperty("energy_error_1ms_J", std::to_string(err_1ms));
  RecordProperty("energy_error_0.5ms_J", std::to_string(err_05ms));
  RecordProperty("kinetic_energy_max_J", std::to_string(ke_max));
  EXPECT_LT(err_1ms, 1e-3) << "peak kinetic energy " << ke_max << " J";
  EXPECT_GT(err_1ms / err_05ms, 5.0) << "1 ms: " << err_1ms << " J, 0.5 ms: " << err_05ms << " J";
}

// ---- planar2 against its closed form (reference §11, model B: uniform rods) ----

struct Planar2 {
  static constexpr double g0 = 9.81, alpha = 5.0 / 12, beta = 1.0 / 8, delta = 1.0 / 12;
  // q̈ = M⁻¹ (τ − c − g)
  static std::array<double, 2> qdd(const std::array<double, 2>& q, const std::array<double, 2>& qd,
                                   const std::array<double, 2>& tau) {
    const double c2 = std::cos(q[1]), s2 = std::sin(q[1]);
    const double M11 = alpha + 2 * beta * c2, M12 = delta + beta * c2, M22 = delta;
    const double c1v = beta * s2 * -(2 * qd[0] * qd[1] + qd[1] * qd[1]), c2v = beta * s2 * qd[0] * qd[0];
    const double c12 = std::cos(q[0] + q[1]);
    const double g1 = g0 * (0.75 * std::cos(q[0]) + 0.25 * c12), g2 = g0 * 0.25 * c12;
    const double b1 = tau[0] - c1v - g1, b2 = tau[1] - c2v - g2;
    const double det = M11 * M22 - M12 * M12;
    return {(M22 * b1 - M12 * b2) / det, (M11 * b2 - M12 * b1) / det};
  }
};

TEST(PlantPlanar2, InitialAccelerationMatchesClosedForm) {
  const RobotDescription r = robot("planar2");
  const double h = 1e-6;
  Plant plant(r, test::conservative_options(h));
  struct Case {
    std::array<double, 2> q, qd, tau;
  };
  const Case cases[] = {{{0.3, -0.7}, {0, 0}, {0, 0}},           // released from rest
                        {{0.3, -0.7}, {0.5, 1.2}, {1.0, -0.5}},  // moving, with torque
                        {{-1.1, 2.4}, {0.7, -0.3}, {3.0, 0.2}}};
  for (const Case& c : cases) {
    plant.reset(c.q.data(), c.qd.data());
    plant.set_torque(c.tau.data());
    plant.step();
    double q[2], qd[2];
    plant.true_joint_state(q, qd);
    const auto expected = Planar2::qdd(c.q, c.qd, c.tau);
    for (int i = 0; i < 2; ++i)
      EXPECT_NEAR((qd[i] - c.qd[i]) / h, expected[i], 1e-4 * (1 + std::abs(expected[i])))
          << "joint " << i << " at q = (" << c.q[0] << ", " << c.q[1] << ")";
  }
}

TEST(PlantPlanar2, ReleasedFromRestFollowsClosedFormTrajectory) {
  // Reference trajectory: the closed-form ODE integrated by classical RK4 at 1e-4 s
  // (error ~1e-12), against the plant at its 1 ms fixed step.
  std::array<double, 2> q{0.3, -0.7}, qd{0, 0};
  const std::array<double, 2> tau{0, 0};
  const double h = 1e-4;
  for (int k = 0; k < 10000; ++k) {
    auto f = [&](const std::array<double, 2>& x, const std::array<double, 2>& v) { return Planar2::qdd(x, v, tau); };
    auto add = [](const std::array<double, 2>& a, const std::array<double, 2>& b, double s) {
      return std::array<double, 2>{a[0] + s * b[0], a[1] + s * b[1]};
    };
    const auto k1v = qd, k1a = f(q, qd);
    const auto k2v = add(qd, k1a, h / 2), k2a = f(add(q, k1v, h / 2), k2v);
    const auto k3v = add(qd, k2a, h / 2), k3a = f(add(q, k2v, h / 2), k3v);
    const auto k4v = add(qd, k3a, h), k4a = f(add(q, k3v, h), k4v);
    for (int i = 0; i < 2; ++i) {
      q[i] += h / 6 * (k1v[i] + 2 * k2v[i] + 2 * k3v[i] + k4v[i]);
      qd[i] += h / 6 * (k1a[i] + 2 * k2a[i] + 2 * k3a[i] + k4a[i]);
    }
  }
  const RobotDescription r = robot("planar2");
  Plant plant(r, test::conservative_options());
  const double q0[2] = {0.3, -0.7}, qd0[2] = {0, 0};
  plant.reset(q0, qd0);
  for (int k = 0; k < 1000; ++k) plant.step();
  double qs[2], qds[2];
  plant.true_joint_state(qs, qds);
  EXPECT_NEAR(plant.time(), 1.0, 1e-12);
  for (int i = 0; i < 2; ++i) {
    EXPECT_NEAR(qs[i], q[i], 1e-5) << "joint " << i;
    EXPECT_NEAR(qds[i], qd[i], 1e-4) << "joint " << i;
  }
}

TEST(PlantPlanar2, FirstStepAdvancesExactlyOneDt) {  // the stepTo(0.0) trap
  const RobotDescription r = robot("planar2");
  Plant plant(r, test::conservative_options());
  EXPECT_EQ(plant.time(), 0.0);
  plant.step();
  EXPECT_DOUBLE_EQ(plant.time(), 1e-3);
  // Released from rest: after one step q̇ ≈ q̈₀·dt (not 2·dt).
  const auto expected = Planar2::qdd({0.3, 0.6}, {0, 0}, {0, 0});  // home pose
  double q[2], qd[2];
  plant.true_joint_state(q, qd);
  EXPECT_NEAR(qd[0], expected[0] * 1e-3, 2e-2 * std::abs(expected[0] * 1e-3));
}

// ---- joint stops, damping, friction, brakes ----

TEST(PlantElements, JointStopHoldsAtHardLimit) {
  const RobotDescription r = robot("planar2");
  PlantOptions o = test::conservative_options();
  o.joint_stops = true;
  o.damping = true;
  Plant plant(r, o);
  const double q0[2] = {0.0, 3.0}, qd0[2] = {0, 0};
  plant.reset(q0, qd0);
  const double tau[2] = {0, 5.0};  // pushes joint 2 into its +3.1 rad stop
  plant.set_torque(tau);
  double qmax = 0, q[2], qd[2];
  for (int k = 0; k < 1000; ++k) {
    plant.step();
    plant.true_joint_state(q, qd);
    qmax = std::max(qmax, q[1]);
  }
  // Static penetration τ/k plus gravity's share: well inside a few mrad; the peak a bit more.
  EXPECT_GT(q[1], 3.1 - 1e-3);
  EXPECT_LT(q[1], 3.1 + 5.0 / r.config.sim.stop_stiffness + 1e-3);
  EXPECT_LT(qmax, 3.1 + 0.03);
}

TEST(PlantElements, ViscousDampingIsMinusCTimesVelocity) {
  // One joint spinning about a vertical axis (iiwa joint 1, everything else braked): gravity
  // does no work, so I q̈ = −c q̇ and the kinetic energy decays as exp(−2 c t / I).
  RobotDescription r = robot("iiwa14");
  PlantOptions o = test::conservative_options(1e-4);
  o.damping = true;
  Plant plant(r, o);
  bool brakes[7] = {false, true, true, true, true, true, true};
  plant.set_brakes(brakes);
  const std::array<double, 7> q{0, 0.5, 0, -1.0, 0, 0.5, 0}, qd{1.0, 0, 0, 0, 0, 0, 0};
  plant.reset(q.data(), qd.data());
  const double T0 = plant.kinetic_energy();
  const double I = 2 * T0 / 1.0;                // T = ½ I q̇²
  for (int k = 0; k < 1000; ++k) plant.step();  // 0.1 s
  double qs[7], qds[7];
  plant.true_joint_state(qs, qds);
  EXPECT_NEAR(qds[0], std::exp(-r.config.sim.joint_damping / I * 0.1), 1e-6);
  for (int i = 1; i < 7; ++i) EXPECT_EQ(qds[i], 0.0) << "braked joint " << i << " moved";
}

TEST(PlantElements, CoulombFrictionIsTanhLaw) {
  // Same spinning joint, no damping, friction on: q̈ = −F_c tanh(q̇/v_f) / I. At q̇ ≫ v_f
  // that is a constant deceleration F_c / I.
  RobotDescription r = robot("iiwa14");
  const double Fc = 0.5;
  r.config.sim.coulomb_friction = Fc;
  PlantOptions o = test::conservative_options(1e-4);
  o.friction = true;
  Plant plant(r, o);
  bool brakes[7] = {false, true, true, true, true, true, true};
  plant.set_brakes(brakes);
  const std::array<double, 7> q{0, 0.5, 0, -1.0, 0, 0.5, 0}, qd{1.0, 0, 0, 0, 0, 0, 0};
  plant.reset(q.data(), qd.data());
  const double I = 2 * plant.kinetic_energy();
  for (int k = 0; k < 500; ++k) plant.step();  // 0.05 s, q̇ stays ≫ v_f = 0.05 rad/s
  double qs[7], qds[7];
  plant.true_joint_state(qs, qds);
  EXPECT_NEAR(qds[0], 1.0 - Fc / I * 0.05, 1e-3 * Fc / I * 0.05 + 1e-6);
}

TEST(PlantElements, BrakedArmDoesNotMove) {
  const RobotDescription r = robot("iiwa14");
  Plant plant(r);
  bool brakes[7];
  std::fill(brakes, brakes + 7, true);
  plant.set_brakes(brakes);
  const VectorN q0 = test::true_q(plant);
  for (int k = 0; k < 500; ++k) plant.step();
  EXPECT_EQ((test::true_q(plant) - q0).cwiseAbs().maxCoeff(), 0.0);
  std::fill(brakes, brakes + 7, false);
  plant.set_brakes(brakes);
  for (int k = 0; k < 100; ++k) plant.step();
  EXPECT_GT((test::true_q(plant) - q0).cwiseAbs().maxCoeff(), 1e-3) << "released arm must fall";
  EXPECT_NEAR(plant.time(), 0.6, 1e-12);
}

TEST(PlantElements, EncoderQuantisation) {
  RobotDescription r = robot("planar2");
  r.config.sim.encoder_resolution = 1e-3;
  Plant plant(r, PlantOptions{});
  for (int k = 0; k < 50; ++k) plant.step();
  double q[2], qd[2], qt[2], qdt[2];
  plant.joint_state(q, qd);
  plant.true_joint_state(qt, qdt);
  for (int i = 0; i < 2; ++i) {
    EXPECT_NEAR(q[i] / 1e-3, std::round(q[i] / 1e-3), 1e-9);
    EXPECT_LE(std::abs(q[i] - qt[i]), 0.5e-3 + 1e-12);
    EXPECT_EQ(qd[i], qdt[i]);
  }
}

// ---- determinism ----

struct Trace {
  std::vector<double> values;
};

Trace run_trace(const RobotDescription& r) {
  Plant plant(r);
  Trace t;
  std::vector<double> q(7), qd(7), tau(7);
  for (int k = 0; k < 1000; ++k) {
    for (int i = 0; i < 7; ++i) tau[i] = 20.0 * std::sin(2 * M_PI * 1.5 * plant.time() + i);
    plant.set_torque(tau.data());
    plant.step();
    plant.joint_state(q.data(), qd.data());
    const WrenchReading w = plant.ft();
    t.values.insert(t.values.end(), q.begin(), q.end());
    t.values.insert(t.values.end(), qd.begin(), qd.end());
    t.values.insert(t.values.end(), w.force.begin(), w.force.end());
    t.values.insert(t.values.end(), w.torque.begin(), w.torque.end());
  }
  return t;
}

TEST(PlantDeterminism, TwoIdenticalRunsAreBitIdentical) {
  RobotDescription r = robot("iiwa14");
  r.config.sim.ft_noise = 0.5;  // noise with its fixed seed is part of the stream
  r.config.sim.encoder_resolution = 1e-6;
  r.config.sim.coulomb_friction = 0.05;  // within the joint-7 stability bound
  const Trace a = run_trace(r), b = run_trace(r);
  ASSERT_EQ(a.values.size(), b.values.size());
  EXPECT_EQ(0, std::memcmp(a.values.data(), b.values.data(), a.values.size() * sizeof(double)));
}

// ---- config checks ----

TEST(PlantConfig, RejectsChatteringTransitionVelocity) {
  RobotDescription r = robot("iiwa14");
  r.config.sim.table.transition_velocity = 0.001;
  try {
    Plant p(r);
    FAIL() << "expected RobotConfigError";
  } catch (const RobotConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("transition_velocity = 0.001"), std::string::npos) << e.what();
  }
}

TEST(PlantConfig, RejectsFrictionTooSteepForTheStep) {
  RobotDescription r = robot("iiwa14");
  r.config.sim.coulomb_friction = 2.0;  // slope 40 N·m·s/rad on a 1.2e-3 kg·m² wrist joint
  try {
    Plant p(r);
    FAIL() << "expected RobotConfigError";
  } catch (const RobotConfigError& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find("coulomb_friction = 2"), std::string::npos) << msg;
    EXPECT_NE(msg.find("joint 'iiwa_joint_"), std::string::npos) << msg;
  }
}

TEST(PlantConfig, StopStiffnessCappedOnLightJointsOnly) {
  const RobotDescription r = robot("iiwa14");
  Plant p(r);
  EXPECT_EQ(p.stop_stiffness(0), r.config.sim.stop_stiffness);
  EXPECT_LT(p.stop_stiffness(6), r.config.sim.stop_stiffness);
  EXPECT_GT(p.stop_stiffness(6), 500.0);
}

TEST(PlantConfig, RejectsNonPositiveStep) {
  PlantOptions o;
  o.dt = 0;
  EXPECT_THROW(Plant(robot("planar2"), o), RobotConfigError);
}

TEST(PlantConfig, RejectsNonFiniteTorqueNamingTheJoint) {
  Plant plant(robot("planar2"));
  const double tau[2] = {0, std::nan("")};
  try {
    plant.set_torque(tau);
    FAIL() << "expected std::invalid_argument";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("joint2"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace torquelab::sim
