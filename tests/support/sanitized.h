// Whether this test executable is built with ASan or TSan (scripts/test-sanitizers). The
// instrumented processes run several times slower, so claims about real-time throughput (states
// per second of wall time) are relaxed there; every functional claim stays as it is.
#pragma once

#include "controllers/build_flavour.h"

namespace torquelab::testing {

inline constexpr bool kSanitized = torquelab::kSanitizedBuild;

/// The share of a wall-clock throughput bound a sanitizer build must meet (1 otherwise).
inline constexpr double kThroughputShare = kSanitized ? 0.5 : 1.0;
/// The factor on wall-clock timeouts a test gives processes it starts (watchdog, stale state)
/// and on its tolerance for late cycles (1 otherwise): what is checked stays the same rule.
inline constexpr int kWallClockFactor = kSanitized ? 5 : 1;

}  // namespace torquelab::testing
