// `torquelab experiment --in-process`: the HAL (sim backend, lockstep), the supervisor and the
// runner in one process and on one thread, on one memq:// LCM instance, the recording written by
// the process itself (docs/experiments.md, "In one process"). The CLI's clients (Client, the
// runner's clock) reach that stack through this interface: where they would block on their own
// LCM socket, they let the stack run instead.
#pragma once

#include <lcm/lcm-cpp.hpp>

namespace torquelab::cli {

class InProcess {
 public:
  virtual ~InProcess() = default;
  /// The stack's LCM instance (memq://): a client subscribes and publishes here.
  virtual lcm::LCM& bus() = 0;
  /// Lets the stack run one unit: deliver what was published, a supervisor cycle or service
  /// round, a HAL cycle, or (while a command waits for a cycle) the gate one step on. False
  /// when nothing more can happen by itself.
  virtual bool pump() = 0;
  /// Nothing could happen: the HAL and the supervisor publish their statuses now (a client
  /// waiting for a status would otherwise wait for the simulated clock, which stands).
  virtual void idle() = 0;
};

/// The stack of this process, or nullptr (the usual case: the stack is other processes).
InProcess* in_process();
void set_in_process(InProcess* stack);

/// A client's wait: up to `timeout_ms` on its own LCM instance, or one unit of the in-process
/// stack (idle() when nothing happened).
void wait_bus(lcm::LCM& own, int timeout_ms);

}  // namespace torquelab::cli
