// The model against independent expectations: the planar arm's closed form, a second library
// (orocos KDL) on the same URDF, finite differences, the public iiwa regression values, and
// the identities of task-space control theory (docs/architecture.md §1).
#include <gtest/gtest.h>

#include <fstream>
#include <regex>
#include <sstream>

#include "model/model_fixtures.h"
#include "support/alloc_guard.h"
#include "support/kdl_reference.h"

namespace torquelab::testing {
namespace {

class ModelTest : public ::testing::Test {
 protected:
  static RobotDescription load(const std::string& name) { return load_robot(robot_yaml(name)); }
};

// ---------- planar2: closed form (reference §11, model B: uniform rods) ----------

struct PlanarClosedForm {
  double alpha = 5.0 / 12, beta = 1.0 / 8, delta = 1.0 / 12, l1 = 0.5, l2 = 0.5, g0 = 9.81;
  Eigen::Matrix2d M(double q2) const {
    const double c2 = std::cos(q2);
    Eigen::Matrix2d m;
    m << alpha + 2 * beta * c2, delta + beta * c2, delta + beta * c2, delta;
    return m;
  }
  Eigen::Vector2d c(double q2, double qd1, double qd2) const {
    const double s2 = std::sin(q2);
    return beta * s2 * Eigen::Vector2d(-(2 * qd1 * qd2 + qd2 * qd2), qd1 * qd1);
  }
  Eigen::Vector2d g(double q1, double q2) const {
    return g0 * Eigen::Vector2d(0.75 * std::cos(q1) + 0.25 * std::cos(q1 + q2), 0.25 * std::cos(q1 + q2));
  }
  Eigen::Matrix2d Jv(double q1, double q2) const {
    const double s1 = std::sin(q1), c1 = std::cos(q1), s12 = std::sin(q1 + q2), c12 = std::cos(q1 + q2);
    Eigen::Matrix2d j;
    j << -l1 * s1 - l2 * s12, -l2 * s12, l1 * c1 + l2 * c12, l2 * c12;
    return j;
  }
  Eigen::Vector2d Jdot_qd(double q1, double q2, double qd1, double qd2) const {
    const double w = qd1 + qd2;
    return -Eigen::Vector2d(l1 * std::cos(q1) * qd1 * qd1 + l2 * std::cos(q1 + q2) * w * w,
                            l1 * std::sin(q1) * qd1 * qd1 + l2 * std::sin(q1 + q2) * w * w);
  }
};

TEST_F(ModelTest, Planar2MatchesReferenceTable) {
  Model model(load("planar2"));
  ModelData d = model.make_data();
  struct Row {
    double q1, q2, qd1, qd2, M11, M12, M22, c1, c2, g1, g2, px, py;
  };
  // The closed form of two uniform rods (l = 0.5 m, m = 1 kg, lc = 0.25 m, I = m l²/12), worked out
  // by hand: M11 = I1 + I2 + m lc² + m (l² + lc² + 2 l lc cos q2), M12 = I2 + m (lc² + l lc cos q2),
  // M22 = I2 + m lc², c = h [−(2 q̇1 q̇2 + q̇2²); q̇1²] with h = m l lc sin q2, g from the rods' COMs.
  const Row rows[] = {
      {0, 0, 0, 0, 0.6666666667, 0.2083333333, 0.0833333333, 0, 0, 9.81, 2.4525, 1, 0},
      {0.3, -0.7, 0.5, 1.2, 0.6078772135, 0.1789386067, 0.0833333333, 0.2125918368, -0.0201318027, 9.2877903065,
       2.2589020878, 0.9381987416, -0.0469490678},
      {M_PI / 2, M_PI / 2, -1, 2, 0.4166666667, 0.0833333333, 0.0833333333, 0, 0.125, -2.4525, -2.4525, -0.5, 0.5},
      {-1.1, 2.4, 0.7, -0.3, 0.2323182378, -0.0088408811, 0.0833333333, 0.0278628562, 0.0413721198, 3.9933743406,
       0.6560408772, 0.3605474750, 0.0361754127},
  };
  for (const Row& r : rows) {
    model.compute(Eigen::Vector2d(r.q1, r.q2), Eigen::Vector2d(r.qd1, r.qd2), d);
    EXPECT_NEAR(d.M(0, 0), r.M11, 1e-9);
    EXPECT_NEAR(d.M(0, 1), r.M12, 1e-9);
    EXPECT_NEAR(d.M(1, 0), r.M12, 1e-9);
    EXPECT_NEAR(d.M(1, 1), r.M22, 1e-9);
    EXPECT_NEAR(d.c[0], r.c1, 1e-9);
    EXPECT_NEAR(d.c[1], r.c2, 1e-9);
    EXPECT_NEAR(d.g[0], r.g1, 1e-9);
    EXPECT_NEAR(d.g[1], r.g2, 1e-9);
    EXPECT_NEAR(d.tip_position.x(), r.px, 1e-9);
    EXPECT_NEAR(d.tip_position.y(), r.py, 1e-9);
  }
}

TEST_F(ModelTest, Planar2MatchesClosedFormAtRandomStates) {
  const RobotDescription robot = load("planar2");
  Model model(robot);
  ModelData d = model.make_data();
  const PlanarClosedForm cf;
  std::mt19937 rng(7);
  VectorN q, qd;
  for (int k = 0; k < 200; ++k) {
    random_state(robot.config, rng, q, qd, 2.0);
    model.compute(q, qd, d);
    EXPECT_LT((d.M - cf.M(q[1])).cwiseAbs().maxCoeff(), 1e-12);
    EXPECT_LT((d.c - cf.c(q[1], qd[0], qd[1])).cwiseAbs().maxCoeff(), 1e-12);
    EXPECT_LT((d.g - cf.g(q[0], q[1])).cwiseAbs().maxCoeff(), 1e-12);
    EXPECT_LT((d.J.topRows<2>() - cf.Jv(q[0], q[1])).cwiseAbs().maxCoeff(), 1e-12);
    EXPECT_NEAR(d.J(5, 0), 1.0, 1e-12);
    EXPECT_NEAR(d.J(5, 1), 1.0, 1e-12);
    EXPECT_LT((d.Jdot_qd.head<2>() - cf.Jdot_qd(q[0], q[1], qd[0], qd[1])).cwiseAbs().maxCoeff(), 1e-12);
    // Task space of the planar arm is (x, y): Λ = J_v⁻ᵀ M J_v⁻¹ in closed form.
    if (std::abs(std::sin(q[1])) > 0.2) {
      const Eigen::Matrix2d Jinv = cf.Jv(q[0], q[1]).inverse();
      const Eigen::Matrix2d Lambda = Jinv.transpose() * cf.M(q[1]) * Jinv;
      EXPECT_LT(rel_err(d.task_inertia, Lambda), 1e-9);
    }
  }
}

// ---------- planar3: closed form (uniform rods, robots/planar3/planar3.urdf) ----------
// M = Σ_k m_k J_ckᵀ J_ck + I_k J_ωkᵀ J_ωk with the COM Jacobians of the planar chain written out
// (link k's COM at l_k/2 along its own axis, angle θ_k = q_1 + … + q_k), g = Σ_k m_k g0 ∂y_ck/∂q,
// J_v the tip's: an independent route to Λ = (J M⁻¹ Jᵀ)⁻¹, J̄ and Nᵀ of the redundant arm.
struct Planar3ClosedForm {
  std::array<double, 3> l{0.5, 0.4, 0.3}, m{1.0, 0.8, 0.5};
  double g0 = 9.81;
  /// ∂(x, y) of the point at distance `r` along link k (0-based) / ∂q (2×3).
  Eigen::Matrix<double, 2, 3> point_jacobian(const Eigen::Vector3d& q, int k, double r) const {
    Eigen::Matrix<double, 2, 3> J = Eigen::Matrix<double, 2, 3>::Zero();
    double th = 0;
    std::array<double, 3> theta{};
    for (int i = 0; i < 3; ++i) theta[i] = th += q[i];
    for (int j = 0; j < 3; ++j)  // ∂/∂q_j: every segment at or beyond joint j turns
      for (int i = j; i <= k; ++i) {
        const double len = i == k ? r : l[i];
        J(0, j) -= len * std::sin(theta[i]);
        J(1, j) += len * std::cos(theta[i]);
      }
    return J;
  }
  Eigen::Matrix3d M(const Eigen::Vector3d& q) const {
    Eigen::Matrix3d M = Eigen::Matrix3d::Zero();
    for (int k = 0; k < 3; ++k) {
      const auto Jc = point_jacobian(q, k, l[k] / 2);
      Eigen::RowVector3d Jw = Eigen::RowVector3d::Zero();
      for (int j = 0; j <= k; ++j) Jw[j] = 1;
      M += m[k] * Jc.transpose() * Jc + m[k] * l[k] * l[k] / 12 * Jw.transpose() * Jw;
    }
    return M;
  }
  Eigen::Vector3d g(const Eigen::Vector3d& q) const {
    Eigen::Vector3d g = Eigen::Vector3d::Zero();
    for (int k = 0; k < 3; ++k) g += m[k] * g0 * point_jacobian(q, k, l[k] / 2).row(1).transpose();
    return g;
  }
  Eigen::Matrix<double, 2, 3> J(const Eigen::Vector3d& q) const { return point_jacobian(q, 2, l[2]); }
};

TEST_F(ModelTest, Planar3TaskInertiaAndProjectorMatchClosedForm) {
  const RobotDescription robot = load("planar3");
  Model model(robot);
  ModelData d = model.make_data();
  ASSERT_EQ(model.task_dim(), 2);
  const Planar3ClosedForm cf;
  const Eigen::Vector3d configs[] = {{0.3, 1.0, 1.0}, {0.0, 0.5, -0.5}, {-1.2, 2.0, 0.4}, {1.0, -0.8, 1.5}};
  for (const Eigen::Vector3d& q : configs) {
    model.compute(q, Eigen::Vector3d::Zero(), d);
    const Eigen::Matrix3d M = cf.M(q);
    const Eigen::Matrix<double, 2, 3> J = cf.J(q);
    const Eigen::Matrix2d Lambda = (J * M.inverse() * J.transpose()).inverse();
    const Eigen::Matrix<double, 3, 2> Jbar = M.inverse() * J.transpose() * Lambda;
    const Eigen::Matrix3d NT = Eigen::Matrix3d::Identity() - J.transpose() * Jbar.transpose();
    EXPECT_LT(rel_err(d.M, M), 1e-12) << q.transpose();
    EXPECT_LT((d.g - cf.g(q)).cwiseAbs().maxCoeff(), 1e-12) << q.transpose();
    EXPECT_LT((d.J_task - J).cwiseAbs().maxCoeff(), 1e-12) << q.transpose();
    EXPECT_LT(rel_err(d.task_inertia, Lambda), 1e-9) << q.transpose();
    EXPECT_LT(rel_err(d.dyn_consistent_inverse, Jbar), 1e-9) << q.transpose();
    EXPECT_LT((d.nullspace_projector - NT).cwiseAbs().maxCoeff(), 1e-9) << q.transpose();
    // Nᵀ τ₀ accelerates no task coordinate: J M⁻¹ Nᵀ = 0.
    EXPECT_LT((J * M.inverse() * NT).cwiseAbs().maxCoeff(), 1e-9) << q.transpose();
  }
}

// ---------- iiwa14 against KDL (a second implementation) ----------

class EngineTest : public ModelTest, public ::testing::WithParamInterface<EngineKind> {};

TEST_P(EngineTest, Iiwa14MatchesKdlAtRandomStates) {
  const RobotDescription robot = load("iiwa14");
  Model model(robot, "", GetParam());
  ModelData d = model.make_data();
  const auto& gv = robot.config.gravity;
  KdlReference kdl(robot.config.urdf_file.string(), robot.config.base_frame, robot.config.tip_frame,
                   Eigen::Vector3d(gv[0], gv[1], gv[2]));
  ASSERT_EQ(kdl.num_joints(), 7);
  KdlResult ref;
  std::mt19937 rng(42);
  VectorN q, qd;
  double worst[6] = {0, 0, 0, 0, 0, 0};
  for (int k = 0; k < 100; ++k) {
    random_state(robot.config, rng, q, qd, 1.5);
    model.compute(q, qd, d);
    kdl.compute(q, qd, ref);
    const double e[6] = {rel_err(d.M, ref.M),
                         rel_err(d.g, ref.g),
                         rel_err(d.c, ref.c),
                         rel_err(d.J, ref.J),
                         rel_err(d.Jdot_qd, ref.Jdot_qd),
                         rel_err(d.tip_position, ref.position)};
    for (int i = 0; i < 6; ++i) worst[i] = std::max(worst[i], e[i]);
    EXPECT_LT(rel_err(d.tip_rotation, ref.rotation), 1e-12);
  }
  EXPECT_LT(worst[0], 1e-8) << "M";
  EXPECT_LT(worst[1], 1e-8) << "g";
  EXPECT_LT(worst[2], 1e-8) << "c";
  EXPECT_LT(worst[3], 1e-8) << "J";
  EXPECT_LT(worst[4], 1e-8) << "Jdot_qd";
  EXPECT_LT(worst[5], 1e-12) << "tip position";
}

// Both engines on the 6-joint arm (a locked joint) and the planar arm agree with each other.
TEST_P(EngineTest, EnginesAgreeOnLockedAndPlanarArms) {
  for (const char* name : {"iiwa14_6dof", "planar2"}) {
    const RobotDescription robot = load(name);
    Model a(robot, "", GetParam()), b(robot, "", EngineKind::Simbody);
    ModelData da = a.make_data(), db = b.make_data();
    std::mt19937 rng(43);
    VectorN q, qd;
    for (int k = 0; k < 20; ++k) {
      random_state(robot.config, rng, q, qd);
      a.compute(q, qd, da);
      b.compute(q, qd, db);
      EXPECT_LT(rel_err(da.M, db.M), 1e-10) << name;
      EXPECT_LT(rel_err(da.c, db.c), 1e-10) << name;
      EXPECT_LT(rel_err(da.g, db.g), 1e-10) << name;
      EXPECT_LT(rel_err(da.J, db.J), 1e-10) << name;
      EXPECT_LT(rel_err(da.Jdot_qd, db.Jdot_qd), 1e-10) << name;
    }
  }
}

INSTANTIATE_TEST_SUITE_P(Engines, EngineTest, ::testing::Values(EngineKind::Recursive, EngineKind::Simbody),
                         [](const auto& info) { return info.param == EngineKind::Simbody ? "Simbody" : "Recursive"; });

// The public regression values of the bare arm (reference §10.1, no tool): strip the tool
// from the URDF and ask for the flange.
TEST_F(ModelTest, Iiwa14BareArmMatchesPublicRegressionValues) {
  std::ifstream in(source_dir() / "robots/iiwa14/iiwa14.urdf");
  std::stringstream ss;
  ss << in.rdbuf();
  std::string urdf =
      std::regex_replace(ss.str(), std::regex(R"((<link name="tool">)[\s\S]*?(</link>))"), "<link name=\"tool\"/>");
  ASSERT_EQ(urdf.find("value=\"0.5\""), std::string::npos);
  const auto dir = std::filesystem::temp_directory_path() / ("torquelab_bare_" + std::to_string(getpid()));
  std::filesystem::create_directories(dir);
  std::ofstream(dir / "bare.urdf") << urdf;
  std::ifstream yin(robot_yaml("iiwa14"));
  std::stringstream ys;
  ys << yin.rdbuf();
  std::string yaml = std::regex_replace(ys.str(), std::regex("urdf: iiwa14.urdf"), "urdf: bare.urdf");
  yaml = std::regex_replace(yaml, std::regex("\nsensor_frame:[^\n]*\ntool_frame:[^\n]*"), "");
  yaml = std::regex_replace(yaml, std::regex("\nft_limits:(\n  [^\n]*)*"), "");  // no sensor, no reflex
  std::ofstream(dir / "robot.yaml") << yaml;

  Model model(load_robot(dir / "robot.yaml"), "ft_sensor");
  ModelData d = model.make_data();
  struct Row {
    VectorN q;
    Eigen::Vector3d flange;
    VectorN g;
  };
  auto v7 = [](std::initializer_list<double> l) {
    VectorN v(7);
    int i = 0;
    for (double x : l) v[i++] = x;
    return v;
  };
  const Row rows[] = {
      {v7({0, 0, 0, 0, 0, 0, 0}), {0, 0, 1.3060}, v7({0, 0.0221, 0, -0.0034, 0, 0, 0})},
      {v7({0, M_PI / 4, 0, -M_PI / 2, 0, M_PI / 4, 0}),
       {0.5798, 0, 0.2481},
       v7({0, -56.1187, -0.6020, 16.2777, -0.5049, 0, 0})},
      {v7({0.3, 0.5, 0, -1.2, 0.4, 0.8, -0.2}),
       {0.6338, 0.2329, 0.5832},
       v7({0, -50.5213, -0.2211, 23.5161, -0.3211, -0.6525, 0})},
  };
  for (const Row& r : rows) {
    model.compute(r.q, VectorN::Zero(7), d);
    EXPECT_LT((d.tip_position - r.flange).cwiseAbs().maxCoeff(), 1e-4);
    EXPECT_LT((d.g - r.g).cwiseAbs().maxCoeff(), 1e-4) << d.g.transpose();
  }
  std::filesystem::remove_all(dir);
}

// ---------- finite differences ----------

Eigen::Vector3d rotation_log(const Eigen::Matrix3d& R) {
  const Eigen::AngleAxisd aa(R);
  return aa.angle() * aa.axis();
}

TEST_F(ModelTest, JacobianMatchesFiniteDifferenceOfPose) {
  for (const char* name : {"iiwa14", "iiwa14_6dof", "planar2"}) {
    const RobotDescription robot = load(name);
    Model model(robot);
    ModelData d = model.make_data(), dp = model.make_data(), dm = model.make_data();
    std::mt19937 rng(3);
    VectorN q, qd;
    for (int k = 0; k < 20; ++k) {
      random_state(robot.config, rng, q, qd);
      model.compute_kinematics(q, qd, d);
      const double h = 1e-6;
      for (int j = 0; j < model.num_joints(); ++j) {
        VectorN qp = q, qm = q;
        qp[j] += h;
        qm[j] -= h;
        model.compute_kinematics(qp, qd, dp);
        model.compute_kinematics(qm, qd, dm);
        const Eigen::Vector3d v = (dp.tip_position - dm.tip_position) / (2 * h);
        const Eigen::Vector3d w = rotation_log(dp.tip_rotation * dm.tip_rotation.transpose()) / (2 * h);
        EXPECT_LT((d.J.col(j).head<3>() - v).norm(), 1e-7) << name << " joint " << j;
        EXPECT_LT((d.J.col(j).tail<3>() - w).norm(), 1e-7) << name << " joint " << j;
      }
    }
  }
}

TEST_F(ModelTest, JdotQdMatchesFiniteDifferenceOfJQd) {
  for (const char* name : {"iiwa14", "planar2"}) {
    const RobotDescription robot = load(name);
    Model model(robot);
    ModelData d = model.make_data(), dp = model.make_data(), dm = model.make_data();
    std::mt19937 rng(5);
    VectorN q, qd;
    for (int k = 0; k < 20; ++k) {
      random_state(robot.config, rng, q, qd);
      model.compute_kinematics(q, qd, d);
      const double h = 1e-6;  // d/dt (J(q) q̇) at constant q̇ along q(t) = q + t q̇
      model.compute_kinematics(q + h * qd, qd, dp);
      model.compute_kinematics(q - h * qd, qd, dm);
      const Vector6 fd = (dp.J * qd - dm.J * qd) / (2 * h);
      EXPECT_LT((d.Jdot_qd - fd).norm(), 1e-6 * std::max(1.0, fd.norm())) << name;
    }
  }
}

// Power identity of Lagrangian mechanics: q̇ᵀ c(q, q̇) = ½ q̇ᵀ Ṁ q̇ (Ṁ − 2C skew-symmetric),
// with Ṁ from a finite difference of M along q̇.
TEST_F(ModelTest, CoriolisSatisfiesPowerIdentity) {
  const RobotDescription robot = load("iiwa14");
  Model model(robot);
  ModelData d = model.make_data(), dp = model.make_data(), dm = model.make_data();
  std::mt19937 rng(11);
  VectorN q, qd;
  for (int k = 0; k < 20; ++k) {
    random_state(robot.config, rng, q, qd);
    model.compute(q, qd, d);
    const double h = 1e-6;
    model.compute(q + h * qd, qd, dp);
    model.compute(q - h * qd, qd, dm);
    const MatrixN Mdot = (dp.M - dm.M) / (2 * h);
    const double lhs = qd.dot(d.c), rhs = 0.5 * qd.dot(Mdot * qd);
    EXPECT_NEAR(lhs, rhs, 1e-6 * std::max(1.0, std::abs(rhs)));
  }
}

// ---------- the identities of task-space control ----------

TEST_F(ModelTest, MassMatrixIsSymmetricPositiveDefinite) {
  for (const char* name : {"iiwa14", "iiwa14_6dof", "planar2"}) {
    const RobotDescription robot = load(name);
    Model model(robot);
    ModelData d = model.make_data();
    std::mt19937 rng(13);
    VectorN q, qd;
    for (int k = 0; k < 50; ++k) {
      random_state(robot.config, rng, q, qd);
      model.compute(q, qd, d);
      EXPECT_LT((d.M - d.M.transpose()).cwiseAbs().maxCoeff(), 1e-12) << name;
      Eigen::SelfAdjointEigenSolver<MatrixN> es(d.M);
      EXPECT_GT(es.eigenvalues().minCoeff(), 0.0) << name;
      EXPECT_LT((d.M * d.M_inv - MatrixN::Identity(d.M.rows(), d.M.cols())).cwiseAbs().maxCoeff(), 1e-9);
    }
  }
}

TEST_F(ModelTest, DynamicallyConsistentInverseAndProjector) {
  const RobotDescription robot = load("iiwa14");
  Model model(robot);
  ModelData d = model.make_data();
  std::mt19937 rng(17);
  VectorN q, qd;
  int checked = 0;
  for (int k = 0; k < 50; ++k) {
    random_state(robot.config, rng, q, qd);
    model.compute(q, qd, d);
    if (d.task_min_singular_value < 0.05) continue;
    ++checked;
    const Matrix6 I6 = Matrix6::Identity();
    EXPECT_LT((d.J * d.dyn_consistent_inverse - I6).cwiseAbs().maxCoeff(), 1e-8);      // J J̄ = I
    EXPECT_LT((d.nullspace_projector * d.J.transpose()).cwiseAbs().maxCoeff(), 1e-8);  // Nᵀ Jᵀ = 0
    EXPECT_LT((d.nullspace_projector * d.nullspace_projector - d.nullspace_projector).cwiseAbs().maxCoeff(), 1e-8);
    // Dynamic consistency: a null-space torque causes no task acceleration, J M⁻¹ Nᵀ = 0.
    EXPECT_LT((d.J * d.M_inv * d.nullspace_projector).cwiseAbs().maxCoeff(), 1e-8);
    // Λ⁻¹ = J M⁻¹ Jᵀ, computed here independently with a general inverse.
    const Matrix6 mobility = d.J * d.M.inverse() * d.J.transpose();
    EXPECT_LT(rel_err(d.task_inertia * mobility, I6), 1e-8);
    EXPECT_LT(rel_err(d.task_gravity, d.dyn_consistent_inverse.transpose() * d.g), 1e-12);
  }
  EXPECT_GT(checked, 30);
}

TEST_F(ModelTest, SixJointTaskQuantitiesEqualInverseJacobianTransforms) {
  const RobotDescription robot = load("iiwa14_6dof");
  Model model(robot);
  ModelData d = model.make_data();
  std::mt19937 rng(19);
  VectorN q, qd;
  int checked = 0;
  for (int k = 0; k < 50; ++k) {
    random_state(robot.config, rng, q, qd);
    model.compute(q, qd, d);
    if (d.task_min_singular_value < 0.05) continue;
    ++checked;
    // Lecture: M_K = J⁻ᵀ M J⁻¹, c_K = J⁻ᵀ c − M_K J̇ q̇, g_K = J⁻ᵀ g.
    const Matrix6 Jinv = d.J.leftCols(6).inverse();
    const Matrix6 MK = Jinv.transpose() * d.M.topLeftCorner(6, 6) * Jinv;
    EXPECT_LT(rel_err(d.task_inertia, MK), 1e-8);
    EXPECT_LT(rel_err(d.task_coriolis, Jinv.transpose() * d.c.head(6) - MK * d.Jdot_qd), 1e-8);
    EXPECT_LT(rel_err(d.task_gravity, Jinv.transpose() * d.g.head(6)), 1e-8);
    // Square J: the Moore–Penrose inverse is J⁻¹, so it gives the same task inertia here.
    EXPECT_LT(rel_err(moore_penrose_task_inertia(d), MK), 1e-7);
    EXPECT_LT(d.nullspace_projector.cwiseAbs().maxCoeff(), 1e-8);  // no null space
  }
  EXPECT_GT(checked, 30);
}

// The lecture's point: on the redundant arm the Moore–Penrose (A = I) inverse gives a
// different — physically wrong — task inertia than the dynamically consistent one.
TEST_F(ModelTest, MoorePenroseGivesDifferentTaskInertiaOnRedundantArm) {
  const RobotDescription robot = load("iiwa14");
  Model model(robot);
  ModelData d = model.make_data();
  std::mt19937 rng(23);
  VectorN q, qd;
  for (int k = 0; k < 20; ++k) {
    random_state(robot.config, rng, q, qd);
    model.compute(q, qd, d);
    if (d.task_min_singular_value < 0.05) continue;
    const MatrixT mp = moore_penrose_task_inertia(d);
    EXPECT_GT(rel_err(mp, d.task_inertia), 1e-2);
    // Λ is the inertia felt at the tip: a task force F gives ẍ = Λ⁻¹ F through q̈ = M⁻¹ Jᵀ F;
    // Λ_MP fails that check.
    Vector6 F;
    F << 1, -2, 0.5, 0.1, 0.2, -0.1;
    const Vector6 xdd = d.J * d.M_inv * d.J.transpose() * F;
    EXPECT_LT((d.task_inertia * xdd - F).norm(), 1e-8);
    EXPECT_GT((mp * xdd - F).norm(), 1e-3);
  }
}

TEST_F(ModelTest, SixJointArmIsSevenJointArmWithJointThreeLocked) {
  Model m7(load("iiwa14")), m6(load("iiwa14_6dof"));
  ModelData d7 = m7.make_data(), d6 = m6.make_data();
  std::mt19937 rng(29);
  const RobotConfig c7 = load("iiwa14").config;
  VectorN q7, qd7;
  for (int k = 0; k < 20; ++k) {
    random_state(c7, rng, q7, qd7);
    q7[2] = 0;
    qd7[2] = 0;
    VectorN q6(6), qd6(6);
    q6 << q7[0], q7[1], q7[3], q7[4], q7[5], q7[6];
    qd6 << qd7[0], qd7[1], qd7[3], qd7[4], qd7[5], qd7[6];
    m7.compute(q7, qd7, d7);
    m6.compute(q6, qd6, d6);
    const int keep[6] = {0, 1, 3, 4, 5, 6};
    for (int r = 0; r < 6; ++r) {
      EXPECT_NEAR(d6.g[r], d7.g[keep[r]], 1e-10);
      EXPECT_NEAR(d6.c[r], d7.c[keep[r]], 1e-10);
      for (int c = 0; c < 6; ++c) EXPECT_NEAR(d6.M(r, c), d7.M(keep[r], keep[c]), 1e-10);
    }
    EXPECT_LT((d6.tip_position - d7.tip_position).norm(), 1e-12);
  }
}

TEST_F(ModelTest, ComputeAllocatesNothing) {
  for (const char* name : {"iiwa14", "iiwa14_6dof"}) {
    const RobotDescription robot = load(name);
    Model model(robot);
    ModelData d = model.make_data();
    std::mt19937 rng(31);
    VectorN q, qd;
    random_state(robot.config, rng, q, qd);
    model.compute(q, qd, d);  // warm up
    AllocationGuard guard;
    for (int k = 0; k < 100; ++k) {
      q[0] += 1e-3;
      model.compute(q, qd, d);
    }
    EXPECT_EQ(guard.count(), 0u) << name;
  }
}

TEST_F(ModelTest, SingularConfigurationIsReported) {
  Model model(load("iiwa14"));
  ModelData d = model.make_data();
  model.compute(VectorN::Zero(7), VectorN::Zero(7), d);  // stretched: J has rank 3... plus tool axis
  EXPECT_TRUE(d.task_singular);
  EXPECT_LT(d.task_min_singular_value, 1e-9);
}

// σ_min(J_task) is taken from the eigenvalues of J Jᵀ away from singularities and from a Jacobi
// SVD near them: both against a plain SVD of the same J_task, on the way to the stretched pose.
TEST_F(ModelTest, SingularityMeasureMatchesSvdOfTaskJacobian) {
  for (const std::string name : {"iiwa14", "iiwa14_6dof", "planar3"}) {
    const RobotDescription robot = load(name);
    Model model(robot);
    ModelData d = model.make_data();
    std::mt19937 rng(23);
    VectorN q, qd;
    int near_singular = 0;
    for (int k = 0; k < 40; ++k) {
      random_state(robot.config, rng, q, qd);
      const double shrink = std::pow(10.0, -(k % 8));  // 1 … 1e-7: toward q = 0
      const VectorN qs = shrink * q;
      model.compute(qs, qd, d);
      const Eigen::MatrixXd Jt = d.J_task;
      const Eigen::JacobiSVD<Eigen::MatrixXd> svd(Jt);
      const auto& sv = svd.singularValues();
      const double expected = Jt.rows() <= Jt.cols() ? sv[sv.size() - 1] : 0.0;
      if (expected < 1e-3 * sv[0]) ++near_singular;
      EXPECT_NEAR(d.task_min_singular_value, expected, 1e-8 * expected + 1e-12 * sv[0]) << name << " k=" << k;
      EXPECT_EQ(d.task_singular, !(expected > 1e-9 * std::max(1.0, sv[0]))) << name << " k=" << k;
    }
    if (name != "planar3") {
      EXPECT_GT(near_singular, 5) << name << ": the Jacobi branch was not exercised";
    }
  }
}

// compute(…, false) skips the measure only: every other quantity is the same, σ_min is NaN, and
// the stretched pose is still reported singular (from the Cholesky factor of Λ⁻¹).
TEST_F(ModelTest, ComputeWithoutSingularityMeasureGivesTheSameSet) {
  const RobotDescription robot = load("iiwa14");
  Model model(robot);
  ModelData a = model.make_data(), b = model.make_data();
  std::mt19937 rng(29);
  VectorN q, qd;
  for (int k = 0; k < 20; ++k) {
    random_state(robot.config, rng, q, qd);
    model.compute(q, qd, a);
    model.compute(q, qd, b, false);
    EXPECT_TRUE(std::isnan(b.task_min_singular_value));
    EXPECT_EQ(a.task_singular, b.task_singular);
    EXPECT_EQ(a.M_inv, b.M_inv);
    EXPECT_EQ(a.task_inertia, b.task_inertia);
    EXPECT_EQ(a.dyn_consistent_inverse, b.dyn_consistent_inverse);
    EXPECT_EQ(a.task_coriolis, b.task_coriolis);
    EXPECT_EQ(a.task_gravity, b.task_gravity);
    EXPECT_EQ(a.nullspace_projector, b.nullspace_projector);
  }
  model.compute(VectorN::Zero(7), VectorN::Zero(7), b, false);
  EXPECT_TRUE(b.task_singular);
  AllocationGuard guard;
  model.compute(q, qd, b, false);
  EXPECT_EQ(guard.count(), 0u);
}

// compute_joint_space is the joint-space part of compute, the same bits; complete_task_space
// then gives exactly compute's set. Each robot's task size picks its own fixed-size algebra
// (7×6, 6×6, 7×3, dynamic), so each is checked; no allocation on the cycle's path.
TEST_F(ModelTest, JointSpacePartThenTaskSpaceIsTheFullSet) {
  for (const std::string name : {"iiwa14", "iiwa14_6dof", "planar2", "planar3"}) {
    const RobotDescription robot = load(name);
    Model model(robot);
    ModelData full = model.make_data(), part = model.make_data();
    std::mt19937 rng(37);
    VectorN q, qd;
    for (int k = 0; k < 20; ++k) {
      random_state(robot.config, rng, q, qd);
      model.compute(q, qd, full);
      model.compute_joint_space(q, qd, part);
      EXPECT_EQ(part.tip_position, full.tip_position) << name;
      EXPECT_EQ(part.tip_rotation, full.tip_rotation) << name;
      EXPECT_EQ(part.J, full.J) << name;
      EXPECT_EQ(part.Jdot_qd, full.Jdot_qd) << name;
      EXPECT_EQ(part.M, full.M) << name;
      EXPECT_EQ(part.M_inv, full.M_inv) << name << " k=" << k;
      EXPECT_EQ(part.c, full.c) << name;
      EXPECT_EQ(part.g, full.g) << name;
      EXPECT_TRUE(part.task_singular) << name << ": the task-space part is marked not valid";
      EXPECT_TRUE(std::isnan(part.task_min_singular_value)) << name;
      model.complete_task_space(part);
      EXPECT_EQ(part.task_singular, full.task_singular) << name;
      EXPECT_EQ(part.task_min_singular_value, full.task_min_singular_value) << name;
      EXPECT_EQ(part.J_task, full.J_task) << name;
      EXPECT_EQ(part.task_inertia, full.task_inertia) << name << " k=" << k;
      EXPECT_EQ(part.dyn_consistent_inverse, full.dyn_consistent_inverse) << name;
      EXPECT_EQ(part.task_coriolis, full.task_coriolis) << name;
      EXPECT_EQ(part.task_gravity, full.task_gravity) << name;
      EXPECT_EQ(part.nullspace_projector, full.nullspace_projector) << name;
    }
    AllocationGuard guard;
    model.compute_joint_space(q, qd, part);
    model.complete_task_space(part);
    EXPECT_EQ(guard.count(), 0u) << name;
  }
}

}  // namespace
}  // namespace torquelab::testing
