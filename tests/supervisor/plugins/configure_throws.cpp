// Test plugin whose configure() throws: the load must be refused.
#include <stdexcept>

#include "controllers/controller.h"

namespace {
struct ConfigureThrows : torquelab::Controller {
  torquelab::ControllerInfo info() const override { return {"configure_throws", "test-1", {}}; }
  void configure(const torquelab::ControllerContext&) override {
    throw std::runtime_error("gain table missing (thrown on purpose)");
  }
  void start(const torquelab::ControlInput&) override {}
  void update(const torquelab::ControlInput&, torquelab::ControlOutput&) override {}
};
}  // namespace

TORQUELAB_CONTROLLER(ConfigureThrows)
