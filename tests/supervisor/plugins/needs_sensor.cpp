// Test plugin declaring the F/T-sensor need: a switch to it on an arm without sensor is refused.
#include "controllers/controller.h"

namespace {
struct NeedsSensor : torquelab::Controller {
  torquelab::ControllerInfo info() const override {
    return {"needs_sensor", "test-1", {}, torquelab::kNeedFtSensor | torquelab::kNeedRedundant};
  }
  void start(const torquelab::ControlInput&) override {}
  void update(const torquelab::ControlInput& in, torquelab::ControlOutput& out) override { out.tau = in.model->g; }
};
}  // namespace

TORQUELAB_CONTROLLER(NeedsSensor)
