// libFuzzer target: the plan file reader and writer (core/io/plan_io.hpp) and the plan verifier
// (core/verify.hpp).
// Properties and allowed errors: tests/fuzz/fuzz_entry.hpp (plan_one). Mutations:
// tests/fuzz/json_mutator.hpp. Run with tools/fuzz.
#include "tests/fuzz/fuzz_entry.hpp"
#include "tests/fuzz/json_mutator.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  return regrasp::fuzz::fuzz_one_or_abort("fuzz_plan", regrasp::fuzz::plan_one, data, size);
}

extern "C" std::size_t LLVMFuzzerCustomMutator(std::uint8_t* data, std::size_t size, std::size_t max_size,
                                               unsigned int seed) {
  return regrasp::fuzz::JsonMutator(seed).mutate_bytes(data, size, max_size);
}
