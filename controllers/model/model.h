// The robot model: for (q, q̇) it gives the tip pose, Jacobian and the joint- and task-space
// dynamics of docs/architecture.md §1 (Pinocchio style: a Model plus a preallocated ModelData).
//
//   M(q) q̈ + c(q, q̇) + g(q) = τ          joint space
//   J  (6×n, rows [v; ω], base frame, at the tip origin),  ẍ = J q̈ + J̇ q̇
//   Λ  = (J_t M⁻¹ J_tᵀ)⁻¹                task inertia (J_t = task rows of J, m×n)
//   J̄  = M⁻¹ J_tᵀ Λ                     dynamically consistent inverse (n×m)
//   μ  = J̄ᵀ c − Λ J̇_t q̇,  p = J̄ᵀ g     task Coriolis/centrifugal and gravity
//   Nᵀ = I − J_tᵀ J̄ᵀ                    null-space projector for torques (n×n)
//
// Sizes are bounded (at most kMaxJoints joints, 6 task axes), so every matrix lives inside
// ModelData without heap allocation; compute() allocates nothing. Not thread-safe.
#pragma once

#include <Eigen/Dense>
#include <memory>
#include <string>
#include <vector>

#include "model/model_engine.h"
#include "robots/description/robot.h"

namespace torquelab {

using VectorN = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kMaxJoints, 1>;
using MatrixN = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, kMaxJoints, kMaxJoints>;
using Matrix6N = Eigen::Matrix<double, 6, Eigen::Dynamic, 0, 6, kMaxJoints>;
using MatrixTN = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, 6, kMaxJoints>;  // m×n
using MatrixNT = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, kMaxJoints, 6>;  // n×m
using MatrixT = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, 6, 6>;            // m×m
using VectorT = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, 6, 1>;                         // m
using Vector6 = Eigen::Matrix<double, 6, 1>;
using Matrix6 = Eigen::Matrix<double, 6, 6>;

/// Everything the model computes for one (q, q̇). Task quantities use the robot's task axes.
struct ModelData {
  VectorN q, qd;
  Eigen::Vector3d tip_position;        // m, base frame
  Eigen::Matrix3d tip_rotation;        // R_base_tip
  Eigen::Quaterniond tip_quaternion;   // same rotation, w ≥ 0
  Matrix6N J;                          // 6×n [v; ω]
  Vector6 Jdot_qd;                     // J̇ q̇, [v̇; ω̇]
  Vector6 tip_twist;                   // J q̇, [v; ω]
  MatrixN M, M_inv;                    // joint inertia and its inverse
  VectorN c, g;                        // N·m
  MatrixTN J_task;                     // rows task_axes of J
  MatrixT task_inertia;                // Λ
  MatrixNT dyn_consistent_inverse;     // J̄
  VectorT task_coriolis;               // μ
  VectorT task_gravity;                // p
  MatrixN nullspace_projector;         // Nᵀ
  double task_min_singular_value = 0;  // smallest singular value of J_task (0 = singular)
  bool task_singular = false;          // Λ⁻¹ not invertible: Λ, J̄, μ, p, Nᵀ not valid

  void resize(int n, int m);
};

void compute_task_space(const std::vector<int>& task_axes, bool singularity_measure, ModelData& d);

class Model {
 public:
  /// Builds the model of `robot` with the task point at `tip_frame` ("" = the config's tip).
  /// The recursive engine is allocation-free; the Simbody engine is the cross-check.
  explicit Model(const RobotDescription& robot, const std::string& tip_frame = "",
                 EngineKind engine = EngineKind::Recursive);
  /// With an engine of the caller's (e.g. a second library, for comparison benchmarks).
  Model(const RobotDescription& robot, const std::string& tip_frame, std::unique_ptr<ModelEngine> engine);
  ~Model();

  int num_joints() const { return n_; }
  int task_dim() const { return static_cast<int>(task_axes_.size()); }
  const RobotDescription& robot() const { return robot_; }
  const std::string& tip_frame() const { return tip_frame_; }
  ModelData make_data() const;

