// Counts heap allocations made on this thread while a guard is alive, so a test (or `torquelab
// check-plugin`) can show that a real-time path allocates nothing. Link alloc_guard.cpp
// (torquelab_alloc_guard) into the executable: never into a library or a plugin. Counted: global operator new (every form) and malloc, calloc, realloc
// (Eigen's dynamic matrices allocate with malloc), from the executable and from every library
// it loads, plugins included; free and delete are not.
//
// How: an ordinary build replaces operator new and malloc/calloc/realloc/free in the executable
// (forwarding to glibc's __libc_* functions). Under AddressSanitizer or ThreadSanitizer, whose
// runtimes own the allocator, nothing is replaced: the sanitizer's allocation hook
// (__sanitizer_install_malloc_and_free_hooks) counts, so the same assertions hold there.
#pragma once

#include <cstddef>

namespace torquelab::alloc {

class AllocationGuard {
 public:
  AllocationGuard();
  ~AllocationGuard();
  /// Allocations made on this thread since construction.
  std::size_t count() const;

 private:
  std::size_t start_;
};

}  // namespace torquelab::alloc
