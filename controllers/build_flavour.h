// What kind of build this translation unit is compiled in. A sanitizer build (ASan+UBSan or TSan:
// scripts/test-sanitizers, the fuzz build) runs the control code several times slower
// (instrumentation, shadow memory touched for the first time), so the few defaults that are wall-
// or CPU-time budgets scale by kBuildSlowdown there: the rule stays the same, judged at the build's
// own speed. Release and Debug builds: 1.
#pragma once

namespace torquelab {

#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
inline constexpr bool kSanitizedBuild = true;
#elif defined(__has_feature)
#if __has_feature(address_sanitizer) || __has_feature(thread_sanitizer)
inline constexpr bool kSanitizedBuild = true;
#else
inline constexpr bool kSanitizedBuild = false;
#endif
#else
inline constexpr bool kSanitizedBuild = false;
#endif

inline constexpr double kBuildSlowdown = kSanitizedBuild ? 5 : 1;

}  // namespace torquelab
