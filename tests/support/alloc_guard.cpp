#include "support/alloc_guard.h"

#include <execinfo.h>
#include <unistd.h>

#include <cstdlib>
#include <new>

namespace {
thread_local std::size_t g_allocations = 0;
thread_local int g_active_guards = 0;
thread_local bool g_in_trace = false;

// TORQUELAB_ALLOC_TRACE=1: print a backtrace of the first allocations made under a guard.
void maybe_trace() {
  static const bool enabled = std::getenv("TORQUELAB_ALLOC_TRACE") != nullptr;
  static thread_local int traced = 0;
  if (!enabled || g_active_guards == 0 || g_in_trace || traced >= 3) return;
  g_in_trace = true;
  ++traced;
  void* frames[32];
  const int n = backtrace(frames, 32);
  const char header[] = "---- allocation under AllocationGuard ----\n";
  (void)!write(2, header, sizeof header - 1);
  backtrace_symbols_fd(frames, n, 2);
  g_in_trace = false;
}
}  // namespace

void* operator new(std::size_t size) {
  ++g_allocations;
  maybe_trace();
  if (void* p = std::malloc(size ? size : 1)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t size) { return operator new(size); }
void* operator new(std::size_t size, const std::nothrow_t&) noexcept {
  ++g_allocations;
  return std::malloc(size ? size : 1);
}
void* operator new[](std::size_t size, const std::nothrow_t& t) noexcept { return operator new(size, t); }
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }

namespace torquelab::testing {
AllocationGuard::AllocationGuard() : start_(g_allocations) { ++g_active_guards; }
AllocationGuard::~AllocationGuard() { --g_active_guards; }
std::size_t AllocationGuard::count() const { return g_allocations - start_; }
}  // namespace torquelab::testing
