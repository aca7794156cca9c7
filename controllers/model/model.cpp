#include "model/model.h"

#include <cmath>
#include <limits>

namespace torquelab {

void ModelData::resize(int n, int m) {
  q.setZero(n);
  qd.setZero(n);
  J.setZero(6, n);
  M.setZero(n, n);
  M_inv.setZero(n, n);
  c.setZero(n);
  g.setZero(n);
  J_task.setZero(m, n);
  task_inertia.setZero(m, m);
  dyn_consistent_inverse.setZero(n, m);
  task_coriolis.setZero(m);
  task_gravity.setZero(m);
  nullspace_projector.setZero(n, n);
  tip_position.setZero();
  tip_rotation.setIdentity();
  tip_quaternion.setIdentity();
  Jdot_qd.setZero();
  tip_twist.setZero();
}

Model::Model(const RobotDescription& robot, const std::string& tip_frame, EngineKind engine)
    : robot_(robot),
      tip_frame_(tip_frame.empty() ? robot.config.tip_frame : tip_frame),
      task_axes_(robot.config.task_axes),
      n_(robot.config.num_joints()) {
  if (!robot_.find_link(tip_frame_))
    throw RobotConfigError("tip frame '" + tip_frame_ + "' is not a link of robot '" + robot.config.name + "'");
  engine_ = make_engine(engine, robot_, tip_frame_);
}

Model::Model(const RobotDescription& robot, const std::string& tip_frame, std::unique_ptr<ModelEngine> engine)
    : robot_(robot),
      tip_frame_(tip_frame.empty() ? robot.config.tip_frame : tip_frame),
      task_axes_(robot.config.task_axes),
      n_(robot.config.num_joints()),
      engine_(std::move(engine)) {
  if (!engine_ || engine_->num_joints() != n_)
    throw RobotConfigError("model engine for '" + robot.config.name + "' has the wrong joint count");
}

Model::~Model() = default;

ModelData Model::make_data() const {
  ModelData d;
  d.resize(n_, task_dim());
  return d;
}

void Model::fill_kinematics(ModelData& d) {
  d.tip_position = Eigen::Map<const Eigen::Vector3d>(kin_.position);
  d.tip_rotation = Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(kin_.rotation);
  d.tip_quaternion = Eigen::Quaterniond(d.tip_rotation);
  if (d.tip_quaternion.w() < 0) d.tip_quaternion.coeffs() *= -1;
  d.J = Eigen::Map<const Eigen::Matrix<double, 6, Eigen::Dynamic, Eigen::RowMajor>>(kin_.J, 6, n_);
  d.Jdot_qd = Eigen::Map<const Vector6>(kin_.Jdot_qd);
  d.tip_twist.noalias() = d.J * d.qd;
}

void Model::compute_kinematics(const VectorN& q, const VectorN& qd, ModelData& d) {
  d.q = q;
  d.qd = qd;
  engine_->compute(q.data(), qd.data(), kin_, nullptr);
  fill_kinematics(d);
}

namespace {

// An R×C block: fixed-size when R and C are known, else bounded-dynamic (no heap).
template <int R, int C>
using Mat = Eigen::Matrix<double, R, C, 0, R == Eigen::Dynamic ? kMaxJoints : R, C == Eigen::Dynamic ? kMaxJoints : C>;

// A⁻¹ = L⁻ᵀ L⁻¹ from A's Cholesky factor (lower triangle of `llt`, as Eigen::LLT stores it):
// L⁻¹ by forward substitution, then one product. Small fixed sizes unroll; Eigen's solve with
// an identity right-hand side would take the blocked general path.
template <typename Factor, typename Out>
void spd_inverse(const Factor& llt, Out& inv) {
  using Mat = typename Factor::PlainObject;
  const int k = static_cast<int>(llt.rows());
  Mat L_inv = Mat::Zero(k, k);
  for (int j = 0; j < k; ++j) {
    L_inv(j, j) = 1.0 / llt(j, j);
    for (int i = j + 1; i < k; ++i) {
      double s = 0;
      for (int l = j; l < i; ++l) s += llt(i, l) * L_inv(l, j);
      L_inv(i, j) = -s / llt(i, i);
    }
  }
  inv.noalias() = L_inv.transpose() * L_inv;
}

// M⁻¹ through M's Cholesky factor, as task_space computes it (the same bits).
template <int N>
void joint_inverse(ModelData& d) {
  const int n = static_cast<int>(d.M.rows());
  using MatN = Mat<N, N>;
  const Eigen::Map<const MatN> M(d.M.data(), n, n);
  Eigen::Map<MatN> M_inv(d.M_inv.data(), n, n);
  const Eigen::LLT<MatN> llt_M(M);
  spd_inverse(llt_M.matrixLLT(), M_inv);
}

// The task-space set from M, c, g, J, J̇q̇ (model.h's formulas) with N joints and T task
// axes known at compile time, or Dynamic. One Cholesky factor of M gives M⁻¹; one of
// Λ⁻¹ = J_t M⁻¹ J_tᵀ gives Λ, from which J̄ᵀ = Λ (J_t M⁻¹), μ, p and Nᵀ follow by products.
template <int N, int T>
void task_space(const std::vector<int>& axes, bool singularity_measure, ModelData& d) {
  const int n = static_cast<int>(d.M.rows()), m = static_cast<int>(axes.size());
  using MatN = Mat<N, N>;
  using MatTN = Mat<T, N>;
  using MatT = Mat<T, T>;
  using VecT = Eigen::Matrix<double, T, 1, 0, T == Eigen::Dynamic ? 6 : T, 1>;
  const Eigen::Map<const MatN> M(d.M.data(), n, n);
  Eigen::Map<MatN> M_inv(d.M_inv.data(), n, n);
  Eigen::Map<MatTN> J_t(d.J_task.data(), m, n);
  for (int r = 0; r < m; ++r) J_t.row(r) = d.J.row(axes[r]);
  VecT jdot_qd(m);
  for (int r = 0; r < m; ++r) jdot_qd[r] = d.Jdot_qd[axes[r]];

  // M is symmetric positive definite: invert through its Cholesky factor.
  const Eigen::LLT<MatN> llt_M(M);
  spd_inverse(llt_M.matrixLLT(), M_inv);

  const MatTN J_Minv = J_t * M_inv;  // (M⁻¹ J_tᵀ)ᵀ
  MatT mobility(m, m);
  mobility.noalias() = J_Minv * J_t.transpose();
  Eigen::LLT<MatT> llt_L(mobility);
  if (singularity_measure) {
    // σ(J_t)² are the eigenvalues of J_t J_tᵀ; their round-off (~ε σ_max²) is a relative error
    // of σ_min of about ε (σ_max/σ_min)², ≤ 1e-9 while σ_min ≥ 1e-3 σ_max. Below that, near a
    // singularity, σ comes from a Jacobi SVD of R in J_tᵀ = Q R, accurate to ε σ_max.
    double s_min = 0, s_max = 0;
    if (m <= n) {
      const MatT G = J_t * J_t.transpose();
      const Eigen::SelfAdjointEigenSolver<MatT> eig(G, Eigen::EigenvaluesOnly);
      s_max = std::sqrt(std::max(0.0, eig.eigenvalues()[m - 1]));
      s_min = std::sqrt(std::max(0.0, eig.eigenvalues()[0]));
      if (!(s_min >= 1e-3 * s_max)) {
        const Eigen::HouseholderQR<Mat<N, T>> qr(J_t.transpose());
        const MatT R = qr.matrixQR().topRows(m).template triangularView<Eigen::Upper>();
        const Eigen::JacobiSVD<MatT, Eigen::NoQRPreconditioner> svd(R);
        s_min = svd.singularValues()[m - 1];
        s_max = svd.singularValues()[0];
      }
    }
    d.task_min_singular_value = s_min;
    d.task_singular = !(s_min > 1e-9 * std::max(1.0, s_max));
  } else {
    // No measure asked: singular when the Cholesky of Λ⁻¹ fails or a pivot is ~0.
    d.task_min_singular_value = std::numeric_limits<double>::quiet_NaN();
    const auto diag = llt_L.matrixLLT().diagonal();
    d.task_singular =
        llt_L.info() != Eigen::Success || !(diag.minCoeff() > 1e-9 * std::max(1.0, diag.maxCoeff()) && m <= n);
  }
  Eigen::Map<MatT> Lambda(d.task_inertia.data(), m, m);
  Eigen::Map<Mat<N, T>> Jbar(d.dyn_consistent_inverse.data(), n, m);
  Eigen::Map<VecT> mu(d.task_coriolis.data(), m), p(d.task_gravity.data(), m);
  Eigen::Map<MatN> NT(d.nullspace_projector.data(), n, n);
  if (d.task_singular) {
    Lambda.setZero();
    Jbar.setZero();
    mu.setZero();
    p.setZero();
    NT.setIdentity();
    return;
  }
  spd_inverse(llt_L.matrixLLT(), Lambda);
  const MatTN JbarT = Lambda * J_Minv;  // J̄ᵀ = Λ J_t M⁻¹
  Jbar = JbarT.transpose();
  const Eigen::Map<const Mat<N, 1>> c(d.c.data(), n), g(d.g.data(), n);
  mu.noalias() = JbarT * c;
  mu.noalias() -= Lambda * jdot_qd;
  p.noalias() = JbarT * g;
  NT.setIdentity();
  NT.noalias() -= J_t.transpose() * JbarT;
}

}  // namespace

void Model::compute(const VectorN& q, const VectorN& qd, ModelData& d) { compute(q, qd, d, true); }

void Model::compute_dynamics(const VectorN& q, const VectorN& qd, ModelData& d) {
  d.q = q;
  d.qd = qd;
  engine_->compute(q.data(), qd.data(), kin_, &dyn_);
  fill_kinematics(d);
  d.M = Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(dyn_.M, n_, n_);
  d.c = Eigen::Map<const Eigen::VectorXd>(dyn_.c, n_);
  d.g = Eigen::Map<const Eigen::VectorXd>(dyn_.g, n_);
}

void Model::compute(const VectorN& q, const VectorN& qd, ModelData& d, bool singularity_measure) {
  compute_dynamics(q, qd, d);
  compute_task_space(task_axes_, singularity_measure, d);
}

void Model::compute_joint_space(const VectorN& q, const VectorN& qd, ModelData& d) {
  compute_dynamics(q, qd, d);
  // The sizes compute_task_space dispatches on, so that M⁻¹ is computed by the same code.
  const auto m = task_axes_.size();
  if (n_ == 7 && (m == 6 || m == 3))
    joint_inverse<7>(d);
  else if (n_ == 6 && m == 6)
    joint_inverse<6>(d);
  else
    joint_inverse<Eigen::Dynamic>(d);
  d.task_min_singular_value = std::numeric_limits<double>::quiet_NaN();
  d.task_singular = true;
}

void compute_task_space(const std::vector<int>& task_axes, bool singularity_measure, ModelData& d) {
  // Fixed-size algebra for the shipped arms' sizes, bounded-dynamic for the rest.
  const auto n = d.M.rows();
  const auto m = task_axes.size();
  if (n == 7 && m == 6)
    task_space<7, 6>(task_axes, singularity_measure, d);
  else if (n == 6 && m == 6)
    task_space<6, 6>(task_axes, singularity_measure, d);
  else if (n == 7 && m == 3)
    task_space<7, 3>(task_axes, singularity_measure, d);
  else
    task_space<Eigen::Dynamic, Eigen::Dynamic>(task_axes, singularity_measure, d);
}

Eigen::Isometry3d Model::frame_pose(const VectorN& q, const std::string& frame) {
  double p[3], R[9];
  engine_->frame_pose(q.data(), frame, p, R);
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  X.linear() = Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(R);
  X.translation() = Eigen::Map<const Eigen::Vector3d>(p);
  return X;
}

MatrixT moore_penrose_task_inertia(const ModelData& d) {
  const MatrixT JJt = d.J_task * d.J_task.transpose();
  const MatrixNT J_pinv = d.J_task.transpose() * JJt.inverse();
  return J_pinv.transpose() * d.M * J_pinv;
}

Eigen::Vector3d rpy_from_rotation(const Eigen::Matrix3d& R) {
  const double pitch = std::atan2(-R(2, 0), std::hypot(R(0, 0), R(1, 0)));
  const double roll = std::atan2(R(2, 1), R(2, 2));
  const double yaw = std::atan2(R(1, 0), R(0, 0));
  return {roll, pitch, yaw};
}

Eigen::Matrix3d rotation_from_rpy(const Eigen::Vector3d& rpy) {
  return (Eigen::AngleAxisd(rpy[2], Eigen::Vector3d::UnitZ()) * Eigen::AngleAxisd(rpy[1], Eigen::Vector3d::UnitY()) *
          Eigen::AngleAxisd(rpy[0], Eigen::Vector3d::UnitX()))
      .toRotationMatrix();
}

bool rpy_rate_map(const Eigen::Vector3d& rpy, Eigen::Matrix3d& J_R, double tol) {
  // ω = E(rpy) d(rpy)/dt with E = [Rz Ry e_x, Rz e_y, e_z]; J_R = E⁻¹.
  const double cb = std::cos(rpy[1]), sb = std::sin(rpy[1]);
  const double ca = std::cos(rpy[2]), sa = std::sin(rpy[2]);
  if (std::abs(cb) < tol) return false;
  J_R << ca / cb, sa / cb, 0, -sa, ca, 0, ca * sb / cb, sa * sb / cb, 1;
  return true;
}

Eigen::Matrix<double, 4, 3> quaternion_rate_map(const Eigen::Quaterniond& q) {
  // λ̇ = ½ ω ⊗ λ (ω in the base frame).
  Eigen::Matrix<double, 4, 3> J;
  const double w = q.w(), x = q.x(), y = q.y(), z = q.z();
  J << -x, -y, -z, w, z, -y, -z, w, x, y, -x, w;
  return 0.5 * J;
}

}  // namespace torquelab
