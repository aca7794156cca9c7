// The parameters every task-space plugin declares (the PD gains first, TaskGuard's last) and the
// per-axis gain vectors built from them.
#pragma once

#include <vector>

#include "controllers/controller.h"

namespace torquelab {

/// The task-space PD gains every task-space plugin declares first (parameter indices 0–3:
/// k_pos, d_pos, k_rot, d_rot), followed by the plugin's own `more`, followed by the
/// TaskGuard's five (declared last: TaskGuard::from reads them from the end).
inline std::vector<ParamSpec> with_task_gains(std::vector<ParamSpec> more) {
  std::vector<ParamSpec> p = {{"k_pos", 100, 0, 2500, "1/s^2", "K, position axes"},
                              {"d_pos", 20, 0, 100, "1/s", "D, position axes"},
                              {"k_rot", 100, 0, 2500, "1/s^2", "K, orientation axes"},
                              {"d_rot", 20, 0, 100, "1/s", "D, orientation axes"}};
  p.insert(p.end(), more.begin(), more.end());
  p.push_back({"slow_down_at", 0.75, 0.1, 1, "1",
               "share of a joint's velocity limit where the task reference starts slowing (stops at +0.2; 1 = off)"});
  p.push_back({"singular_margin", 0.05, 0, 1, "1",
               "smallest singular value of J_task below which the task inertia is damped (0 = never)"});
  p.push_back(
      {"max_task_mass", 200, 1, 1e4, "kg", "bound of the damped task inertia at the singularity itself (1/lambda^2)"});
  p.push_back({"max_error_pos", 0.1, 0.001, 10, "m", "bound of the position error the law acts on"});
  p.push_back({"max_error_rot", 0.5, 0.001, 3.15, "rad", "bound of the orientation error the law acts on"});
  return p;
}

/// Task-space gains K, D per axis [x y z rx ry rz] from the four scalar parameters.
inline void task_gains(double k_pos, double d_pos, double k_rot, double d_rot, Vector6& K, Vector6& D) {
  K << k_pos, k_pos, k_pos, k_rot, k_rot, k_rot;
  D << d_pos, d_pos, d_pos, d_rot, d_rot, d_rot;
}

}  // namespace torquelab
