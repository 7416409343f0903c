// Constants shared by the library's sources.
#pragma once

namespace regrasp {

inline constexpr double kPi = 3.14159265358979323846;

}  // namespace regrasp
