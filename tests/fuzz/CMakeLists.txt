# libFuzzer targets (REGRASP_FUZZ=ON, clang). Each fuzz_<name>.cpp is a thin LLVMFuzzerTestOneInput
# around the per-input function of fuzz_entry.hpp, which tests/core/test_fuzz_regressions.cpp runs
# on the kept crash inputs in the normal test suite. tools/fuzz builds and runs them.
foreach(target grasp task plan measure)
  add_executable(fuzz_${target} ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_${target}.cpp)
  target_link_libraries(fuzz_${target} PRIVATE regrasp::planner)
  target_include_directories(fuzz_${target} PRIVATE ${PROJECT_SOURCE_DIR})
  target_link_options(fuzz_${target} PRIVATE -fsanitize=fuzzer)
endforeach()
