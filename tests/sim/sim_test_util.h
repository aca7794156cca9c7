// Shared helpers for the simulator tests.
#pragma once

#include <string>

#include "model/model.h"
#include "robots/description/robot.h"
#include "sim/plant.h"

namespace torquelab::sim::test {

/// The shipped robot as its file says: a realistic plant (sensor, drive and friction effects).
inline RobotDescription realistic_robot(const std::string& name) {
  return load_robot(std::string(TORQUELAB_SOURCE_DIR) + "/robots/" + name + "/robot.yaml");
}
/// The shipped robot with its real-arm effects off (`sim: plant: ideal`'s plant) but not the
/// switch itself, so that a test can turn on the one effect it checks.
inline RobotDescription robot(const std::string& name) {
  RobotDescription r = realistic_robot(name);
  r.config.sim = ideal_sim(r.config.sim);
  r.config.sim.ideal = false;
  return r;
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
