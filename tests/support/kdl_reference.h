// Second, independent implementation of the rigid-body model: orocos KDL on the same URDF
// (kdl_parser). Test-only (bench_model has its own KDL set). Same conventions as torquelab::Model:
// M q̈ + c + g = τ, J rows [v; ω] in the base frame at the tip origin.
#pragma once

#include <Eigen/Dense>
#include <memory>
#include <string>

#include "model/model_engine.h"
#include "robots/description/robot.h"

namespace torquelab::testing {

struct KdlResult {
  Eigen::Vector3d position;
  Eigen::Matrix3d rotation;
  Eigen::MatrixXd J, M;
  Eigen::VectorXd c, g;
  Eigen::Matrix<double, 6, 1> Jdot_qd;
};

class KdlReference {
 public:
  /// Chain base → tip of the URDF; gravity in the base frame. Throws std::runtime_error.
  KdlReference(const std::string& urdf_file, const std::string& base, const std::string& tip,
               const Eigen::Vector3d& gravity);
  ~KdlReference();
  int num_joints() const;
  /// All quantities (allocation-free after the first call).
  void compute(const Eigen::VectorXd& q, const Eigen::VectorXd& qd, KdlResult& out);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace torquelab::testing
