// Shared helpers for the simulator tests.
#pragma once

#include <string>

#include "model/model.h"
#include "robots/description/robot.h"
#include "sim/plant.h"

namespace torquelab::sim::test {

inline RobotDescription robot(const std::string& name) {
  return load_robot(std::string(TORQUELAB_SOURCE_DIR) + "/robots/" + name + "/robot.yaml");
}

/// Plant with every dissipative or contact element off.
inline PlantOptions conservative_options(double dt = 1e-3) {
  PlantOptions o;
  o.dt = dt;
  o.damping = false;
  o.friction = false;
  o.joint_stops = false;
  o.table = false;
  o.sensor_noise = false;
  o.encoder_quantisation = false;
  return o;
}

inline VectorN true_q(const Plant& p) {
  VectorN q(p.num_joints()), qd(p.num_joints());
  p.true_joint_state(q.data(), qd.data());
  return q;
}
inline VectorN true_qd(const Plant& p) {
  VectorN q(p.num_joints()), qd(p.num_joints());
  p.true_joint_state(q.data(), qd.data());
  return qd;
}

}  // namespace torquelab::sim::test
