// Whether this test executable is built with ASan or TSan (scripts/test-sanitizers). The
// instrumented processes run several times slower, so claims about real-time throughput (states
// per second of wall time) are relaxed there; every functional claim stays as it is.
#pragma once

namespace torquelab::testing {

#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
inline constexpr bool kSanitized = true;
#elif defined(__has_feature)
#if __has_feature(address_sanitizer) || __has_feature(thread_sanitizer)
inline constexpr bool kSanitized = true;
#else
inline constexpr bool kSanitized = false;
#endif
#else
inline constexpr bool kSanitized = false;
#endif

/// The share of a wall-clock throughput bound a sanitizer build must meet (1 otherwise).
inline constexpr double kThroughputShare = kSanitized ? 0.5 : 1.0;
/// The factor on wall-clock timeouts a test gives processes it starts (watchdog, stale state)
/// and on its tolerance for late cycles (1 otherwise): what is checked stays the same rule.
inline constexpr int kWallClockFactor = kSanitized ? 5 : 1;

}  // namespace torquelab::testing
