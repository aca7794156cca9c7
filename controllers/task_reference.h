// The task space of a robot (which axes robot.yaml declares) and where the tip should be at one
// instant; the task error e = [p_d − p; log(R_d Rᵀ)] the laws act on. Header-only, allocation-free
// on the control path.
#pragma once

#include <array>
#include <cstdio>
#include <stdexcept>
#include <string>

#include "controllers/controller.h"
#include "controllers/so3.h"

namespace torquelab {

using Eigen::Matrix3d;
using Eigen::Vector3d;

/// The task space a robot declares (robot.yaml task_axes: rows of [v; ω], m ≤ n), as the
/// task-space plugins use it. Two kinds: all six axes (pose goals with a quaternion or RPY
/// orientation), or a subset of the position axes x, y, z (goals give the values of those axes,
/// in their order; orientation is no task, so it has no error). A plugin computes its law on the
/// six axes and keeps the declared rows: with per-axis gains that is the law on the subset.
struct TaskSpace {
  int m = 6;
  std::array<int, 6> axes{0, 1, 2, 3, 4, 5};
  bool full = true;                        // all six axes
  char label[32] = "x, y, z, rx, ry, rz";  // the declared axes by name (no allocation when refusing)
  /// From the robot's task_axes; throws std::runtime_error naming `plugin` and the axes when
  /// they are neither all six nor position-only.
  static TaskSpace from(const RobotConfig& c, const char* plugin) {
    TaskSpace t;
    t.m = static_cast<int>(c.task_axes.size());
    bool position_only = true;
    for (int i = 0; i < t.m; ++i) {
      t.axes[i] = c.task_axes[i];
      position_only = position_only && c.task_axes[i] < 3;
    }
    t.full = t.m == 6;
    std::snprintf(t.label, sizeof t.label, "%s", t.names().c_str());
    if (!t.full && !position_only)
      throw std::runtime_error(std::string(plugin) +
                               " needs task_axes of all six axes or of position axes only (x, y, z); robot '" + c.name +
                               "' declares " + t.names());
    return t;
  }
  /// "x, y" — the declared axes by name.
  std::string names() const {
    static const char* n[] = {"x", "y", "z", "rx", "ry", "rz"};
    std::string s;
    for (int i = 0; i < m; ++i) s += std::string(i ? ", " : "") + n[axes[i]];
    return s;
  }
  /// The declared rows of a six-axis vector.
  void select(const Vector6& v, VectorT& out) const {
    out.resize(m);
    for (int i = 0; i < m; ++i) out[i] = v[axes[i]];
  }
};

/// Where the tip should be at one instant: pose, twist [v; ω] and acceleration [a; α], base frame.
struct TaskReference {
  Vector3d p = Vector3d::Zero();
  Matrix3d R = Matrix3d::Identity();
  Vector6 twist = Vector6::Zero();
  Vector6 accel = Vector6::Zero();
};

/// Task error e = [p_d − p; log(R_d Rᵀ)] and its rate ė = [v_d − v; ω_d − ω] (base frame).
/// For a rotation error about a fixed axis, ė is exactly d/dt of the SO(3) error.
inline void task_error(const TaskReference& ref, const ModelData& m, Vector6& e, Vector6& edot) {
  e.head<3>() = ref.p - m.tip_position;
  e.tail<3>() = rotation_log(ref.R * m.tip_rotation.transpose());
  edot = ref.twist - m.tip_twist;
}

}  // namespace torquelab
