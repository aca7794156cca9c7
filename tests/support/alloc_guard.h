// The allocation counter of the tests: tools/alloc/alloc_guard.h (`torquelab check-plugin` uses it
// too), under the tests' namespace.
#pragma once

#include "alloc/alloc_guard.h"

namespace torquelab::testing {
using alloc::AllocationGuard;
}  // namespace torquelab::testing
