// The rigid-body engine under Model: plain arrays in, plain arrays out, so neither Eigen nor
// Simbody leaks across (they must not share a translation unit). Two implementations:
//  - Simbody (model_engine_simbody.cpp): the URDF built into a Simbody system of its own.
//    Exact, but Simbody 3.7 allocates inside realize() and the Jacobian/residual calls
//    (~77 heap allocations per full set on iiwa14), so it is not fit for the control path.
//  - Recursive (model_engine_recursive.cpp): recursive Newton–Euler (c, J̇q̇) and the
//    composite-rigid-body algorithm (M, g) on the serial chain in fixed-capacity Eigen
//    storage; allocation-free. The default; cross-checked against the
//    Simbody engine and against KDL in tests/model.
// Not thread-safe: one engine per thread.
#pragma once

#include <memory>
#include <string>

#include "robots/description/robot.h"

namespace torquelab {

inline constexpr int kMaxJoints = 8;

/// Raw per-cycle results, row-major. Convention M q̈ + c + g = τ; J rows [v; ω] in the base
/// frame at the tip origin.
struct RawKinematics {
  double position[3];        // m, tip origin in the base frame
  double rotation[9];        // R_base_tip, row-major
  double J[6 * kMaxJoints];  // 6×n row-major, [v; ω]
  double Jdot_qd[6];         // [v̇; ω̇] bias, m/s², rad/s²
};
struct RawDynamics {
  double M[kMaxJoints * kMaxJoints];  // n×n row-major
  double c[kMaxJoints];               // Coriolis/centrifugal, N·m
  double g[kMaxJoints];               // gravity torque, N·m
};

enum class EngineKind { Recursive, Simbody };

class ModelEngine {
 public:
  virtual ~ModelEngine() = default;
  virtual int num_joints() const = 0;
  /// Sets (q, q̇) and fills kinematics (always) and dynamics (when `dyn` is not null).
  virtual void compute(const double* q, const double* qd, RawKinematics& kin, RawDynamics* dyn) = 0;
  /// Pose of any named URDF frame at q (base frame); for tools and tests.
  virtual void frame_pose(const double* q, const std::string& frame, double position[3], double rotation[9]) = 0;
};

std::unique_ptr<ModelEngine> make_simbody_engine(const RobotDescription& robot, const std::string& tip_frame);
std::unique_ptr<ModelEngine> make_recursive_engine(const RobotDescription& robot, const std::string& tip_frame);
inline std::unique_ptr<ModelEngine> make_engine(EngineKind kind, const RobotDescription& robot,
                                                const std::string& tip_frame) {
  return kind == EngineKind::Simbody ? make_simbody_engine(robot, tip_frame) : make_recursive_engine(robot, tip_frame);
}

}  // namespace torquelab
