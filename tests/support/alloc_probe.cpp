// A library that test_alloc_guard loads with dlopen, as the supervisor loads controller plugins:
// its one function makes an Eigen dynamic temporary (one malloc inside Eigen), nothing else.
#include <Eigen/Core>

extern "C" __attribute__((visibility("default"))) double torquelab_alloc_probe(const double* values, int n) {
  const Eigen::Map<const Eigen::VectorXd> v(values, n);
  const Eigen::VectorXd twice = 2.0 * v;  // the temporary: heap storage from Eigen's aligned_malloc
  return twice.sum();
}
