// A controller that is legal but unstable on a light joint: gravity compensation plus a textbook
// damping of 2 N·m·s/rad on every joint (what a Cartesian rotational damping of 2 N·m·s/rad puts on
// the iiwa's last joint). `torquelab check-plugin` must warn about the joint it rings on.
#include "controllers/controller.h"

namespace {
using namespace torquelab;

class HeavyDamper : public Controller {
 public:
  ControllerInfo info() const override {
    return {"heavy_damper", "1.0", {{"damping", 2, 0, 100, "N*m*s/rad", "b"}}, 0};
  }
  void start(const ControlInput&) override {}
  void update(const ControlInput& in, ControlOutput& out) override { out.tau = in.model->g - in.params[0] * in.qd(); }
};

}  // namespace

TORQUELAB_CONTROLLER(HeavyDamper)
