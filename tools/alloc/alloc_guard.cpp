#include "alloc/alloc_guard.h"

#include <execinfo.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <new>

#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
#define TORQUELAB_SANITIZER_ALLOCATOR 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer) || __has_feature(thread_sanitizer)
#define TORQUELAB_SANITIZER_ALLOCATOR 1
#endif
#endif

#ifdef TORQUELAB_SANITIZER_ALLOCATOR
// From <sanitizer/allocator_interface.h> (compiler-rt; gcc ships the function, not the header).
extern "C" int __sanitizer_install_malloc_and_free_hooks(void (*malloc_hook)(const volatile void*, std::size_t),
                                                         void (*free_hook)(const volatile void*));
#endif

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

void counted() {
  ++g_allocations;
  maybe_trace();
}
}  // namespace

#ifdef TORQUELAB_SANITIZER_ALLOCATOR

// The sanitizer runtime replaces malloc and operator new itself; a second replacement here would
// bypass its allocator. Its allocation hook sees every allocation (new, malloc, calloc, realloc,
// aligned forms), so that is what counts.
namespace {
void on_sanitizer_malloc(const volatile void*, std::size_t) { counted(); }
void on_sanitizer_free(const volatile void*) {}
[[maybe_unused]] const int g_hook_installed =
    __sanitizer_install_malloc_and_free_hooks(on_sanitizer_malloc, on_sanitizer_free);
}  // namespace

#else

// glibc's own allocator under its exported internal names: the replacements below count, then
// forward, so every block still comes from (and returns to) the one glibc heap.
extern "C" {
void* __libc_malloc(std::size_t size);
void* __libc_calloc(std::size_t count, std::size_t size);
void* __libc_realloc(void* p, std::size_t size);
void* __libc_memalign(std::size_t alignment, std::size_t size);
void __libc_free(void* p);
}

extern "C" {
void* malloc(std::size_t size) {
  counted();
  return __libc_malloc(size);
}
void* calloc(std::size_t count, std::size_t size) {
  counted();
  return __libc_calloc(count, size);
}
void* realloc(void* p, std::size_t size) {
  counted();
  return __libc_realloc(p, size);
}
void free(void* p) { __libc_free(p); }
void* memalign(std::size_t alignment, std::size_t size) {
  counted();
  return __libc_memalign(alignment, size);
}
void* aligned_alloc(std::size_t alignment, std::size_t size) {
  counted();
  return __libc_memalign(alignment, size);
}
int posix_memalign(void** out, std::size_t alignment, std::size_t size) {
  if (alignment % sizeof(void*) != 0 || (alignment & (alignment - 1)) != 0) return EINVAL;
  counted();
  void* p = __libc_memalign(alignment, size);
  if (!p) return ENOMEM;
  *out = p;
  return 0;
}
}

namespace {
void* new_block(std::size_t size) {
  counted();
  if (void* p = __libc_malloc(size ? size : 1)) return p;
  throw std::bad_alloc();
}
void* new_aligned(std::size_t size, std::align_val_t a) {
  counted();
  if (void* p = __libc_memalign(static_cast<std::size_t>(a), size ? size : 1)) return p;
  throw std::bad_alloc();
}
}  // namespace

void* operator new(std::size_t size) { return new_block(size); }
void* operator new[](std::size_t size) { return new_block(size); }
void* operator new(std::size_t size, const std::nothrow_t&) noexcept {
  counted();
  return __libc_malloc(size ? size : 1);
}
void* operator new[](std::size_t size, const std::nothrow_t& t) noexcept { return operator new(size, t); }
void* operator new(std::size_t size, std::align_val_t a) { return new_aligned(size, a); }
void* operator new[](std::size_t size, std::align_val_t a) { return new_aligned(size, a); }
void* operator new(std::size_t size, std::align_val_t a, const std::nothrow_t&) noexcept {
  counted();
  return __libc_memalign(static_cast<std::size_t>(a), size ? size : 1);
}
void* operator new[](std::size_t size, std::align_val_t a, const std::nothrow_t& t) noexcept {
  return operator new(size, a, t);
}
void operator delete(void* p) noexcept { __libc_free(p); }
void operator delete[](void* p) noexcept { __libc_free(p); }
void operator delete(void* p, std::size_t) noexcept { __libc_free(p); }
void operator delete[](void* p, std::size_t) noexcept { __libc_free(p); }
void operator delete(void* p, const std::nothrow_t&) noexcept { __libc_free(p); }
void operator delete[](void* p, const std::nothrow_t&) noexcept { __libc_free(p); }
void operator delete(void* p, std::align_val_t) noexcept { __libc_free(p); }
void operator delete[](void* p, std::align_val_t) noexcept { __libc_free(p); }
void operator delete(void* p, std::size_t, std::align_val_t) noexcept { __libc_free(p); }
void operator delete[](void* p, std::size_t, std::align_val_t) noexcept { __libc_free(p); }
void operator delete(void* p, std::align_val_t, const std::nothrow_t&) noexcept { __libc_free(p); }
void operator delete[](void* p, std::align_val_t, const std::nothrow_t&) noexcept { __libc_free(p); }

#endif

namespace torquelab::alloc {
AllocationGuard::AllocationGuard() : start_(g_allocations) { ++g_active_guards; }
AllocationGuard::~AllocationGuard() { --g_active_guards; }
std::size_t AllocationGuard::count() const { return g_allocations - start_; }
}  // namespace torquelab::alloc
