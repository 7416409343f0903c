// Portable random numbers for the physics perturbations (planner/physics.hpp,
// planner/physics_trials.hpp): splitmix64 (Steele, Lea, Flood 2014) as a seed mixer and a
// counter-based hash, and an explicit map of 64 random bits to [0, 1), so that the same seeds give
// the same draws with every standard library (std::uniform_real_distribution's output is
// implementation-defined; std::mt19937_64's sequence is fixed by the standard).
#pragma once

#include <cstdint>

namespace regrasp::planner {

inline constexpr std::uint64_t kGoldenGamma = 0x9E3779B97F4A7C15ull;

// splitmix64's output function: a bijective mix of 64 bits.
inline std::uint64_t splitmix64(std::uint64_t x) {
  x += kGoldenGamma;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}

// The top 53 bits as a double in [0, 1).
inline double unit_interval(std::uint64_t bits) { return static_cast<double>(bits >> 11) * 0x1.0p-53; }

// Uniform in [-1, 1).
inline double symmetric_unit(std::uint64_t bits) { return 2.0 * unit_interval(bits) - 1.0; }

}  // namespace regrasp::planner
