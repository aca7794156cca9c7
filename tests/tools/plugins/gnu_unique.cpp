// A plugin built the way torquelab_add_controller does NOT build one: without -fno-gnu-unique
// and with one exported template static. GCC makes that symbol STB_GNU_UNIQUE, and dlclose then
// never unmaps the library. `torquelab check-plugin` must refuse it (tests/tools/test_elf_symbols.cpp).
#include "controllers/controller.h"

template <class T>
struct __attribute__((visibility("default"))) CycleCounter {
  static inline long cycles = 0;
};

namespace {
using namespace torquelab;

class GnuUnique : public Controller {
 public:
  ControllerInfo info() const override { return {"gnu_unique", "1.0", {}}; }
  void start(const ControlInput&) override {}
  void update(const ControlInput& in, ControlOutput& out) override {
    ++CycleCounter<int>::cycles;
    out.tau = in.model->g;
  }
};

}  // namespace

TORQUELAB_CONTROLLER(GnuUnique)