  /// The full per-cycle set, the singularity measure σ_min(J_task) included. Pre: q, qd have
  /// num_joints() entries. Allocation-free with the recursive engine.
  void compute(const VectorN& q, const VectorN& qd, ModelData& d);
  /// The same set; with `singularity_measure` false the SVD of J_task is skipped:
  /// task_min_singular_value is then NaN and task_singular comes from the Cholesky factor of
  /// Λ⁻¹ (fails, or a pivot below 1e-9 of the largest). For callers that never read σ_min.
  void compute(const VectorN& q, const VectorN& qd, ModelData& d, bool singularity_measure);
  /// The joint-space part alone: pose, J, J̇q̇, M, M⁻¹, c, g. The task-space members are not
  /// computed: task_singular is set and task_min_singular_value is NaN, the rest keep what they
  /// held. For controllers that read no task-space quantity (kJointSpaceModelOnly); the
  /// supervisor skips Λ, J̄, μ, p, Nᵀ and σ_min while only such controllers run.
  void compute_joint_space(const VectorN& q, const VectorN& qd, ModelData& d);
  /// After compute_joint_space: the task-space part from d's M, c, g, J, J̇q̇, so that d holds
  /// exactly what compute(q, qd, d) would have given.
  void complete_task_space(ModelData& d) const { compute_task_space(task_axes_, true, d); }
  /// Only pose, J, J̇q̇ (no dynamics).
  void compute_kinematics(const VectorN& q, const VectorN& qd, ModelData& d);
  /// Pose of any URDF frame at q.
  Eigen::Isometry3d frame_pose(const VectorN& q, const std::string& frame);

 private:
  void fill_kinematics(ModelData& d);
  void compute_dynamics(const VectorN& q, const VectorN& qd, ModelData& d);  // pose, J, J̇q̇, M, c, g
  RobotDescription robot_;
  std::string tip_frame_;
  std::vector<int> task_axes_;
  int n_;
  std::unique_ptr<ModelEngine> engine_;
  RawKinematics kin_{};
  RawDynamics dyn_{};
};

/// The task-space part of Model::compute from d's M, c, g, J and J̇q̇ (d sized by make_data()):
/// J_task, M⁻¹, Λ, J̄, μ, p, Nᵀ, and σ_min(J_task) when `singularity_measure`. Exposed so that
/// benchmarks run other engines' M, c, g, J through the very same algebra. Allocation-free.
void compute_task_space(const std::vector<int>& task_axes, bool singularity_measure, ModelData& d);

/// Task inertia a Moore–Penrose (A = I) "inverse" would give: (J_t J_tᵀ)⁻¹ (Jᵀ)⁺ M J⁺-style,
/// i.e. J⁺ᵀ M J⁺ with J⁺ = J_tᵀ (J_t J_tᵀ)⁻¹. Physically wrong for redundant arms (lecture's
/// point); for comparison only.
MatrixT moore_penrose_task_inertia(const ModelData& d);

// ---- orientation maps (docs/architecture.md §1) ----

/// RPY angles (γ, β, α) = (roll, pitch, yaw) of R = Rz(α) Ry(β) Rx(γ) (URDF convention).
Eigen::Vector3d rpy_from_rotation(const Eigen::Matrix3d& R);
Eigen::Matrix3d rotation_from_rpy(const Eigen::Vector3d& rpy);

/// J_R with d/dt(rpy) = J_R(rpy) ω (ω in the base frame). Returns false, and leaves J_R
/// untouched, when |cos β| < tol (β = ±90°: the map is singular).
bool rpy_rate_map(const Eigen::Vector3d& rpy, Eigen::Matrix3d& J_R, double tol = 1e-6);

/// 4×3 J_R with λ̇ = J_R(λ) ω for a unit quaternion λ = (w, x, y, z), ω in the base frame.
Eigen::Matrix<double, 4, 3> quaternion_rate_map(const Eigen::Quaterniond& q);

}  // namespace torquelab
