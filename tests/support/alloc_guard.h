// Counts heap allocations (global operator new) made while a guard is alive, so a test can
// assert that a real-time path allocates nothing. Link alloc_guard.cpp (torquelab_alloc_guard)
// into the test executable: it replaces the global operator new.
#pragma once

#include <cstddef>

namespace torquelab::testing {

class AllocationGuard {
 public:
  AllocationGuard();
  ~AllocationGuard();
  /// Allocations made on this thread since construction.
  std::size_t count() const;

 private:
  std::size_t start_;
};

}  // namespace torquelab::testing
