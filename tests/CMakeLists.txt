# One GoogleTest binary per tested area; every TEST is registered with ctest.
find_package(GTest REQUIRED)
include(GoogleTest)

function(regrasp_test_binary name dir)
  file(GLOB srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/*.cpp)
  if(NOT srcs)
    return()
  endif()
  add_executable(${name} ${srcs})
  target_link_libraries(${name} PRIVATE regrasp::core regrasp::planner GTest::gtest_main ${ARGN})
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_compile_definitions(${name} PRIVATE
    REGRASP_SOURCE_DIR="${PROJECT_SOURCE_DIR}" REGRASP_BINARY_DIR="${CMAKE_BINARY_DIR}")
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)
endfunction()

regrasp_test_binary(test_core core)
regrasp_test_binary(test_planner planner)
regrasp_test_binary(test_cli cli)
if(TARGET test_cli)
  add_dependencies(test_cli regrasp)
endif()

# Allocation check: the core recompiled with EIGEN_RUNTIME_NO_MALLOC and live assertions.
get_target_property(REGRASP_CORE_SOURCES_FOR_NO_MALLOC regrasp_core SOURCES)
add_executable(test_no_malloc ${CMAKE_CURRENT_SOURCE_DIR}/no_malloc/test_no_malloc.cpp
  ${REGRASP_CORE_SOURCES_FOR_NO_MALLOC})
target_include_directories(test_no_malloc PRIVATE ${PROJECT_SOURCE_DIR})
target_link_libraries(test_no_malloc PRIVATE Eigen3::Eigen nlohmann_json::nlohmann_json Qhull::qhull_r fcl
  GTest::gtest_main)
target_compile_definitions(test_no_malloc PRIVATE EIGEN_RUNTIME_NO_MALLOC
  REGRASP_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
target_compile_options(test_no_malloc PRIVATE -UNDEBUG)
gtest_discover_tests(test_no_malloc DISCOVERY_TIMEOUT 60)
