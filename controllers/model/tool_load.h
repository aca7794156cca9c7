// The tool's static load on the wrist F/T sensor, the contact wrench that remains when it is
// removed, and the rigid tip-to-sensor transform. One home for the compensation the hybrid controller, the supervisor's
// contact-force reflex and the HAL's own reflex all use.
//
// The sensor reads the wrench the tool exerts on the flange (wrench_t), in the sensor frame S.
// The tool is rigid and (quasi-)static: reading = its weight + what the environment pushes on
// it, so
//   f_c = f_s − m R_Sᵀ g,     t_c = t_s − c_S × (m R_Sᵀ g)
// is the environment's wrench on the tool, in S, about the sensor origin (m the tool mass,
// c_S its centre of mass in S, g the gravity vector in the base frame, R_S = R_base_sensor).
// Inertial forces of an accelerating tool are not compensated (0.5 kg at 10 m/s² is 5 N).
#pragma once

#include <Eigen/Geometry>

#include "model/model.h"

namespace torquelab {

struct ToolLoad {
  double mass = 0;                                       // kg
  Eigen::Vector3d com_sensor = Eigen::Vector3d::Zero();  // m, tool COM in the sensor frame
  Eigen::Vector3d tip_sensor = Eigen::Vector3d::Zero();  // m, the tip (task point) in the sensor frame
  Eigen::Isometry3d tip_to_sensor =
      Eigen::Isometry3d::Identity();  // X_tip_sensor: the sensor frame in tip coordinates (rigid)
  Eigen::Matrix3d R_tip_sensor = Eigen::Matrix3d::Identity();  // its rotation: sensor axes in tip axes
  Eigen::Vector3d gravity = Eigen::Vector3d::Zero();           // m/s², base frame

  /// From robot.yaml + URDF (tool_frame's link mass and COM, sensor_frame, tip). Call off the
  /// control path (builds a model). A robot without a sensor gives a zero load.
  static ToolLoad from_robot(const RobotDescription& robot) {
    ToolLoad t;
    const RobotConfig& c = robot.config;
    if (!c.has_ft_sensor()) return t;
    Model local(robot);
    const VectorN q0 = VectorN::Zero(c.num_joints());
    const Eigen::Isometry3d X_s = local.frame_pose(q0, c.sensor_frame);
    const Eigen::Isometry3d X_tool = local.frame_pose(q0, c.tool_frame);
    const Eigen::Isometry3d X_tip = local.frame_pose(q0, local.tip_frame());
    const LinkSpec* tool = robot.find_link(c.tool_frame);
    t.mass = tool ? tool->mass : 0;
    if (tool) t.com_sensor = X_s.inverse() * (X_tool * Eigen::Vector3d(tool->com[0], tool->com[1], tool->com[2]));
    t.tip_sensor = X_s.inverse() * X_tip.translation();
    // The sensor sits rigidly beyond the last joint: X_tip_sensor is the same at any q.
    t.tip_to_sensor = X_tip.inverse() * X_s;
    t.R_tip_sensor = X_tip.linear().transpose() * X_s.linear();
    t.gravity = Eigen::Vector3d(c.gravity[0], c.gravity[1], c.gravity[2]);
    return t;
  }

  /// R_base_sensor from the tip's orientation R_base_tip (ModelData::tip_rotation).
  Eigen::Matrix3d sensor_rotation(const Eigen::Matrix3d& R_base_tip) const { return R_base_tip * R_tip_sensor; }

  /// The environment's wrench on the tool [f; t], sensor frame, about the sensor origin, from
  /// a reading [f_s; t_s] (sensor frame) at sensor orientation R_S. Allocation-free.
  Vector6 contact_at_sensor(const Vector6& reading, const Eigen::Matrix3d& R_S) const {
    const Eigen::Vector3d weight = R_S.transpose() * (mass * gravity);
    Vector6 w;
    w.head<3>() = reading.head<3>() - weight;
    w.tail<3>() = reading.tail<3>() - com_sensor.cross(weight);
    return w;
  }
};

}  // namespace torquelab
