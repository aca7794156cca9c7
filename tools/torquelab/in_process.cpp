#include "torquelab/in_process.h"

namespace torquelab::cli {
namespace {
InProcess* g_stack = nullptr;
}

InProcess* in_process() { return g_stack; }
void set_in_process(InProcess* stack) { g_stack = stack; }

void wait_bus(lcm::LCM& own, int timeout_ms) {
  if (InProcess* p = in_process()) {
    if (!p->pump()) p->idle();
    return;
  }
  own.handleTimeout(timeout_ms);
}

}  // namespace torquelab::cli
