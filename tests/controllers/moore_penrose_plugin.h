// The test plugin `nullspace_moore_penrose` (tests/controllers/CMakeLists.txt): the shipped
// nullspace law with the Moore–Penrose projector in place of Nᵀ.
#pragma once

#include <gtest/gtest.h>

#include <string>

#include "controllers/stack.h"

namespace torquelab::testing {

/// Loads the test plugin `nullspace_moore_penrose` (the nullspace law with the Moore–Penrose
/// projector, tests/controllers/CMakeLists.txt) into `stack`'s supervisor; returns its name.
inline std::string load_moore_penrose(Stack& stack) {
  const Stack::Reply r = stack.request(supervisor_request_t::LOAD, "", -1, "", 0, TORQUELAB_MOORE_PENROSE_PLUGIN);
  EXPECT_TRUE(r.ok) << r.message;
  return "nullspace_moore_penrose";
}

}  // namespace torquelab::testing
