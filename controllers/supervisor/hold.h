// The built-in fallback controller `hold` (not a plugin, cannot fail to load):
//   τ = g(q) + s_K K (q_0 − q) − s_D D q̇
// gravity compensation and joint damping about the pose q_0 where it took over, with K, D the
// robot.yaml gains scaled by the parameters `stiffness_scale` (default 0.5) and
// `damping_scale` (default 1). start() is real-time safe: the supervisor calls it on the
// control path when it falls back.
#pragma once

#include "controllers/controller.h"

namespace torquelab::supervisor {

class HoldController : public Controller {
 public:
  enum { kStiffnessScale, kDampingScale };
  ControllerInfo info() const override;
  void configure(const ControllerContext& ctx) override;
  void start(const ControlInput& in) override;
  void update(const ControlInput& in, ControlOutput& out) override;
  bool set_goal(const Setpoint& sp, const ControlInput& in, Message& why) override;

 private:
  VectorN K_, D_, q0_;
};

}  // namespace torquelab::supervisor
