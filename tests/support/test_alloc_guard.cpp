// The allocation guard sees what a real-time path could allocate: operator new, malloc, calloc,
// realloc, an Eigen dynamic temporary (Eigen allocates with malloc), also in code loaded with
// dlopen (as plugins are), and nothing when nothing is allocated.
#include <dlfcn.h>
#include <gtest/gtest.h>

#include <Eigen/Core>
#include <cstdlib>
#include <memory>
#include <thread>

#include "support/alloc_guard.h"

namespace {
using torquelab::testing::AllocationGuard;

/// Makes `p` look used to the optimiser, so an allocation and its free are not elided.
void escape(void* p) { asm volatile("" : : "g"(p) : "memory"); }

TEST(AllocationGuard, CountsMallocCallocAndRealloc) {
  AllocationGuard guard;
  void* a = std::malloc(64);
  escape(a);
  EXPECT_EQ(guard.count(), 1u) << "malloc";
  void* b = std::calloc(8, 8);
  escape(b);
  EXPECT_EQ(guard.count(), 2u) << "calloc";
  a = std::realloc(a, 4096);
  escape(a);
  EXPECT_EQ(guard.count(), 3u) << "realloc";
  std::free(a);
  std::free(b);
  EXPECT_EQ(guard.count(), 3u) << "free allocates nothing";
}

TEST(AllocationGuard, CountsOperatorNewOnce) {
  AllocationGuard guard;
  auto p = std::make_unique<double>(1.0);
  escape(p.get());
  EXPECT_EQ(guard.count(), 1u);  // new, not new and then the malloc under it
}

TEST(AllocationGuard, CountsAnEigenDynamicTemporary) {
  Eigen::VectorXd a = Eigen::VectorXd::Constant(7, 1.0), b = Eigen::VectorXd::Constant(7, 2.0);
  AllocationGuard guard;
  const Eigen::VectorXd sum = a + b;  // Eigen::internal::aligned_malloc → std::malloc
  escape(const_cast<double*>(sum.data()));
  EXPECT_EQ(guard.count(), 1u);
  EXPECT_EQ(sum[3], 3.0);
}

TEST(AllocationGuard, CountsAnEigenTemporaryInALibraryLoadedWithDlopen) {
  void* lib = ::dlopen(TORQUELAB_ALLOC_PROBE, RTLD_NOW | RTLD_LOCAL);
  ASSERT_NE(lib, nullptr) << ::dlerror();
  using Probe = double (*)(const double*, int);
  auto probe = reinterpret_cast<Probe>(::dlsym(lib, "torquelab_alloc_probe"));
  ASSERT_NE(probe, nullptr) << ::dlerror();
  const double v[3] = {1, 2, 3};
  std::size_t allocations = 0;
  {
    AllocationGuard guard;
    const double s = probe(v, 3);
    allocations = guard.count();
    EXPECT_EQ(s, 12.0);
  }
  EXPECT_EQ(allocations, 1u) << "the probe's Eigen temporary";
  ::dlclose(lib);
}

TEST(AllocationGuard, FixedSizeEigenAndArithmeticAllocateNothing) {
  Eigen::Matrix<double, 6, 1> w = Eigen::Matrix<double, 6, 1>::Constant(1.0);
  AllocationGuard guard;
  const Eigen::Matrix<double, 6, 1> twice = 2 * w;
  escape(const_cast<double*>(twice.data()));
  EXPECT_EQ(guard.count(), 0u);
}

TEST(AllocationGuard, CountsOnlyItsOwnThread) {
  constexpr int kBlocks = 1000;
  AllocationGuard guard;
  std::thread t([] {
    for (int i = 0; i < kBlocks; ++i) {
      void* p = std::malloc(128);
      escape(p);
      std::free(p);
    }
  });
  t.join();
  // Starting the thread allocates a little on this thread (its state, perhaps its TLS); the
  // thread's own thousand blocks are not counted here.
  EXPECT_LT(guard.count(), 10u);
}

}  // namespace
