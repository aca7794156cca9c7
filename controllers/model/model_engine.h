// The rigid-body engine under Model: plain arrays in, plain arrays out, so neither Eigen nor
// Simbody leaks across (they must not share a translation unit). Implemented with Simbody
// in model_engine_simbody.cpp. Not thread-safe: one engine per thread.
#pragma once

#include <memory>
#include <string>

#include "model/robot.h"

namespace torquelab {

inline constexpr int kMaxJoints = 8;

/// Raw per-cycle results, row-major. Convention M q̈ + c + g = τ; J rows [v; ω] in the base
/// frame at the tip origin.
struct RawKinematics {
  double position[3];            // m, tip origin in the base frame
  double rotation[9];            // R_base_tip, row-major
  double J[6 * kMaxJoints];      // 6×n row-major, [v; ω]
  double Jdot_qd[6];             // [v̇; ω̇] bias, m/s², rad/s²
};
struct RawDynamics {
  double M[kMaxJoints * kMaxJoints];  // n×n row-major
  double c[kMaxJoints];               // Coriolis/centrifugal, N·m
  double g[kMaxJoints];               // gravity torque, N·m
};

class ModelEngine {
 public:
  ModelEngine(const RobotDescription& robot, const std::string& tip_frame);
  ~ModelEngine();
  ModelEngine(const ModelEngine&) = delete;
  ModelEngine& operator=(const ModelEngine&) = delete;

  int num_joints() const;
  /// Sets (q, q̇) and fills kinematics (always) and dynamics (when `dyn` is not null).
  void compute(const double* q, const double* qd, RawKinematics& kin, RawDynamics* dyn);
  /// Pose of any named URDF frame at q (base frame); for tools and tests.
  void frame_pose(const double* q, const std::string& frame, double position[3], double rotation[9]);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace torquelab
