// A controller that breaks the contract on purpose: it allocates in update() (a vector per cycle).
// `torquelab check-plugin` must fail it, naming the allocations.
#include <vector>

#include "controllers/controller.h"

namespace {
using namespace torquelab;

class Allocating : public Controller {
 public:
  ControllerInfo info() const override { return {"allocating", "1.0", {}, 0}; }
  void start(const ControlInput&) override {}
  void update(const ControlInput& in, ControlOutput& out) override {
    std::vector<double> scratch(static_cast<size_t>(in.q().size()), 0.0);  // the defect
    out.tau = in.model->g;
    out.tau[0] += scratch[0];
  }
};

}  // namespace

TORQUELAB_CONTROLLER(Allocating)
