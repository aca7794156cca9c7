#include "model/model.h"

#include <cmath>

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

void Model::compute(const VectorN& q, const VectorN& qd, ModelData& d) {
  const int m = task_dim();
  d.q = q;
  d.qd = qd;
  engine_->compute(q.data(), qd.data(), kin_, &dyn_);
  fill_kinematics(d);
  d.M = Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(dyn_.M, n_, n_);
  d.c = Eigen::Map<const Eigen::VectorXd>(dyn_.c, n_);
  d.g = Eigen::Map<const Eigen::VectorXd>(dyn_.g, n_);

  // M is symmetric positive definite: invert through its Cholesky factor.
  Eigen::LLT<MatrixN> llt_M(d.M);
  d.M_inv.setIdentity(n_, n_);
  llt_M.solveInPlace(d.M_inv);

  for (int r = 0; r < m; ++r) d.J_task.row(r) = d.J.row(task_axes_[r]);
  VectorT jdot_qd_task(m);
  for (int r = 0; r < m; ++r) jdot_qd_task[r] = d.Jdot_qd[task_axes_[r]];

  Eigen::JacobiSVD<MatrixTN> svd(d.J_task);
  d.task_min_singular_value = svd.singularValues()[std::min(m, n_) - 1];
  if (m > n_) d.task_min_singular_value = 0;
  const double scale = std::max(1.0, svd.singularValues()[0]);
  d.task_singular = !(d.task_min_singular_value > 1e-9 * scale);
  if (d.task_singular) {
    d.task_inertia.setZero(m, m);
    d.dyn_consistent_inverse.setZero(n_, m);
    d.task_coriolis.setZero(m);
    d.task_gravity.setZero(m);
    d.nullspace_projector.setIdentity(n_, n_);
    return;
  }
  // Λ⁻¹ = J M⁻¹ Jᵀ (mobility matrix), Λ its inverse; J̄ = M⁻¹ Jᵀ Λ.
  const MatrixNT Minv_Jt = d.M_inv * d.J_task.transpose();
  const MatrixT mobility = d.J_task * Minv_Jt;
  Eigen::LLT<MatrixT> llt_L(mobility);
  d.task_inertia.setIdentity(m, m);
  llt_L.solveInPlace(d.task_inertia);
  d.dyn_consistent_inverse.noalias() = Minv_Jt * d.task_inertia;
  d.task_coriolis.noalias() = d.dyn_consistent_inverse.transpose() * d.c;
  d.task_coriolis.noalias() -= d.task_inertia * jdot_qd_task;
  d.task_gravity.noalias() = d.dyn_consistent_inverse.transpose() * d.g;
  d.nullspace_projector.setIdentity(n_, n_);
  d.nullspace_projector.noalias() -= d.J_task.transpose() * d.dyn_consistent_inverse.transpose();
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
