#pragma once

#include <filesystem>
#include <random>
#include <string>

#include "model/model.h"

namespace torquelab::testing {

inline std::filesystem::path source_dir() { return TORQUELAB_SOURCE_DIR; }
inline std::filesystem::path robot_yaml(const std::string& name) {
  return source_dir() / "robots" / name / "robot.yaml";
}

/// Random configuration inside the joint limits (shrunk by `margin`) and velocity in ±vmax.
inline void random_state(const RobotConfig& c, std::mt19937& rng, VectorN& q, VectorN& qd, double vmax = 1.0,
                         double margin = 0.2) {
  const int n = c.num_joints();
  q.resize(n);
  qd.resize(n);
  for (int i = 0; i < n; ++i) {
    std::uniform_real_distribution<double> dq(c.joints[i].position_min + margin, c.joints[i].position_max - margin);
    std::uniform_real_distribution<double> dv(-vmax, vmax);
    q[i] = dq(rng);
    qd[i] = dv(rng);
  }
}

/// max |a − b| / max(1, max |b|): relative to the scale of the reference.
template <typename A, typename B>
double rel_err(const A& a, const B& b) {
  return (a - b).cwiseAbs().maxCoeff() / std::max(1.0, b.cwiseAbs().maxCoeff());
}

}  // namespace torquelab::testing
