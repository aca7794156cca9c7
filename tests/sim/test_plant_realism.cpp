// The plant's sensor and actuator effects (robot.yaml sim: torque_resolution, command_delay,
// torque_ripple, stribeck_friction, ft_bias_drift) against closed forms: the drive's rounding,
// a one-step shift of the torque sequence (bit for bit), the ripple's (1 ± a) at its peaks, the
// Stribeck law's deceleration ratio at two speeds, a random walk's increments (variance σ²·dt,
// uncorrelated), and an unknown sim key refused by name. The model errors (payload, inertia_error,
// friction_scale): the plant then obeys the dynamics of a second model, built from a description
// perturbed the same way (link masses and inertias), or g + Jᵀ m g for the payload, and the F/T
// sensor reads the payload's weight.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <fstream>
#include <vector>

#include "sim_test_util.h"

namespace torquelab::sim {
namespace {

using test::robot;

TEST(PlantRealism, TorqueIsRoundedToTheDrivesResolution) {
  RobotDescription r = robot("planar2");
  r.config.sim.torque_resolution = 0.1;
  Plant plant(r, test::conservative_options());
  const std::array<double, 2> tau{1.234, -0.049};
  plant.set_torque(tau.data());
  double applied[2];
  plant.applied_torque(applied);
  EXPECT_DOUBLE_EQ(applied[0], 1.2);
  EXPECT_DOUBLE_EQ(applied[1], -0.0);
  PlantOptions off = test::conservative_options();
  off.actuator_effects = false;  // the ideal switch
  Plant ideal(r, off);
  ideal.set_torque(tau.data());
  ideal.applied_torque(applied);
  EXPECT_EQ(applied[0], 1.234);
}

// Delay 1: the plant fed τ_0, τ_1, … moves exactly as an undelayed one fed 0, τ_0, τ_1, …
TEST(PlantRealism, ACommandDelayOfOneStepShiftsTheTorqueSequenceBitForBit) {
  RobotDescription r = robot("planar2");
  RobotDescription delayed_robot = r;
  delayed_robot.config.sim.command_delay = 1;
  Plant delayed(delayed_robot), reference(r);
  std::array<double, 2> prev{0, 0};
  for (int k = 0; k < 500; ++k) {
    const std::array<double, 2> tau{5 * std::sin(0.02 * k), -3 * std::cos(0.03 * k)};
    delayed.set_torque(tau.data());
    reference.set_torque(prev.data());
    prev = tau;
    double a[2], b[2];
    delayed.applied_torque(a);
    reference.applied_torque(b);
    ASSERT_EQ(a[0], b[0]) << "step " << k;
    delayed.step();
    reference.step();
    double qa[2], qda[2], qb[2], qdb[2];
    delayed.true_joint_state(qa, qda);
    reference.true_joint_state(qb, qdb);
    for (int i = 0; i < 2; ++i) {
      ASSERT_EQ(qa[i], qb[i]) << "step " << k << " joint " << i;
      ASSERT_EQ(qda[i], qdb[i]) << "step " << k << " joint " << i;
    }
  }
}

// The shipped robots are realistic (robot.yaml sim.plant: realistic, with effects configured),
// and `ideal` — PlantOptions::ideal or sim.plant: ideal — leaves none of them: such a plant moves
// and senses bit for bit as one built from the same file with every effect's value set to its
// off value by hand here.
TEST(PlantRealism, IdealSwitchesEveryRealEffectOff) {
  const RobotDescription shipped = test::realistic_robot("iiwa14");
  const SimConfig& sc = shipped.config.sim;
  EXPECT_FALSE(sc.ideal);
  EXPECT_GT(sc.encoder_resolution, 0);
  EXPECT_GT(sc.torque_resolution, 0);
  EXPECT_EQ(sc.command_delay, 1);
  EXPECT_GT(sc.torque_ripple, 0);
  EXPECT_GT(sc.coulomb_friction, 0);
  EXPECT_GT(sc.stribeck_friction, 0);
  EXPECT_GT(sc.ft_noise, 0);
  EXPECT_GT(sc.ft_bias_drift, 0);
  EXPECT_FALSE(Plant(shipped).ideal());

  RobotDescription by_hand = shipped;
  SimConfig& h = by_hand.config.sim;
  h.encoder_resolution = h.torque_resolution = h.torque_ripple = 0;
  h.command_delay = 0;
  h.coulomb_friction = h.stribeck_friction = 0;
  h.ft_noise = h.ft_bias_drift = 0;
  h.payload = h.inertia_error = 0;
  h.friction_scale = 1;
  RobotDescription switched = shipped;
  switched.config.sim.ideal = true;  // what `plant: ideal` in the file sets
  PlantOptions ideal_option;
  ideal_option.ideal = true;
  Plant a(by_hand), b(switched), c(shipped, ideal_option);
  EXPECT_TRUE(b.ideal());
  EXPECT_TRUE(c.ideal());
  EXPECT_EQ(b.encoder_resolution(), 0);
  for (int k = 0; k < 300; ++k) {
    std::array<double, 7> tau{};
    for (int i = 0; i < 7; ++i) tau[i] = 3 * std::sin(0.01 * k + i);
    for (Plant* p : {&a, &b, &c}) {
      p->set_torque(tau.data());
      p->step();
    }
    double qa[7], qda[7], qb[7], qdb[7], qc[7], qdc[7];
    a.joint_state(qa, qda);
    b.joint_state(qb, qdb);
    c.joint_state(qc, qdc);
    const WrenchReading wa = a.ft(), wb = b.ft(), wc = c.ft();
    for (int i = 0; i < 7; ++i) {
      ASSERT_EQ(qa[i], qb[i]) << "step " << k;
      ASSERT_EQ(qa[i], qc[i]) << "step " << k;
      ASSERT_EQ(qda[i], qdb[i]) << "step " << k;
      ASSERT_EQ(qda[i], qdc[i]) << "step " << k;
    }
    for (int i = 0; i < 3; ++i) {
      ASSERT_EQ(wa.force[i], wb.force[i]) << "step " << k;
      ASSERT_EQ(wa.force[i], wc.force[i]) << "step " << k;
    }
  }
}

// The joint torque sensors read the torque acting plus white noise of sim.joint_torque_noise:
// over 4000 steps the reading's error has that standard deviation (within 5 %), no mean (4σ/√N)
// and no correlation from one step to the next; the F/T sensor's noise is its own stream, the
// same with the torque noise on or off.
TEST(PlantRealism, JointTorqueNoiseIsWhiteOfItsDeviation) {
  RobotDescription r = robot("iiwa14");
  const double sigma = 0.05;
  r.config.sim.ft_noise = 0.1;
  RobotDescription noisy = r;
  noisy.config.sim.joint_torque_noise = sigma;
  Plant a(noisy), b(r);
  const bool braked[7] = {true, true, true, true, true, true, true};  // the arm still: the sensors alone
  a.set_brakes(braked);
  b.set_brakes(braked);
  const int N = 4000;
  std::vector<double> e;
  double sum = 0;
  for (int k = 0; k < N; ++k) {
    std::array<double, 7> tau{};
    for (int i = 0; i < 7; ++i) tau[i] = std::sin(0.01 * k + i);
    for (Plant* p : {&a, &b}) {
      p->set_torque(tau.data());
      p->step();
    }
    double applied[7], measured[7], exact[7];
    a.applied_torque(applied);
    a.measured_torque(measured);
    b.measured_torque(exact);
    ASSERT_EQ(exact[3], applied[3]) << "no noise configured: the reading is the torque acting";
    e.push_back(measured[3] - applied[3]);
    sum += e.back();
    ASSERT_EQ(a.ft().force[2], b.ft().force[2]) << "step " << k << ": the F/T noise must not change";
  }
  const double mean = sum / N;
  double var = 0, lag = 0;
  for (int k = 0; k < N; ++k) var += (e[k] - mean) * (e[k] - mean);
  for (int k = 1; k < N; ++k) lag += (e[k] - mean) * (e[k - 1] - mean);
  const double sd = std::sqrt(var / (N - 1));
  EXPECT_NEAR(sd, sigma, 0.05 * sigma);
  EXPECT_LT(std::abs(mean), 4 * sigma / std::sqrt(N));
  EXPECT_LT(std::abs(lag / var), 0.1) << "lag-1 correlation";
}

// A delayed drive still releases its brake with the torque on: from braked, the first command
// after the release acts at once (else the arm would fall for the delay's step, and the F/T
// sensor read the tool's weight vanish). Under a constant command the delayed plant then moves
// bit for bit as the undelayed one.
TEST(PlantRealism, ADelayedDriveReleasesItsBrakeWithTheFirstCommandActing) {
  RobotDescription r = robot("planar2");
  RobotDescription delayed_robot = r;
  delayed_robot.config.sim.command_delay = 1;
  Plant delayed(delayed_robot), reference(r);
  const bool on[2] = {true, true}, off[2] = {false, false};
  const std::array<double, 2> tau{4.0, -1.5};
  for (Plant* p : {&delayed, &reference}) {
    p->set_brakes(on);  // as the sim backend's drives come up: braked, no torque ever set
    p->step();
  }
  for (int k = 0; k < 50; ++k) {
    for (Plant* p : {&delayed, &reference}) {
      p->set_brakes(off);
      p->set_torque(tau.data());
    }
    double a[2], b[2];
    delayed.applied_torque(a);
    reference.applied_torque(b);
    ASSERT_EQ(a[0], b[0]) << "step " << k;
    ASSERT_EQ(a[1], b[1]) << "step " << k;
    delayed.step();
    reference.step();
    double qa[2], qda[2], qb[2], qdb[2];
    delayed.true_joint_state(qa, qda);
    reference.true_joint_state(qb, qdb);
    for (int i = 0; i < 2; ++i) ASSERT_EQ(qda[i], qdb[i]) << "step " << k << " joint " << i;
  }
}

// The ripple multiplies the torque by 1 + a·sin(P q): from rest at a peak and at a trough of the
// sine, one short step under the same torque gives velocities in the ratio (1 + a)/(1 − a)
// (iiwa joint 1, the others braked: its inertia about the vertical axis does not depend on q1).
TEST(PlantRealism, TorqueRippleScalesTheTorqueByOnePlusASinPq) {
  RobotDescription r = robot("iiwa14");
  const double a = 0.05, P = 50;
  r.config.sim.torque_ripple = a;
  r.config.sim.ripple_periods = P;
  auto first_step_velocity = [&](double q1) {
    Plant plant(r, test::conservative_options(1e-5));
    bool brakes[7] = {false, true, true, true, true, true, true};
    const std::array<double, 7> q{q1, 0.5, 0, -1.0, 0, 0.5, 0}, zero{};
    plant.reset(q.data(), zero.data());
    plant.set_brakes(brakes);
    const std::array<double, 7> tau{10, 0, 0, 0, 0, 0, 0};
    plant.set_torque(tau.data());
    plant.step();
    double qs[7], qds[7];
    plant.true_joint_state(qs, qds);
    return qds[0];
  };
  const double pi = std::acos(-1.0);
  const double peak = first_step_velocity(pi / (2 * P)), trough = first_step_velocity(3 * pi / (2 * P));
  const double none = first_step_velocity(0.0);  // sin 0 = 0: the plain torque
  EXPECT_NEAR(peak / trough, (1 + a) / (1 - a), 1e-6);
  EXPECT_NEAR(peak / none, 1 + a, 1e-6);
}

// The Stribeck law, I q̈ = −(F_c + F_s e^{−(q̇/v_s)²}) tanh(q̇/v_f): the deceleration at
// q̇ = v_s against that at 5 v_s (where the Stribeck term is gone) is a closed-form ratio.
TEST(PlantRealism, StribeckFrictionRisesAtLowSpeedAsItsLaw) {
  RobotDescription r = robot("iiwa14");
  const double Fc = 0.3, Fs = 0.4, vs = 0.1, vf = 0.05;
  r.config.sim.coulomb_friction = Fc;
  r.config.sim.stribeck_friction = Fs;
  r.config.sim.stribeck_velocity = vs;
  r.config.sim.friction_velocity = vf;
  auto deceleration = [&](double v0) {
    PlantOptions o = test::conservative_options(1e-5);
    o.friction = true;
    Plant plant(r, o);
    bool brakes[7] = {false, true, true, true, true, true, true};
    const std::array<double, 7> q{0, 0.5, 0, -1.0, 0, 0.5, 0}, qd{v0, 0, 0, 0, 0, 0, 0};
    plant.reset(q.data(), qd.data());
    plant.set_brakes(brakes);
    plant.step();
    double qs[7], qds[7];
    plant.true_joint_state(qs, qds);
    return (v0 - qds[0]) / 1e-5;
  };
  auto law = [&](double v) { return (Fc + Fs * std::exp(-(v / vs) * (v / vs))) * std::tanh(v / vf); };
  const double slow = deceleration(vs), fast = deceleration(5 * vs);
  EXPECT_NEAR(slow / fast, law(vs) / law(5 * vs), 1e-3 * law(vs) / law(5 * vs));
  EXPECT_GT(slow / fast, 1.3) << "the Stribeck rise is there";
}

// The bias drift is a random walk: per step of dt its increments have variance σ²·dt (torques
// (0.1 σ)²·dt) and no correlation from one step to the next. The arm is braked, so the physical
// wrench is constant and every change of the reading is the drift's. A tare zeroes it as it is.
TEST(PlantRealism, FtBiasDriftIsARandomWalkOfItsDensity) {
  RobotDescription r = robot("iiwa14");
  const double sigma = 0.2, dt = 1e-3;
  r.config.sim.ft_bias_drift = sigma;
  r.config.sim.ft_noise = 0;
  PlantOptions o;
  o.table = false;
  Plant plant(r, o);
  bool brakes[7];
  std::fill(brakes, brakes + 7, true);
  plant.set_brakes(brakes);
  const int n = 20000;
  std::vector<double> fx(n + 1), tz(n + 1);
  for (int k = 0; k <= n; ++k) {
    const WrenchReading w = plant.ft();
    fx[k] = w.force[0];
    tz[k] = w.torque[2];
    plant.step();
  }
  auto stats = [&](const std::vector<double>& x, double& var, double& rho) {
    std::vector<double> d(n);
    for (int k = 0; k < n; ++k) d[k] = x[k + 1] - x[k];
    double mean = 0;
    for (double v : d) mean += v / n;
    double s2 = 0, s11 = 0;
    for (int k = 0; k < n; ++k) s2 += (d[k] - mean) * (d[k] - mean);
    for (int k = 1; k < n; ++k) s11 += (d[k] - mean) * (d[k - 1] - mean);
    var = s2 / (n - 1);
    rho = s11 / s2;
  };
  double var_f, rho_f, var_t, rho_t;
  stats(fx, var_f, rho_f);
  stats(tz, var_t, rho_t);
  // 20000 increments: the sample variance's relative scatter is √(2/n) = 1 %; 5 % is 5 σ.
  EXPECT_NEAR(var_f, sigma * sigma * dt, 0.05 * sigma * sigma * dt);
  EXPECT_NEAR(var_t, 0.01 * sigma * sigma * dt, 0.05 * 0.01 * sigma * sigma * dt);
  EXPECT_LT(std::abs(rho_f), 0.04);
  EXPECT_LT(std::abs(rho_t), 0.04);
  EXPECT_GT(std::abs(fx.back() - fx.front()), 0.0) << "the bias moved";
  plant.tare();
  EXPECT_NEAR(plant.ft().force[0], 0.0, 1e-9);
}

/// The plant's joint velocity after one step of dt from rest at q under τ.
VectorN first_step_velocity(const RobotDescription& r, const VectorN& q, const VectorN& tau, double dt) {
  Plant plant(r, test::conservative_options(dt));
  const VectorN zero = VectorN::Zero(q.size());
  plant.reset(q.data(), zero.data());
  plant.set_torque(tau.data());
  plant.step();
  return test::true_qd(plant);
}

const VectorN kPose = (VectorN(7) << 0.3, 0.7, -0.4, -1.2, 0.5, 0.9, 0.2).finished();

// inertia_error e: link k (the links with mass, base to tip) has mass and inertia × (1 + e) for odd
// k and × (1 − e) for even k. The second algorithm: the recursive model of a description whose
// links are changed so. Under that model's g(q) the plant stays at rest (q̈ = 0); under the shipped
// model's it does not; and τ = g + M a gives q̈ = a with that model's M.
TEST(PlantRealism, InertiaErrorMakesThePlantObeyTheModelOfScaledLinks) {
  RobotDescription nominal = robot("iiwa14");
  RobotDescription plant_robot = nominal;
  plant_robot.config.sim.inertia_error = 0.1;
  RobotDescription scaled = nominal;
  int k = 0;
  for (const JointSpec& j : scaled.joints) {
    LinkSpec* l = nullptr;
    for (LinkSpec& c : scaled.links)
      if (c.name == j.child) l = &c;
    ASSERT_NE(l, nullptr) << j.child;
    if (!(l->has_inertial && l->mass > 0)) continue;
    const double f = (++k % 2 == 1) ? 1.1 : 0.9;
    l->mass *= f;
    for (double& v : l->inertia) v *= f;
  }
  ASSERT_GE(k, 7);
  Model truth(scaled), shipped(nominal);
  ModelData dt_ = truth.make_data(), dn = shipped.make_data();
  const VectorN zero = VectorN::Zero(7);
  truth.compute(kPose, zero, dt_);
  shipped.compute(kPose, zero, dn);
  ASSERT_GT((dt_.g - dn.g).norm(), 0.3) << "N·m: the error changes gravity (the ±10 % partly cancel)";
  const double dt = 1e-4;
  const VectorN v_true = first_step_velocity(plant_robot, kPose, dt_.g, dt);
  const VectorN v_shipped = first_step_velocity(plant_robot, kPose, dn.g, dt);
  EXPECT_LT(v_true.cwiseAbs().maxCoeff() / dt, 1e-3) << "rad/s²: the scaled links' gravity holds the plant";
  EXPECT_GT(v_shipped.cwiseAbs().maxCoeff() / dt, 0.1) << "rad/s²: the shipped model's does not";
  const VectorN a = (VectorN(7) << 1, -0.5, 0.8, 0.3, -1, 0.6, 2).finished();
  const VectorN acc_true = first_step_velocity(plant_robot, kPose, dt_.g + dt_.M * a, dt) / dt;
  const VectorN acc_shipped = first_step_velocity(plant_robot, kPose, dt_.g + dn.M * a, dt) / dt;
  EXPECT_LT((acc_true - a).norm() / a.norm(), 1e-3) << acc_true.transpose();
  EXPECT_GT((acc_shipped - a).norm() / a.norm(), 0.01) << "the shipped M does not give the asked q̈";
  PlantOptions off = test::conservative_options(dt);
  off.model_error = false;  // the plant is the shipped model again
  Plant ideal(plant_robot, off);
  ideal.reset(kPose.data(), zero.data());
  ideal.set_torque(dn.g.data());
  ideal.step();
  EXPECT_LT(test::true_qd(ideal).cwiseAbs().maxCoeff() / dt, 1e-3);
}

// payload m at the tip frame: the plant is held by g(q) + J_vᵀ (0, 0, m·9.81) (the point mass's
// weight through the tip's linear Jacobian), and the F/T sensor reads m·g more, in the base frame
// (0, 0, −m·9.81), as a payload nobody modelled would.
TEST(PlantRealism, APayloadAddsItsWeightThroughTheTipJacobianAndToTheFtReading) {
  RobotDescription nominal = robot("iiwa14");
  RobotDescription loaded = nominal;
  const double m = 1.0;
  loaded.config.sim.payload = m;
  Model model(nominal);
  ModelData d = model.make_data();
  const VectorN zero = VectorN::Zero(7);
  model.compute(kPose, zero, d);
  const Eigen::Vector3d weight(-m * nominal.config.gravity[0], -m * nominal.config.gravity[1],
                               -m * nominal.config.gravity[2]);  // the torque that holds it: (0, 0, m g)
  const VectorN hold = d.g + d.J.topRows<3>().transpose() * weight;
  const double dt = 1e-4;
  EXPECT_LT(first_step_velocity(loaded, kPose, hold, dt).cwiseAbs().maxCoeff() / dt, 1e-3);
  EXPECT_GT(first_step_velocity(loaded, kPose, d.g, dt).cwiseAbs().maxCoeff() / dt, 0.1);
  auto reading = [&](const RobotDescription& r, const VectorN& tau) {  // at rest under its holding torque
    Plant plant(r, test::conservative_options(dt));
    plant.reset(kPose.data(), zero.data());
    plant.set_torque(tau.data());
    const WrenchReading w = plant.ft();
    const auto R = plant.sensor_rotation();
    Eigen::Vector3d f_base;
    for (int i = 0; i < 3; ++i) f_base[i] = R[3 * i] * w.force[0] + R[3 * i + 1] * w.force[1] + R[3 * i + 2] * w.force[2];
    return f_base;
  };
  const Eigen::Vector3d df = reading(loaded, hold) - reading(nominal, d.g);
  EXPECT_NEAR(df.x(), 0.0, 1e-3);
  EXPECT_NEAR(df.y(), 0.0, 1e-3);
  EXPECT_NEAR(df.z(), -m * 9.81, 1e-3) << "N: the payload's weight on the sensor";
}

// friction_scale s multiplies the plant's viscous damping: from the same speed, one step's
// deceleration is s times the shipped plant's (joint 1 alone, the others braked, no gravity on it).
TEST(PlantRealism, FrictionScaleMultipliesThePlantsDamping) {
  auto decel = [](double scale) {
    RobotDescription r = robot("iiwa14");
    r.config.sim.friction_scale = scale;
    PlantOptions o = test::conservative_options(1e-5);
    o.damping = true;
    Plant plant(r, o);
    bool brakes[7] = {false, true, true, true, true, true, true};
    const std::array<double, 7> q{0, 0.5, 0, -1.0, 0, 0.5, 0}, zero{};
    std::array<double, 7> qd{};
    plant.reset(q.data(), zero.data());
    plant.set_brakes(brakes);
    qd[0] = 1.0;
    plant.reset(q.data(), qd.data());
    plant.set_torque(zero.data());
    plant.step();
    return 1.0 - test::true_qd(plant)[0];
  };
  const double one = decel(1.0), two = decel(2.0);
  ASSERT_GT(one, 0);
  EXPECT_NEAR(two / one, 2.0, 1e-3);
}

TEST(PlantRealism, AnUnknownSimKeyIsRefusedByName) {
  const std::string src = std::string(TORQUELAB_SOURCE_DIR) + "/robots/planar2/robot.yaml";
  std::ifstream in(src);
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const size_t at = text.find("\nsim:\n");
  ASSERT_NE(at, std::string::npos) << "planar2's robot.yaml has no sim: section";
  text.insert(at + 6, "  torque_ripel: 0.01\n");
  const std::filesystem::path dir = std::filesystem::temp_directory_path() / "torquelab_sim_key_test";
  std::filesystem::create_directories(dir);
  for (const auto& e : std::filesystem::directory_iterator(std::filesystem::path(src).parent_path()))
    std::filesystem::copy(e.path(), dir / e.path().filename(), std::filesystem::copy_options::overwrite_existing);
  std::ofstream(dir / "robot.yaml") << text;
  try {
    load_robot(dir / "robot.yaml");
    FAIL() << "a misspelt sim key was accepted";
  } catch (const std::exception& e) {
    EXPECT_NE(std::string(e.what()).find("unknown key 'torque_ripel'"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("torque_ripple"), std::string::npos) << e.what();
  }
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace torquelab::sim
