// libFuzzer target: the measure (core/measure.hpp evaluate_measure) on whatever reads as a grasp file.
// Properties and allowed errors: tests/fuzz/fuzz_entry.hpp (measure_one). Mutations:
// tests/fuzz/json_mutator.hpp. Run with tools/fuzz.
#include "tests/fuzz/fuzz_entry.hpp"
#include "tests/fuzz/json_mutator.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  return regrasp::fuzz::fuzz_one_or_abort("fuzz_measure", regrasp::fuzz::measure_one, data, size);
}

extern "C" std::size_t LLVMFuzzerCustomMutator(std::uint8_t* data, std::size_t size, std::size_t max_size,
                                               unsigned int seed) {
  return regrasp::fuzz::JsonMutator(seed).mutate_bytes(data, size, max_size);
}
