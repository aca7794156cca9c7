// The reach of an arm, as a pose goal checks it: a sphere about the shoulder.
#pragma once

#include <string>

#include "controllers/controller.h"

namespace torquelab {

using Eigen::Matrix3d;
using Eigen::Vector3d;

/// Reach of the arm: a sphere about the shoulder the tip cannot leave.
struct Workspace {
  Vector3d centre = Vector3d::Zero();  // m, base frame: the shoulder
  double radius = 0;                   // m: shoulder to the tip of the stretched arm (q = 0)
  /// From the model at q = 0 (the stretched arm): the shoulder is the frame of the second
  /// joint's child link when the first two joint axes intersect at an angle (iiwa), else (first
  /// two axes parallel: a planar arm) the first joint's child link; the radius is its distance
  /// to the stretched arm's tip. Builds a model: call in configure().
  void configure(const RobotDescription& robot) {
    Model local(robot);
    ModelData d = local.make_data();
    const int n = robot.config.num_joints();
    local.compute_kinematics(VectorN::Zero(n), VectorN::Zero(n), d);
    const Vector3d stretched = d.tip_position;
    // The shoulder: where the first joint's axis meets the second joint (frame of link 1's
    // child), unless the first two axes are parallel (a planar arm): then the first joint.
    std::string shoulder = robot.joints[robot.actuated[0]].child;
    if (n >= 2) {
      const JointSpec& j1 = robot.joints[robot.actuated[0]];
      const JointSpec& j2 = robot.joints[robot.actuated[1]];
      const Vector3d a1 =
          local.frame_pose(VectorN::Zero(n), j1.child).linear() * Vector3d(j1.axis[0], j1.axis[1], j1.axis[2]);
      const Vector3d a2 =
          local.frame_pose(VectorN::Zero(n), j2.child).linear() * Vector3d(j2.axis[0], j2.axis[1], j2.axis[2]);
      if (a1.cross(a2).norm() > 1e-9) shoulder = j2.child;
    }
    centre = local.frame_pose(VectorN::Zero(n), shoulder).translation();
    radius = (stretched - centre).norm();
  }
  /// Whether p (m, base frame) lies within `margin` × the reach.
  bool contains(const Vector3d& p, double margin = 0.98) const { return (p - centre).norm() <= margin * radius; }
};

}  // namespace torquelab
