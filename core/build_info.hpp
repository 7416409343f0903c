// Facts about the build that change behaviour.
#pragma once

namespace regrasp {

// Wall-clock caps (the sequence search's time_limit, the transit queries' time limit) are
// multiplied by this factor in AddressSanitizer builds (tools/test --sanitize), which run the same
// code 10-20x slower: a cap that a normal build never reaches must not start deciding results
// there. Everything else (iteration counts, seeds) is the same, so both builds plan alike.
#if defined(__SANITIZE_ADDRESS__)
inline constexpr double kWallClockScale = 20.0;
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
inline constexpr double kWallClockScale = 20.0;
#else
inline constexpr double kWallClockScale = 1.0;
#endif
#else
inline constexpr double kWallClockScale = 1.0;
#endif

}  // namespace regrasp
